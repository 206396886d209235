#include "dilatancy/io/run_file.hpp"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>

#include "dilatancy/core/error.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::io {
namespace {

const std::filesystem::path kDir = std::filesystem::temp_directory_path();
constexpr std::size_t kGrainCount = 5;

RunHeader test_header(double& k, std::int64_t& n_grains) {
  RunHeader h;
  h.author = "test";
  h.command_line = "dilatancy-sim scene.toml";
  h.seed = 1234;
  h.scene_toml = "[contact]\nk = 200000.0\n";
  h.parameters.push_back({"contact", {core::FieldRef{"k", &k, "spring constant", {}}}});
  h.parameters.push_back({"", {core::FieldRef{"n_grains", &n_grains, "grains", {}}}});
  return h;
}

/// A deterministic sample that is not trivially compressible: bits differ in every sample.
double sample(std::int64_t i, int series) { return std::sin(0.001 * double(i) + series) * i; }

std::vector<double> coords(std::int64_t frame, double scale) {
  std::vector<double> q(2 * kGrainCount);
  for (std::size_t j = 0; j < q.size(); ++j) q[j] = scale * (double(frame) + 0.1 * double(j));
  return q;
}

const std::vector<double> kRadius{0.5, 0.7, 0.5, 0.7, 0.5};
const std::vector<std::uint8_t> kSpecies{0, 1, 0, 1, 0};
constexpr std::array<double, 2> kEdges{10.0, 12.5};

/// The engine's side of the protocol: declare series, then write samples i in [from, to) and
/// a snapshot every 100 steps, flushing whenever `flush_at` says so.
void write_samples(RunFile& run, std::int64_t from, std::int64_t to) {
  const SeriesId delta = run.add_series("delta", "sigma1", "dilation Ly(t) - Ly(0)");
  const SeriesId energy = run.add_series("kinetic_energy", "m*g*sigma1", "kinetic energy");
  run.set_grains(kRadius, kSpecies);
  for (std::int64_t i = from; i < to; ++i) {
    const double t = 0.01 * double(i);
    run.append(delta, i, t, sample(i, 0));
    run.append(energy, i, t, sample(i, 1));
    if (i % 100 == 0) run.write_snapshot(i, t, coords(i, 1.0), coords(i, -0.5), kEdges);
    if (i % 250 == 249) run.flush();  // flushes that do not line up with the checkpoint
  }
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void expect_same_time_dependent(const H5Group& a, const H5Group& b) {
  EXPECT_TRUE(same_bits(a.read_int64s("step"), b.read_int64s("step"))) << a.name();
  EXPECT_TRUE(same_bits(a.read_doubles("time"), b.read_doubles("time"))) << a.name();
  EXPECT_TRUE(same_bits(a.read_doubles("value"), b.read_doubles("value"))) << a.name();
  EXPECT_EQ(a.dims("value"), b.dims("value")) << a.name();
}

TEST(H5RunFile, LayoutRoundTrips) {
  const auto path = kDir / "dilatancy_run_layout.h5";
  double k = 2e5;
  std::int64_t n_grains = 5;
  {
    RunFile run = RunFile::create(path, test_header(k, n_grains));
    EXPECT_TRUE(std::filesystem::exists(run.partial_path()));
    write_samples(run, 0, 201);
    run.write_profile("phi", std::vector<double>{0.5, 1.5}, std::vector<double>{0.8, 0.6}, "1",
                      "area fraction");
    run.set_summary("mean_delta", 0.25);
    run.finish();
  }
  EXPECT_FALSE(std::filesystem::exists(RunFile::partial_path_for(path)));
  const H5File f = open_run_for_reading(path);
  const H5Group root = f.root();
  EXPECT_EQ(root.read_int64_attribute("complete"), 1);
  const H5Group h5md = root.open_group("h5md");
  EXPECT_EQ(h5md.open_group("creator").read_string_attribute("name"), "dilatancy");
  EXPECT_EQ(h5md.open_group("author").read_string_attribute("name"), "test");
  const H5Group parameters = root.open_group("parameters");
  EXPECT_EQ(parameters.read_string_attribute("toml"), "[contact]\nk = 200000.0\n");
  EXPECT_EQ(parameters.open_group("contact").read_double_attribute("k"), 2e5);
  EXPECT_EQ(parameters.read_int64_attribute("n_grains"), 5);
  const H5Group provenance = root.open_group("provenance");
  EXPECT_EQ(provenance.read_int64_attribute("seed"), 1234);
  EXPECT_TRUE(provenance.has_attribute("git_hash"));
  EXPECT_EQ(provenance.read_string_attribute("command_line"), "dilatancy-sim scene.toml");

  const H5Group observables = root.open_group("observables");
  EXPECT_EQ(observables.read_double_attribute("mean_delta"), 0.25);
  const H5Group delta = observables.open_group("delta");
  EXPECT_EQ(delta.read_string_attribute("unit"), "sigma1");
  const auto value = delta.read_doubles("value");
  ASSERT_EQ(value.size(), 201u);
  EXPECT_EQ(value[137], sample(137, 0));
  EXPECT_EQ(delta.read_int64s("step")[137], 137);
  EXPECT_EQ(delta.read_doubles("time")[137], 0.01 * 137);
  const H5Group phi = observables.open_group("profiles").open_group("phi");
  EXPECT_EQ(phi.read_doubles("value"), (std::vector<double>{0.8, 0.6}));

  const H5Group grains = root.open_group("particles").open_group("grains");
  EXPECT_EQ(grains.read_doubles("radius"), kRadius);
  EXPECT_EQ(grains.read_bytes("species"), kSpecies);
  const H5Group position = grains.open_group("position");
  EXPECT_EQ(position.dims("value"), (std::vector<std::uint64_t>{3, kGrainCount, 2}));
  EXPECT_EQ(position.read_int64s("step"), (std::vector<std::int64_t>{0, 100, 200}));
  // Frame 1, grain 2: x = q[2], y = q[n + 2] of the Coords layout.
  const auto q = coords(100, 1.0);
  const auto stored = position.read_doubles("value");
  EXPECT_EQ(stored[(1 * kGrainCount + 2) * 2 + 0], q[2]);
  EXPECT_EQ(stored[(1 * kGrainCount + 2) * 2 + 1], q[kGrainCount + 2]);
  EXPECT_EQ(grains.open_group("box").read_int64_attribute("dimension"), 2);
  EXPECT_EQ(grains.open_group("box").open_group("edges").dims("value"),
            (std::vector<std::uint64_t>{3, 2}));
}

TEST(H5RunFile, RefusesNonFiniteValuesAndWritesNothingOfThem) {
  const auto path = kDir / "dilatancy_run_nan.h5";
  double k = 2e5;
  std::int64_t n_grains = 5;
  RunFile run = RunFile::create(path, test_header(k, n_grains));
  const SeriesId delta = run.add_series("delta", "sigma1", "dilation");
  run.append(delta, 0, 0.0, 1.0);
  try {
    run.append(delta, 7, 0.07, std::numeric_limits<double>::quiet_NaN());
    FAIL() << "NaN accepted";
  } catch (const core::NumericalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'delta'"), std::string::npos) << what;
    EXPECT_NE(what.find("0.07"), std::string::npos) << what;
    EXPECT_NE(what.find("nan"), std::string::npos) << what;
  }
  EXPECT_THROW(run.append(delta, 8, std::numeric_limits<double>::infinity(), 1.0),
               core::NumericalError);
  run.set_grains(kRadius, kSpecies);
  auto q = coords(0, 1.0);
  q[kGrainCount + 3] = -std::numeric_limits<double>::infinity();
  EXPECT_THROW(run.write_snapshot(0, 0.0, q, coords(0, 1.0), kEdges), core::NumericalError);
  EXPECT_THROW(run.set_summary("mean_delta", std::nan("")), core::NumericalError);
  EXPECT_THROW(run.write_profile("phi", std::vector<double>{0.5},
                                 std::vector<double>{std::nan("")}, "1", "area fraction"),
               core::NumericalError);
  run.finish();
  const H5File f = open_run_for_reading(path);
  const H5Group root = f.root();
  EXPECT_EQ(root.open_group("observables").open_group("delta").read_doubles("value"),
            (std::vector<double>{1.0}));
  const H5Group grains = root.open_group("particles").open_group("grains");
  EXPECT_EQ(grains.open_group("position").dims("value")[0], 0u);
}

TEST(H5RunFile, ResumedRunEndsBitwiseEqualToAnUninterruptedOne) {
  const auto straight = kDir / "dilatancy_run_straight.h5";
  const auto resumed = kDir / "dilatancy_run_resumed.h5";
  double k = 2e5;
  std::int64_t n_grains = 5;
  {
    RunFile run = RunFile::create(straight, test_header(k, n_grains));
    write_samples(run, 0, 1000);
    run.finish();
  }
  RunFile::Lengths at_checkpoint;
  {
    RunFile run = RunFile::create(resumed, test_header(k, n_grains));
    write_samples(run, 0, 400);
    run.flush();  // the checkpoint at step 400
    at_checkpoint = run.flushed_lengths();
    write_samples(run, 400, 600);
    run.flush();  // data past the checkpoint reaches the disk before the "kill"
  }  // destroyed without finish(): the kill
  EXPECT_EQ(at_checkpoint.at("observables/delta"), 400);
  EXPECT_EQ(at_checkpoint.at("particles/grains"), 4);
  EXPECT_THROW((void)open_run_for_reading(resumed), core::ConfigError);
  {
    RunFile run = RunFile::open_for_resume(RunFile::partial_path_for(resumed), at_checkpoint,
                                           "dilatancy-sim --resume");
    EXPECT_EQ(run.flushed_lengths(), at_checkpoint);
    write_samples(run, 400, 1000);
    run.finish();
  }
  const H5File a = open_run_for_reading(straight);
  const H5File b = open_run_for_reading(resumed);
  const H5Group oa = a.root().open_group("observables"), ob = b.root().open_group("observables");
  EXPECT_EQ(oa.member_names(), ob.member_names());
  for (const auto& name : oa.member_names())
    expect_same_time_dependent(oa.open_group(name), ob.open_group(name));
  EXPECT_EQ(oa.open_group("delta").dims("value")[0], 1000u);
  const H5Group ga = a.root().open_group("particles").open_group("grains");
  const H5Group gb = b.root().open_group("particles").open_group("grains");
  expect_same_time_dependent(ga.open_group("position"), gb.open_group("position"));
  expect_same_time_dependent(ga.open_group("velocity"), gb.open_group("velocity"));
  expect_same_time_dependent(ga.open_group("box").open_group("edges"),
                             gb.open_group("box").open_group("edges"));
  EXPECT_TRUE(same_bits(ga.read_doubles("radius"), gb.read_doubles("radius")));
  EXPECT_TRUE(same_bits(ga.read_bytes("species"), gb.read_bytes("species")));
  EXPECT_EQ(ga.open_group("position").dims("value")[0], 10u);
  EXPECT_EQ(b.root().open_group("provenance").read_string_attribute("resume_command_lines"),
            "dilatancy-sim --resume\n");
}

TEST(H5RunFile, ResumeRefusesAFileShorterThanTheCheckpoint) {
  const auto path = kDir / "dilatancy_run_short.h5";
  double k = 2e5;
  std::int64_t n_grains = 5;
  {
    RunFile run = RunFile::create(path, test_header(k, n_grains));
    write_samples(run, 0, 100);
    run.flush();
  }
  const RunFile::Lengths too_many{{"observables/delta", 500}};
  EXPECT_THROW((void)RunFile::open_for_resume(RunFile::partial_path_for(path), too_many),
               core::ConfigError);
  const RunFile::Lengths unknown{{"observables/no_such_series", 5}};
  EXPECT_THROW((void)RunFile::open_for_resume(RunFile::partial_path_for(path), unknown),
               core::ConfigError);
}

TEST(H5RunFile, ReaderRefusesIncompleteAndForeignFiles) {
  const auto path = kDir / "dilatancy_run_incomplete.h5";
  double k = 2e5;
  std::int64_t n_grains = 5;
  {
    RunFile run = RunFile::create(path, test_header(k, n_grains));
    write_samples(run, 0, 10);
    run.flush();
  }
  try {
    (void)open_run_for_reading(path);
    FAIL() << "incomplete file accepted";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)open_run_for_reading(RunFile::partial_path_for(path)), core::ConfigError);
  const H5File partial = open_run_for_reading(path, /*allow_incomplete=*/true);
  EXPECT_EQ(partial.root().open_group("observables").open_group("delta").dims("value")[0], 10u);

  const auto foreign = kDir / "dilatancy_run_foreign.h5";
  {
    H5File f = H5File::create(foreign);
    f.root().attribute("schema", std::string_view("someone.else/3"));
    f.close();
  }
  EXPECT_THROW((void)open_run_for_reading(foreign, true), core::ConfigError);
  const auto foreign_partial = kDir / "dilatancy_run_foreign.h5.partial";
  std::filesystem::copy_file(foreign, foreign_partial,
                             std::filesystem::copy_options::overwrite_existing);
  EXPECT_THROW((void)RunFile::open_for_resume(foreign_partial, {}), core::ConfigError);
  EXPECT_THROW((void)RunFile::open_for_resume(foreign, {}), core::ConfigError);  // not .partial
}

TEST(H5RunFile, SeriesAreChunkedAndCompressedAndAppendIsCheap) {
  const auto path = kDir / "dilatancy_run_compressed.h5";
  double k = 2e5;
  std::int64_t n_grains = 5;
  constexpr int kSeries = 20;
  constexpr std::int64_t kSamples = 50'000;
  RunFile run = RunFile::create(path, test_header(k, n_grains));
  std::vector<SeriesId> ids;
  for (int s = 0; s < kSeries; ++s)
    ids.push_back(run.add_series("series_" + std::to_string(s), "1", "a slowly varying series"));
  // Two rounds: the first grows the buffers, the second is the steady state of a run, in
  // which every flush at a checkpoint leaves the buffers' capacity in place.
  double append_ns[2] = {0, 0}, flush_ms[2] = {0, 0};
  for (int round = 0; round < 2; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
    for (std::int64_t i = round * kSamples; i < (round + 1) * kSamples; ++i)
      for (int s = 0; s < kSeries; ++s)
        run.append(ids[std::size_t(s)], i, 0.01 * double(i), double(i / 1000));  // compressible
    const auto t1 = std::chrono::steady_clock::now();
    run.flush();
    const auto t2 = std::chrono::steady_clock::now();
    append_ns[round] =
        std::chrono::duration<double, std::nano>(t1 - t0).count() / (kSeries * kSamples);
    flush_ms[round] = std::chrono::duration<double, std::milli>(t2 - t1).count();
    std::cout << "round " << round << ": append " << append_ns[round] << " ns/sample; flush of "
              << kSeries << " x " << kSamples << " samples " << flush_ms[round] << " ms\n";
  }
  RecordProperty("append_ns_steady", std::to_string(append_ns[1]));
  RecordProperty("flush_ms_steady", std::to_string(flush_ms[1]));
  run.finish();

  const H5File f = open_run_for_reading(path);
  const H5Group series = f.root().open_group("observables").open_group("series_3");
  EXPECT_EQ(series.filters("value"), (std::vector<std::string>{"shuffle", "deflate"}));
  EXPECT_EQ(series.filters("step"), (std::vector<std::string>{"shuffle", "deflate"}));
  const auto raw_bytes = std::uintmax_t{kSeries} * 2 * kSamples * 3 * 8;
  EXPECT_LT(std::filesystem::file_size(path), raw_bytes / 10);  // step, time, value all compress
}

}  // namespace
}  // namespace dilatancy::io
