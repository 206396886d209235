#include "dilatancy/sweep/sweep_command.hpp"

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/sweep/sweep_runner.hpp"

namespace dilatancy::sweep {

namespace {

using core::format_double;

std::size_t parse_row(const std::string& text, const std::string& where, std::size_t points) {
  std::size_t used = 0;
  long long row = -1;
  try {
    row = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || row < 0 || static_cast<std::size_t>(row) >= points)
    throw core::ConfigError(where + text + ": expected a manifest row in [0, " + std::to_string(points - 1) +
                            "] (the sweep has " + std::to_string(points) + " points)");
  return static_cast<std::size_t>(row);
}

int parse_jobs(const std::string& text) {
  std::size_t used = 0;
  int jobs = 0;
  try {
    jobs = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || jobs < 1 || jobs > 4096)
    throw core::ConfigError("--jobs " + text + ": expected an integer in [1, 4096]");
  return jobs;
}

/// DIR/refine-r/request.tsv: "law<TAB>gamma<TAB>U,U,..." per group, in shortest exact numbers.
std::string request_text(const std::vector<RefinementRequest>& requests) {
  std::string out = "# law\tgamma\tU (new values near U_c)\n";
  for (const auto& r : requests) {
    out += r.law + "\t" + format_double(r.gamma) + "\t";
    for (std::size_t i = 0; i < r.U.size(); ++i) {
      if (i > 0) out += ",";
      out += format_double(r.U[i]);
    }
    out += "\n";
  }
  return out;
}

std::vector<RefinementRequest> read_request(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<RefinementRequest> requests;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    RefinementRequest r;
    std::string gamma, values;
    if (!std::getline(fields, r.law, '\t') || !std::getline(fields, gamma, '\t') || !std::getline(fields, values))
      throw core::ConfigError(file.string() + ": line '" + line + "': expected law<TAB>gamma<TAB>U,U,...");
    try {
      r.gamma = std::stod(gamma);
      std::istringstream list(values);
      for (std::string u; std::getline(list, u, ',');) r.U.push_back(std::stod(u));
    } catch (const std::exception&) {
      throw core::ConfigError(file.string() + ": line '" + line + "': expected numbers for gamma and U");
    }
    requests.push_back(std::move(r));
  }
  return requests;
}

/// The refinement rounds after a finished local sweep (sweep_command.hpp). Returns the last
/// round's report, or nullopt when no round ran.
std::optional<SweepReport> refine_sweep(const SweepPlan& plan, const SweepStore& store, const RunnerOptions& options,
                                        const RefinementHook& refine,
                                        const std::function<void(const SweepReport&, const SweepStore&)>& print) {
  std::optional<SweepReport> last;
  for (std::int64_t round = 1; round <= plan.refine_rounds; ++round) {
    const SweepStore sub_store(store.dir() / ("refine-" + std::to_string(round)));
    const std::filesystem::path request_file = sub_store.dir() / "request.tsv";
    std::vector<RefinementRequest> requests;
    std::error_code ec;
    if (std::filesystem::exists(request_file, ec)) {
      requests = read_request(request_file);  // fixed when the round first started
    } else {
      requests = refine(store.dir());
      std::erase_if(requests, [](const RefinementRequest& r) { return r.U.empty(); });
      if (requests.empty()) {
        if (options.log) options.log("refinement round " + std::to_string(round) + ": no new U near U_c; done");
        break;
      }
      std::filesystem::create_directories(sub_store.dir());
      write_file_atomically(request_file, request_text(requests));
    }
    const SweepPlan sub = refinement_plan(plan, requests, [&](const SweepPoint& p) {
      return std::filesystem::absolute(store.prepared_file(p)).parent_path();
    });
    if (options.log) {
      std::string text = "refinement round " + std::to_string(round) + ":";
      for (const auto& r : requests) {
        text.append(" ").append(r.law).append(" gamma' = ").append(format_double(r.gamma)).append(": U =");
        for (const double u : r.U) text.append(" ").append(format_double(u));
        text += ";";
      }
      options.log(text + " " + std::to_string(sub.points.size()) + " points in " + sub_store.dir().string());
    }
    sub_store.initialize(sub);
    sub_store.write_manifest(sub);
    last = run_sweep(sub, sub_store, options);
    print(*last, sub_store);
    if (last->interrupted || !last->mine_done()) break;
  }
  return last;
}

}  // namespace

int sweep_command(core::CommandLine& cl, const std::string& command_line, const RefinementHook& refine) {
  const bool json = cl.take_switch("--json");
  const bool dry_run = cl.take_switch("--dry-run");
  const bool retry_failed = cl.take_switch("--retry-failed");
  const bool force = cl.take_switch("--force");
  const bool slurm = cl.take_switch("--slurm");
  const bool quiet = cl.take_switch("--quiet");
  const auto dir = cl.take_option("--dir");
  const auto jobs_text = cl.take_option("--jobs");
  const auto point_text = cl.take_option("--point");
  const auto positionals = cl.take_positionals();
  cl.require_all_consumed({"--json", "--dry-run", "--retry-failed", "--force", "--slurm", "--quiet", "--dir",
                           "--jobs", "--point", "--help"});
  if (positionals.size() != 1)
    throw core::ConfigError("sweep: expected one sweep file (sweep SWEEP.toml --dir DIR), got " +
                            std::to_string(positionals.size()));
  if (!dir || dir->empty()) throw core::ConfigError("sweep: --dir DIR is required (where the runs and the manifest go)");
  if (slurm && (point_text || dry_run))
    throw core::ConfigError("sweep --slurm: writes the job script only; drop --point / --dry-run");

  // Messages name the file as the user wrote it; the job script needs it absolute.
  const SweepPlan plan = load_sweep_plan(positionals[0]);
  const SweepStore store(std::filesystem::absolute(*dir).lexically_normal());

  RunnerOptions options;
  options.retry_failed = retry_failed;
  options.force = force;
  options.ranks = ranks_from_environment();
  if (point_text) {
    if (*point_text == "slurm") {
      const char* task = std::getenv("SLURM_ARRAY_TASK_ID");
      if (task == nullptr)
        throw core::ConfigError("--point slurm: SLURM_ARRAY_TASK_ID is not set (run it as a Slurm array task)");
      options.only_row = parse_row(task, "SLURM_ARRAY_TASK_ID = ", plan.points.size());
    } else {
      options.only_row = parse_row(*point_text, "--point ", plan.points.size());
    }
  }
  // One child per core, and no more: an MPI rank or an array task is given its own core(s).
  const int cores = available_cores();
  options.jobs = jobs_text ? parse_jobs(*jobs_text) : (options.only_row || options.ranks.size > 1) ? 1 : cores;
  const std::string prefix = options.ranks.size > 1 ? "sweep [rank " + std::to_string(options.ranks.rank) + "/" +
                                                          std::to_string(options.ranks.size) + "]: "
                                                    : "sweep: ";
  if (!quiet) options.log = [prefix](const std::string& line) { std::cerr << prefix << line << std::endl; };
  if (options.jobs > cores && options.log)
    options.log("--jobs " + std::to_string(options.jobs) + " is more than the " + std::to_string(cores) +
                " core(s) this process may use: the children will share them");

  if (dry_run) {
    store.verify(plan);
    const SweepReport report = inspect_sweep(plan, store, options);
    if (json) {
      std::cout << report_json(report, store);
    } else {
      std::cout << report_text(report, store) << "commands (each a child process; nothing was run):\n";
      for (const auto& o : report.points) {
        if (!o.mine) continue;
        std::cout << "  " << o.point->row << ": dilatancy-sim";
        for (const auto& a : child_arguments(store, *o.point, force)) std::cout << " " << a;
        std::cout << "\n";
      }
    }
    return core::kOk;
  }

  store.initialize(plan);
  store.write_manifest(plan);
  if (slurm) {
    const std::filesystem::path script = write_slurm_script(
        plan, store, std::filesystem::read_symlink("/proc/self/exe"), std::filesystem::absolute(plan.file), retry_failed, force, command_line);
    if (json) {
      core::JsonWriter j;
      j.begin_object().field("slurm_script", script.string());
      j.field("array", "0-" + std::to_string(plan.points.size() - 1)).field("points_total", plan.points.size());
      std::cout << j.end_object().str();
    } else {
      std::cout << "wrote " << script.string() << ": a job array of " << plan.points.size()
                << " tasks (one per manifest row)\nsubmit with: sbatch " << script.string() << "\n";
    }
    return core::kOk;
  }

  const SweepReport report = run_sweep(plan, store, options);
  std::cout << (json ? report_json(report, store) : report_text(report, store)) << std::flush;
  if (report.interrupted) return core::kInterrupted;
  if (!report.mine_done()) return core::kFailure;
  if (plan.refine_rounds == 0) return core::kOk;
  // Refinement needs every point's result, so it runs where the whole sweep did: locally.
  if (!refine || options.only_row || options.ranks.size > 1) {
    if (options.log)
      options.log("[sweep] refine = " + std::to_string(plan.refine_rounds) +
                  ": refinement runs in a local sweep only (not per --point, array task or MPI rank); "
                  "rerun the sweep locally to refine");
    return core::kOk;
  }
  // --json keeps one JSON document on stdout, the base sweep's; the rounds go to the log.
  const std::optional<SweepReport> refined =
      refine_sweep(plan, store, options, refine, [json](const SweepReport& r, const SweepStore& s) {
        if (!json) std::cout << report_text(r, s) << std::flush;
      });
  if (!refined) return core::kOk;
  if (refined->interrupted) return core::kInterrupted;
  return refined->mine_done() ? core::kOk : core::kFailure;
}

}  // namespace dilatancy::sweep
