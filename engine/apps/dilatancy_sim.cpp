// dilatancy-sim: the full disk simulation of SPEC §1–3.
//   run [SCENE.toml] --out RUN.h5 [--set table.key=value ...] [--resume] [--json] [--progress]
//   describe [SCENE.toml] [--set ...]      the resolved scene and its derived numbers
//   bench [--json] [--steps S] [--warmup W] [--cache DIR] [--case NAME ...]   speed, one core
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/command_line.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/core/tool_main.hpp"
#include "dilatancy/dynamics/bench.hpp"
#include "dilatancy/dynamics/run.hpp"

namespace {

using namespace dilatancy;

constexpr const char* kUsage = R"(usage: dilatancy-sim COMMAND [SCENE.toml] [options]

The sheared, compressed 2D layer of disks of SPEC §1-3 (Das, Hentschel, Procaccia).

commands:
  run [SCENE.toml] --out RUN.h5   prepare (or reuse the prepared state), shear, write RUN.h5
        --set table.key=value     override any scene key, e.g. --set shear.U=14 (repeatable)
        --resume                  continue a killed run from RUN.h5.checkpoint
        --json                    print the closing summary as one JSON object
        --progress / --quiet      progress line on stderr (default: only on a terminal)
  describe [SCENE.toml] [--set ...]   print the resolved scene and its derived numbers
  bench [--json] [--steps S] [--warmup W] [--cache DIR] [--case NAME] [--set ...]
        steps/s and ns per grain-step of the sheared scene on one core, with the breakdown
        (cases n4000_hooke n4000_hertz n1000_hooke n16000_hooke; prepared packings are
        kept in DIR, default build/bench-cache; see docs/performance.md)

Without SCENE.toml the built-in default is used: the paper's scene (N = 4000, Lx = 60, U = 14,
gamma' = 10, Hookean). Scene tables: [grains] [box] [walls] [piston] [gravity] [shear]
[contact] [integrator] [prepare] [run]; see examples/ and docs/output.md.
)";

struct Options {
  std::filesystem::path scene_file;
  std::vector<std::string> overrides;
  std::filesystem::path out;
  bool resume = false, json = false, progress = false;
};

Options parse(const std::string& command, core::CommandLine& cl) {
  Options o;
  o.json = cl.take_switch("--json");
  o.resume = cl.take_switch("--resume");
  const bool loud = cl.take_switch("--progress");
  const bool quiet = cl.take_switch("--quiet");
  o.progress = loud || (!quiet && isatty(STDERR_FILENO) != 0);
  o.overrides = cl.take_all("--set");
  if (auto out = cl.take_option("--out")) o.out = *out;
  const auto positionals = cl.take_positionals();
  if (positionals.size() > 1)
    throw core::ConfigError("'" + positionals[1] + "': expected one scene file, got " +
                            std::to_string(positionals.size()));
  if (!positionals.empty()) o.scene_file = positionals[0];
  cl.require_all_consumed({"--json", "--resume", "--progress", "--quiet", "--set", "--out", "--help"});
  if (command == "run" && o.out.empty())
    throw core::ConfigError("run: --out RUN.h5 is required (the file the run writes)");
  return o;
}

int run(const Options& o, const std::string& command_line) {
  scene::SceneConfig scene = scene::load_scene(o.scene_file, o.overrides);
  std::error_code ec;
  if (o.resume && std::filesystem::exists(o.out, ec) &&
      !std::filesystem::exists(o.out.string() + ".checkpoint", ec)) {
    std::cout << o.out.string() << " is complete: nothing to resume\n";
    return core::kOk;
  }
  dynamics::install_stop_handlers();
  dynamics::RunOptions options;
  options.out = o.out;
  options.resume = o.resume;
  options.progress = o.progress;
  options.command_line = command_line;
  if (!o.json) std::cout << "# dilatancy-sim " << core::build_info::version << ": resolved scene\n"
                         << dynamics::describe_scene(scene) << std::flush;
  const dynamics::RunSummary s = dynamics::run_scene(scene, options);
  if (o.json) {
    core::JsonWriter j;
    j.begin_object().field("file", s.file.string()).field("complete", !s.interrupted);
    j.field("grains", s.grains).field("has_piston", s.has_piston);
    if (s.has_piston) {
      j.field("rest_height", s.rest_height);
      j.field("mean_delta", s.mean_delta).field("mean_delta_error", s.mean_delta_error);
    } else {
      j.key("rest_height").null().key("mean_delta").null().key("mean_delta_error").null();
    }
    j.field("averaged_samples", s.averaged_samples).field("final_time", s.final_time);
    j.field("steps", s.steps).field("wall_seconds", s.wall_seconds);
    j.field("steps_per_second", s.steps_per_second);
    j.field("ns_per_grain_step", s.grains > 0 && s.steps_per_second > 0
                                     ? 1e9 / (s.steps_per_second * static_cast<double>(s.grains))
                                     : 0.0);
    j.field("energy_residual", s.energy_residual).field("dissipated", s.dissipated);
    j.field("prepared_file", s.prepared_file.string()).field("prepared_reused", s.prepared_reused);
    j.field("prepare_seconds", s.prepare_seconds).field("resumed", s.resumed);
    std::cout << j.end_object().str();
  } else {
    std::printf("%s %s: N = %lld, Ly(0) = %.6g, t = %.6g (%lld steps, %.3g steps/s)\n",
                s.interrupted ? "interrupted (checkpoint written; continue with --resume)" : "done",
                s.file.string().c_str(), static_cast<long long>(s.grains), s.rest_height, s.final_time,
                static_cast<long long>(s.steps), s.steps_per_second);
    if (s.has_piston)
      std::printf("<delta> = %.6g +- %.2g sigma1 (second half, %lld samples, 10-block error)\n", s.mean_delta,
                  s.mean_delta_error, static_cast<long long>(s.averaged_samples));
    else
      std::printf("no piston in this scene: no dilation to report\n");
    std::printf("energy residual %.3g against %.3g dissipated; prepared state %s%s\n", s.energy_residual,
                s.dissipated, s.prepared_file.empty() ? "(none)" : s.prepared_file.string().c_str(),
                s.prepared_reused ? " (reused)" : "");
  }
  return s.interrupted ? core::kInterrupted : core::kOk;
}

// --- bench ---------------------------------------------------------------------------------
int bench(core::CommandLine& cl) {
  dynamics::BenchOptions b;
  const bool json = cl.take_switch("--json");
  auto integer = [&](const char* flag, std::int64_t fallback) {
    const auto text = cl.take_option(flag);
    if (!text) return fallback;
    try {
      std::size_t used = 0;
      const long long v = std::stoll(*text, &used);
      if (used == text->size() && v >= 0) return static_cast<std::int64_t>(v);
    } catch (const std::exception&) {
    }
    throw core::ConfigError(std::string(flag) + " " + *text + ": expected an integer >= 0");
  };
  b.steps = integer("--steps", 0);
  b.warmup = integer("--warmup", b.warmup);
  if (auto cache = cl.take_option("--cache")) b.cache = *cache;
  b.only = cl.take_all("--case");
  b.overrides = cl.take_all("--set");
  cl.require_all_consumed({"--json", "--steps", "--warmup", "--cache", "--case", "--set", "--help"});
  b.log = [](const std::string& line) { std::cerr << "bench: " << line << std::endl; };
  const std::vector<dynamics::BenchResult> results = dynamics::run_bench(b);
  std::cout << (json ? dynamics::bench_json(results) : dynamics::bench_table(results)) << std::flush;
  return core::kOk;
}

}  // namespace

int main(int argc, char** argv) {
  const core::ToolInfo tool{"dilatancy-sim", kUsage, {"run", "describe", "bench"}};
  return core::run_tool(argc, argv, tool, [&](const std::string& command, core::CommandLine& cl) {
    if (command == "bench") return bench(cl);
    const Options o = parse(command, cl);
    if (command == "describe") {
      scene::SceneConfig scene = scene::load_scene(o.scene_file, o.overrides);
      std::cout << dynamics::describe_scene(scene);
      return static_cast<int>(core::kOk);
    }
    return run(o, core::joined_command_line(argc, argv));
  });
}
