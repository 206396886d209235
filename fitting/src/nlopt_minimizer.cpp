#include "dilatancy/fit/nlopt_minimizer.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <new>
#include <stdexcept>

#include "dilatancy/core/error.hpp"

namespace dilatancy::fit {

namespace {

/// A value NLopt can compare with anything the objective returns; used only when the
/// objective itself breaks its promise of a finite value.
constexpr double kPenalty = 1e300;

/// The objective as NLopt sees it: the one place a void* is cast (STYLE P7).
struct Callback {
  const Objective* f = nullptr;
  nlopt::opt* opt = nullptr;
  std::exception_ptr error;

  static double call(unsigned n, const double* x, double* /*grad*/, void* self) noexcept {
    auto& me = *static_cast<Callback*>(self);
    try {
      const double v = (*me.f)(std::span<const double>(x, n));
      return std::isfinite(v) ? v : kPenalty;
    } catch (...) {
      me.error = std::current_exception();
      me.opt->force_stop();
      return kPenalty;
    }
  }
};

std::string stop_reason(int code, const std::string& stage) {
  switch (code) {
    case NLOPT_SUCCESS: return "success";
    case NLOPT_STOPVAL_REACHED: return "the objective reached its stop value";
    case NLOPT_FTOL_REACHED: return "converged: relative change of the objective below ftol_rel";
    case NLOPT_XTOL_REACHED: return "converged: relative step of every parameter below xtol_rel";
    case NLOPT_MAXEVAL_REACHED:
      return stage == "global"
                 ? "evaluation budget used (normal: the global stage has no other stop)"
                 : "evaluation budget used before convergence: the result may not be a minimum";
    case NLOPT_MAXTIME_REACHED: return "time budget used";
    case NLOPT_ROUNDOFF_LIMITED:
      return "stopped by round-off: the objective cannot be lowered further in double precision "
             "(usually at the minimum)";
    case NLOPT_FORCED_STOP: return "stopped by the objective (an error)";
    case NLOPT_INVALID_ARGS: return "NLopt refused the arguments (bounds or start)";
    case NLOPT_OUT_OF_MEMORY: return "out of memory";
    default: return "NLopt failure";
  }
}

std::vector<double> clamped(std::span<const double> x, const Box& box) {
  std::vector<double> out(x.begin(), x.end());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = std::clamp(out[i], box.lower[i], box.upper[i]);
  return out;
}

void check_box(const Box& box, std::size_t n) {
  if (box.lower.size() != n || box.upper.size() != n || n == 0)
    throw std::invalid_argument("minimizer: box and start differ in size");
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(box.lower[i]) || !std::isfinite(box.upper[i]) ||
        !(box.lower[i] < box.upper[i]))
      throw core::ConfigError("fit bounds [" + std::to_string(box.lower[i]) + ", " +
                              std::to_string(box.upper[i]) + "] of parameter " +
                              std::to_string(i) + ": expected finite lower < upper");
}

/// Runs `opt` from x, filling the report; rethrows what the objective threw.
MinimizerResult run(nlopt::opt& opt, const Objective& f, std::vector<double> x,
                    const std::string& stage, const std::string& algorithm_id,
                    std::uint64_t seed) {
  Callback cb{&f, &opt, nullptr};
  opt.set_min_objective(&Callback::call, &cb);
  nlopt::srand(static_cast<unsigned long>(seed));
  double value = kPenalty;
  int code = NLOPT_FAILURE;
  try {
    code = static_cast<int>(opt.optimize(x, value));
  } catch (const nlopt::roundoff_limited&) {
    code = NLOPT_ROUNDOFF_LIMITED;  // x and value hold the best point found
  } catch (const nlopt::forced_stop&) {
    code = NLOPT_FORCED_STOP;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw std::logic_error(std::string("NLopt invalid arguments: ") + e.what());
  } catch (const std::runtime_error&) {
    code = NLOPT_FAILURE;
  }
  if (cb.error) std::rethrow_exception(cb.error);
  MinimizerResult r;
  r.x = std::move(x);
  r.objective = value;
  r.report.stage = stage;
  r.report.algorithm = opt.get_algorithm_name();
  r.report.algorithm_id = algorithm_id;
  r.report.evaluations = opt.get_numevals();
  r.report.result_code = code;
  r.report.result_text = nlopt_result_to_string(static_cast<nlopt_result>(code));
  r.report.stop_reason = stop_reason(code, stage);
  r.report.objective = value;
  return r;
}

}  // namespace

GlobalAlgorithm parse_global_algorithm(const std::string& name, const std::string& key) {
  if (name == "mlsl_lds") return GlobalAlgorithm::mlsl_lds;
  if (name == "direct_l") return GlobalAlgorithm::direct_l;
  throw core::ConfigError(key + " = '" + name + "': expected mlsl_lds or direct_l");
}

std::string to_string(GlobalAlgorithm a) {
  return a == GlobalAlgorithm::mlsl_lds ? "mlsl_lds" : "direct_l";
}

MinimizerResult minimize_global(const Objective& f, const Box& box, std::span<const double> x0,
                                const MinimizerOptions& options) {
  const std::size_t n = x0.size();
  check_box(box, n);
  const bool mlsl = options.global == GlobalAlgorithm::mlsl_lds;
  nlopt::opt opt(mlsl ? nlopt::G_MLSL_LDS : nlopt::GN_DIRECT_L, static_cast<unsigned>(n));
  opt.set_lower_bounds(box.lower);
  opt.set_upper_bounds(box.upper);
  opt.set_maxeval(static_cast<int>(options.global_evaluations));
  if (mlsl) {
    // MLSL's local searches: looser than the final polish (it only has to find basins).
    nlopt::opt local(nlopt::LN_BOBYQA, static_cast<unsigned>(n));
    local.set_xtol_rel(1e-6);
    local.set_ftol_rel(1e-10);
    local.set_maxeval(static_cast<int>(options.local_evaluations));
    opt.set_local_optimizer(local);
  }
  return run(opt, f, clamped(x0, box), "global", mlsl ? "G_MLSL_LDS+LN_BOBYQA" : "GN_DIRECT_L",
             options.seed);
}

MinimizerResult minimize_local(const Objective& f, const Box& box, std::span<const double> start,
                               const MinimizerOptions& options, const std::string& stage,
                               std::span<const double> initial_step) {
  const std::size_t n = start.size();
  check_box(box, n);
  // NLopt's BOBYQA also takes n = 1 (its model interpolates 2n + 1 = 3 points), so the same
  // algorithm serves every fit, the one-exponent profiles included.
  nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(n));
  opt.set_lower_bounds(box.lower);
  opt.set_upper_bounds(box.upper);
  opt.set_maxeval(static_cast<int>(options.local_evaluations));
  opt.set_xtol_rel(options.xtol_rel);
  opt.set_ftol_rel(options.ftol_rel);
  std::vector<double> step(initial_step.begin(), initial_step.end());
  if (step.size() != n) {
    step.resize(n);
    for (std::size_t i = 0; i < n; ++i) step[i] = 0.1 * (box.upper[i] - box.lower[i]);
  }
  opt.set_initial_step(step);
  return run(opt, f, clamped(start, box), stage, "LN_BOBYQA", options.seed);
}

std::vector<int> on_bounds(std::span<const double> x, const Box& box, double relative_tolerance) {
  std::vector<int> flags(x.size(), 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double tol = relative_tolerance * (box.upper[i] - box.lower[i]);
    if (x[i] <= box.lower[i] + tol) flags[i] = -1;
    else if (x[i] >= box.upper[i] - tol) flags[i] = +1;
  }
  return flags;
}

}  // namespace dilatancy::fit
