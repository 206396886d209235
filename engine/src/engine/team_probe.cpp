#include "dilatancy/parallel/team_probe.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <new>
#include <thread>
#include <vector>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/median.hpp"
#include "dilatancy/parallel/thread_team.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::parallel {

namespace {

using clock = std::chrono::steady_clock;
constexpr int kRounds = 5;

using core::median;

/// Mean time of one call of f over `repeats` calls [µs], after a tenth as many untimed.
template <class F>
double microseconds_per_call(F&& f, int repeats) {
  for (int r = 0; r < repeats / 10; ++r) f();
  const auto start = clock::now();
  for (int r = 0; r < repeats; ++r) f();
  return std::chrono::duration<double, std::micro>(clock::now() - start).count() / repeats;
}

/// One write answered by the other thread, `trips` times [ns a round trip].
double line_round_trip_ns(int trips) {
  struct alignas(64) Line {
    std::atomic<int> value{0};
  };
  Line ping, pong;
  std::thread answer([&] {
    for (int i = 1; i <= trips; ++i) {
      while (ping.value.load(std::memory_order_acquire) != i) {
      }
      pong.value.store(i, std::memory_order_release);
    }
  });
  const auto start = clock::now();
  for (int i = 1; i <= trips; ++i) {
    ping.value.store(i, std::memory_order_release);
    while (pong.value.load(std::memory_order_acquire) != i) {
    }
  }
  const double ns = std::chrono::duration<double, std::nano>(clock::now() - start).count() / trips;
  answer.join();
  return ns;
}

/// v += ½ a dt, then q += v dt, for n elements of one axis.
void kick_drift_block(double* __restrict q, double* __restrict v, const double* __restrict a, std::size_t n,
                      double dt) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = v[i] + 0.5 * dt * a[i];
    q[i] = q[i] + dt * v[i];
  }
}

/// A member's grains: x and y of q, v, a, each array on pages of its own.
class MemberArrays {
 public:
  explicit MemberArrays(std::size_t grains) : grains_(grains) {
    const std::size_t bytes = ((grains * sizeof(double) + 4095) / 4096) * 4096;
    for (auto& array : arrays_) {
      array.reset(static_cast<double*>(::operator new(bytes, std::align_val_t{4096})));
      for (std::size_t i = 0; i < grains; ++i) array.get()[i] = 1e-3 * static_cast<double>(i % 13);
    }
  }
  /// v += ½ a dt, then q += v dt, over x and y.
  void kick_drift(double dt) {
    for (int axis = 0; axis < 2; ++axis) kick_drift_block(q(axis), v(axis), a(axis), grains_, dt);
  }

 private:
  struct AlignedDelete {
    void operator()(double* p) const noexcept { ::operator delete(p, std::align_val_t{4096}); }
  };
  double* q(int axis) const noexcept { return arrays_[axis].get(); }
  double* v(int axis) const noexcept { return arrays_[2 + axis].get(); }
  double* a(int axis) const noexcept { return arrays_[4 + axis].get(); }

  std::size_t grains_;
  std::unique_ptr<double, AlignedDelete> arrays_[6];
};

/// All grains in the engine's layout: q, v and a each one state::Coords [x | y], member t's
/// grains one block of x and the same block of y, cut at a multiple of 64 grains as the force
/// evaluation cuts them (granular_system.hpp).
class SharedArrays {
  /// The force evaluation's cut unit (GranularSystem's kDissipationBlock, private there).
  static constexpr std::size_t kCutGrains = 64;

 public:
  SharedArrays(std::size_t grains, std::size_t members) : grains_(grains), cut_(members + 1, grains) {
    for (state::Coords* x : {&q_, &v_, &a_}) {
      x->resize(2 * grains);
      for (std::size_t i = 0; i < x->size(); ++i) (*x)[i] = 1e-3 * static_cast<double>(i % 13);
    }
    cut_[0] = 0;
    for (std::size_t t = 1; t < members; ++t)
      cut_[t] = std::min(grains, (block_of(grains, members, t).first + kCutGrains / 2) / kCutGrains * kCutGrains);
  }
  /// Member t's part of the pass.
  void kick_drift(std::size_t t, double dt) noexcept {
    const std::size_t begin = cut_[t], end = cut_[t + 1];
    for (std::size_t axis = 0; axis < 2; ++axis) {
      const std::size_t at = axis * grains_ + begin;
      kick_drift_block(q_.data() + at, v_.data() + at, a_.data() + at, end - begin, dt);
    }
  }

 private:
  std::size_t grains_;
  std::vector<std::size_t> cut_;
  state::Coords q_, v_, a_;
};

}  // namespace

void probe_core_speeds(TeamProbe& p, std::size_t threads, double seconds) {
  if (threads < 1 || threads > ThreadTeam::kMaxSize)
    throw core::ConfigError("core speed probe: " + std::to_string(threads) + " threads: expected 1 to " +
                            std::to_string(ThreadTeam::kMaxSize));
  if (!(seconds > 0.0 && seconds <= 60.0))
    throw core::ConfigError("core speed probe: " + core::format_double(seconds) + " s: expected more than 0 and at most 60");
  struct Slice {
    double start_s, us;
  };
  constexpr std::size_t kGrains = 4000;  // the paper scene's: one pass ≈ 3.3 µs fast, ≈ 6 µs slow here
  constexpr int kPassesPerSlice = 4;
  std::vector<std::vector<Slice>> slices(threads);
  const auto start = clock::now();
  const auto end = start + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(seconds));
  std::atomic<std::size_t> ready{0};
  const auto probe = [&](std::size_t t) {
    MemberArrays arrays(kGrains);
    std::vector<Slice>& mine = slices[t];
    mine.reserve(static_cast<std::size_t>(seconds * 4e5));
    ready.fetch_add(1);
    while (ready.load() < threads) {
    }
    for (auto t0 = clock::now(); t0 < end; t0 = clock::now()) {
      for (int k = 0; k < kPassesPerSlice; ++k) arrays.kick_drift(1e-4);
      const auto t1 = clock::now();
      mine.push_back({std::chrono::duration<double>(t0 - start).count(), std::chrono::duration<double, std::micro>(t1 - t0).count()});
    }
  };
  std::vector<std::thread> others;
  for (std::size_t t = 1; t < threads; ++t) others.emplace_back(probe, t);
  probe(0);
  for (auto& o : others) o.join();

  p.spell_probe_seconds = seconds;
  p.cores.assign(threads, {});
  const std::size_t bins = static_cast<std::size_t>(seconds / TeamProbe::kSpellBinSeconds) + 1;
  std::vector<std::vector<int>> fast_in_bin(threads, std::vector<int>(bins, -1));  // -1: no slice
  for (std::size_t t = 0; t < threads; ++t) {
    std::vector<double> us;
    for (const Slice& s : slices[t]) us.push_back(s.us);
    if (us.empty()) continue;
    std::sort(us.begin(), us.end());
    const auto at = [&](double f) { return us[std::min(us.size() - 1, static_cast<std::size_t>(f * static_cast<double>(us.size())))]; };
    TeamProbe::CoreSpeed& c = p.cores[t];
    c.p10_us = at(0.1);
    c.p50_us = at(0.5);
    c.p90_us = at(0.9);
    const double slow = TeamProbe::kSlowSlice * c.p10_us;
    c.slow_share = static_cast<double>(us.end() - std::upper_bound(us.begin(), us.end(), slow)) / static_cast<double>(us.size());
    std::vector<std::vector<double>> in_bin(bins);
    for (const Slice& s : slices[t])
      in_bin[std::min(bins - 1, static_cast<std::size_t>(s.start_s / TeamProbe::kSpellBinSeconds))].push_back(s.us);
    for (std::size_t b = 0; b < bins; ++b)
      if (!in_bin[b].empty()) fast_in_bin[t][b] = median(in_bin[b]) <= slow ? 1 : 0;
  }
  std::size_t counted = 0, all_fast = 0, mixed = 0;
  for (std::size_t b = 0; b < bins; ++b) {
    std::size_t fast = 0, seen = 0;
    for (std::size_t t = 0; t < threads; ++t)
      if (fast_in_bin[t][b] >= 0) ++seen, fast += static_cast<std::size_t>(fast_in_bin[t][b]);
    if (seen < threads) continue;  // a thread had no slice there (descheduled)
    ++counted;
    all_fast += fast == threads;
    mixed += fast > 0 && fast < threads;
  }
  p.bins_all_fast = counted ? static_cast<double>(all_fast) / static_cast<double>(counted) : 0.0;
  p.bins_mixed = counted ? static_cast<double>(mixed) / static_cast<double>(counted) : 0.0;
}

TeamProbe probe_team(std::size_t threads, std::size_t grains) {
  if (threads < 2 || threads > ThreadTeam::kMaxSize)
    throw core::ConfigError("bench --team: " + std::to_string(threads) + " threads: expected 2 to " +
                            std::to_string(ThreadTeam::kMaxSize));
  if (grains < threads || grains > 100'000'000)
    throw core::ConfigError("bench --team: a pass over " + std::to_string(grains) + " grains: expected " +
                            std::to_string(threads) + " to 100000000");
  TeamProbe p;
  p.threads = threads;
  p.grains = grains;
  // About 0.1 s a round for each figure, whatever the size.
  const int passes = static_cast<int>(std::clamp<std::size_t>(200'000'000 / (8 * grains + 1), 50, 200'000));
  std::vector<double> trip, empty, one, team_pass, shared_pass;
  for (int r = 0; r < kRounds; ++r) trip.push_back(line_round_trip_ns(200'000));
  ThreadTeam team(threads);
  std::vector<MemberArrays> members;
  members.reserve(threads);
  for (std::size_t t = 0; t < threads; ++t) members.emplace_back(block_of(grains, threads, t + 1).first - block_of(grains, threads, t).first);
  SharedArrays shared(grains, threads);
  constexpr double dt = 1e-4;
  for (int r = 0; r < kRounds; ++r) {
    empty.push_back(microseconds_per_call([&] { team.run(threads, [](std::size_t) noexcept {}); }, 200'000));
    one.push_back(microseconds_per_call([&] {
      for (auto& m : members) m.kick_drift(dt);
    }, passes));
    team_pass.push_back(microseconds_per_call([&] { team.run(threads, [&](std::size_t c) noexcept { members[c].kick_drift(dt); }); }, passes));
    shared_pass.push_back(microseconds_per_call([&] { team.run(threads, [&](std::size_t c) noexcept { shared.kick_drift(c, dt); }); }, passes));
  }
  p.line_round_trip_ns = median(trip);
  p.line_round_trip_min_ns = *std::min_element(trip.begin(), trip.end());
  p.line_round_trip_max_ns = *std::max_element(trip.begin(), trip.end());
  p.empty_run_us = median(empty);
  p.pass_one_thread_us = median(one);
  p.pass_team_us = median(team_pass);
  p.pass_team_shared_us = median(shared_pass);
  probe_core_speeds(p, threads, 1.0);
  return p;
}

namespace {
/// The rounds' spread: a host may move the two vCPUs between cores that share a cache (a round
/// trip of ≈ 70 ns here) and cores that do not (≈ 600 ns) while the probe runs.
std::string round_trip_range(const TeamProbe& p) {
  char text[64];
  std::snprintf(text, sizeof text, "  (rounds %.0f to %.0f)", p.line_round_trip_min_ns, p.line_round_trip_max_ns);
  return text;
}

/// The spell probe's lines: per thread its slices, then the bins.
std::string spells_text(const TeamProbe& p) {
  char text[256];
  std::snprintf(text, sizeof text,
                "# each core's speed: %zu threads at once, %.1f s of 4-pass slices over 4000 grains each\n", p.cores.size(),
                p.spell_probe_seconds);
  std::string out = text;
  for (std::size_t t = 0; t < p.cores.size(); ++t) {
    const TeamProbe::CoreSpeed& c = p.cores[t];
    std::snprintf(text, sizeof text,
                  "thread %zu: slice %.1f / %.1f / %.1f us (10th / 50th / 90th percentile); %.0f%% of slices slow (> %.1fx the 10th)\n",
                  t, c.p10_us, c.p50_us, c.p90_us, 100.0 * c.slow_share, TeamProbe::kSlowSlice);
    out += text;
  }
  std::snprintf(text, sizeof text,
                "%.0f ms bins: every thread fast %.0f%%, some fast and some slow %.0f%% (a team waits for the slow one)\n",
                1e3 * TeamProbe::kSpellBinSeconds, 100.0 * p.bins_all_fast, 100.0 * p.bins_mixed);
  return out + text;
}
}  // namespace

std::string team_probe_text(const TeamProbe& p) {
  // label, padded to one column, then the figure
  const auto line = [](const std::string& label, const char* format, double value) {
    char number[64];
    std::snprintf(number, sizeof number, format, value);
    return label + std::string(label.size() < 48 ? 48 - label.size() : 1, ' ') + number;
  };
  const auto speedup = [&](double team_us) {
    char text[32];
    std::snprintf(text, sizeof text, "  (%.2fx)", p.pass_one_thread_us / team_us);
    return std::string(text);
  };
  return "# dilatancy-sim " + std::string(core::build_info::version) +
         " bench --team: hand-offs between cores (medians of " + std::to_string(kRounds) + " rounds)\n" +
         line("cache line round trip between two threads", "%8.0f ns", p.line_round_trip_ns) +
         round_trip_range(p) + "\n" +
         line("team run of " + std::to_string(p.threads) + " threads with nothing to do", "%8.2f us", p.empty_run_us) + "\n" +
         line("kick-drift pass over " + std::to_string(p.grains) + " grains, 1 thread", "%8.2f us", p.pass_one_thread_us) +
         "\n" + line("the same on the team, a block a member", "%8.2f us", p.pass_team_us) + speedup(p.pass_team_us) +
         "\n" + line("the same, in the engine's [x | y] arrays", "%8.2f us", p.pass_team_shared_us) +
         speedup(p.pass_team_shared_us) + "\n" + spells_text(p);
}

std::string team_probe_json(const TeamProbe& p) {
  core::JsonWriter j;
  j.begin_object().field("version", std::string(core::build_info::version)).field("threads", p.threads);
  j.field("grains", p.grains).field("line_round_trip_ns", p.line_round_trip_ns)
      .field("line_round_trip_min_ns", p.line_round_trip_min_ns).field("line_round_trip_max_ns", p.line_round_trip_max_ns).field("empty_run_us", p.empty_run_us);
  j.field("pass_one_thread_us", p.pass_one_thread_us).field("pass_team_us", p.pass_team_us);
  j.field("pass_speedup", p.pass_one_thread_us / p.pass_team_us).field("pass_team_shared_us", p.pass_team_shared_us);
  j.field("pass_shared_speedup", p.pass_one_thread_us / p.pass_team_shared_us);
  j.field("spell_probe_seconds", p.spell_probe_seconds).key("cores").begin_array();
  for (const TeamProbe::CoreSpeed& c : p.cores)
    j.begin_object().field("slice_p10_us", c.p10_us).field("slice_p50_us", c.p50_us).field("slice_p90_us", c.p90_us)
        .field("slow_share", c.slow_share).end_object();
  j.end_array().field("bins_all_fast", p.bins_all_fast).field("bins_mixed", p.bins_mixed).end_object();
  return j.str();
}

}  // namespace dilatancy::parallel
