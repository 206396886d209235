#pragma once
/// Bound-constrained minimisation with NLopt (SPEC §5), in the two stages every fit uses:
///
///   global  G_MLSL_LDS (multi-level single linkage on a Sobol low-discrepancy sequence, each
///           local search an LN_BOBYQA) or GN_DIRECT_L (locally biased DIRECT), over the whole
///           box; both need finite bounds and stop at their evaluation budget
///   local   LN_BOBYQA (Powell's bounded quadratic model) from a starting point, to xtol_rel
///
/// The objective is derivative-free (BOBYQA, DIRECT and MLSL-with-BOBYQA never ask for a
/// gradient). Each stage reports NLopt's algorithm name, the number of evaluations, the
/// result code with its meaning, and the objective it reached; a result that lies on a bound
/// is flagged per parameter (`on_bounds`). NLopt's C API sits behind nlopt.hpp's RAII `opt`;
/// the objective is passed through its one `void*` in nlopt_minimizer.cpp (STYLE P7), and an
/// exception thrown by the objective stops NLopt and is rethrown unchanged.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace dilatancy::fit {

/// The objective: parameters in, a finite value out (return a large finite penalty rather
/// than NaN or inf for parameters where the model is undefined).
using Objective = std::function<double(std::span<const double>)>;

struct Box {
  std::vector<double> lower, upper;  // finite, lower < upper
  [[nodiscard]] std::size_t size() const noexcept { return lower.size(); }
};

enum class GlobalAlgorithm { mlsl_lds, direct_l };

/// "mlsl_lds" / "direct_l"; ConfigError naming `key` for anything else.
[[nodiscard]] GlobalAlgorithm parse_global_algorithm(const std::string& name, const std::string& key);
[[nodiscard]] std::string to_string(GlobalAlgorithm a);

struct MinimizerOptions {
  GlobalAlgorithm global = GlobalAlgorithm::mlsl_lds;
  std::int64_t global_evaluations = 3000;  // budget of the global stage (it stops there)
  std::int64_t local_evaluations = 5000;   // budget of one local search
  double xtol_rel = 1e-10;                 // local stop: relative step in every parameter
  double ftol_rel = 1e-14;                 // local stop: relative change of the objective
  std::uint64_t seed = 1;                  // nlopt_srand before each stage: reproducible
};

/// What one NLopt stage did.
struct StageReport {
  std::string stage;             // "global", "local", "polish", "bootstrap"
  std::string algorithm;         // NLopt's name, e.g. "Multi-level single-linkage (MLSL), ..."
  std::string algorithm_id;      // "G_MLSL_LDS+LN_BOBYQA", "GN_DIRECT_L", "LN_BOBYQA"
  std::int64_t evaluations = 0;  // objective evaluations NLopt made
  int result_code = 0;           // nlopt_result: > 0 success, < 0 failure
  std::string result_text;       // e.g. "XTOL_REACHED", "MAXEVAL_REACHED", "ROUNDOFF_LIMITED"
  std::string stop_reason;       // one sentence: why it stopped and whether that is normal
  double objective = 0.0;        // the value reached
  /// NLopt's success codes, and ROUNDOFF_LIMITED (−4): BOBYQA's answer at a minimum it cannot
  /// refine further in double precision.
  [[nodiscard]] bool succeeded() const noexcept { return result_code > 0 || result_code == -4; }
  /// Succeeded and not stopped by its budget (MAXEVAL_REACHED = 5, MAXTIME_REACHED = 6): what
  /// a local stage must do; the global stages always stop at their budget.
  [[nodiscard]] bool converged() const noexcept {
    return succeeded() && result_code != 5 && result_code != 6;
  }
};

struct MinimizerResult {
  std::vector<double> x;
  double objective = 0.0;
  StageReport report;
};

/// Global stage over the whole box; x0 (inside the box) is NLopt's first point.
[[nodiscard]] MinimizerResult minimize_global(const Objective& f, const Box& box,
                                              std::span<const double> x0,
                                              const MinimizerOptions& options);

/// Local BOBYQA from `start` (clamped into the box). `initial_step`: BOBYQA's first trust
/// region per parameter (default a tenth of the box; smaller for a polish that starts at the
/// optimum).
[[nodiscard]] MinimizerResult minimize_local(const Objective& f, const Box& box,
                                             std::span<const double> start,
                                             const MinimizerOptions& options,
                                             const std::string& stage = "local",
                                             std::span<const double> initial_step = {});

/// Which bound each parameter lies on: -1 lower, +1 upper, 0 inside, within
/// `relative_tolerance` times the box width. BOBYQA lands on a bound exactly, but a bound can
/// also hold a fit without being reached exactly: two F(x) exponents that merge drive their
/// coefficients to ±c_max, and the optimum stops where they just fit (c = 999.9 of 1000), so
/// 0.1% of the box counts as "on the bound".
[[nodiscard]] std::vector<int> on_bounds(std::span<const double> x, const Box& box,
                                         double relative_tolerance = 1e-3);

}  // namespace dilatancy::fit
