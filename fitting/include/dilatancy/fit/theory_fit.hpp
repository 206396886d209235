#pragma once
/// The fits of the theory to a collected sweep (SPEC §5, issue 7; docs/fitting.md): the four
/// F(x) models of scaling_fit.hpp on the runs' (x, ⟨f⟩/γ), then C1, C2 of dilation_fit.hpp on
/// the runs' ⟨δ⟩(U, γ) with one of the fitted F, every parameter with bootstrap intervals
/// (bootstrap.hpp: runs resampled, every fit redone on each draw, so the intervals of C1, C2
/// carry the uncertainty of F and of the measured φ too), and the reduced-model parameters
/// the fit implies for `dilatancy-model phase --fit`.
///
///   const CollectedTable table = read_collected_table("sweep/collected.h5");
///   const FitReport report = fit_theory(table, FitOptions{});
///   write_fit_file("fit.h5", report, {...});       // fit_output.hpp
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/parameter.hpp"
#include "dilatancy/fit/bootstrap.hpp"
#include "dilatancy/fit/collected_table.hpp"
#include "dilatancy/fit/dilation_fit.hpp"
#include "dilatancy/fit/scaling_fit.hpp"
#include "dilatancy/reduced/model_parameters.hpp"

namespace dilatancy::fit {

/// The fits' parameters (flags of `dilatancy-fit fit`, attributes of /options in FIT.h5).
struct FitOptions {
  std::int64_t bootstrap = 200;      // bootstrap draws
  std::string bootstrap_mode = "runs";  // runs, conditions or two_stage (bootstrap.hpp)
  std::int64_t seed = 1;             // of the bootstrap and of NLopt's MLSL
  double delta_threshold = 3.0;      // ⟨δ⟩ ≥ this enters the C1, C2 fit [σ1]
  double F_error_floor = 0.01;       // error of F at least this fraction of F
  double delta_error_floor = 0.01;   // error of ⟨δ⟩ at least this fraction of ⟨δ⟩
  std::optional<double> phi;         // φ of the model; unset: the runs' measured φ
  std::string law;                   // "hooke"/"hertz"; empty: the table's only law
  std::string models = "all";        // the F(x) models to fit: "all" or names, comma-separated
  std::string F_model = "best_aic";  // the F(x) used with C1, C2; or one of the four names
  std::string global_algorithm = "mlsl_lds";  // or "direct_l"
  std::int64_t global_evaluations = 3000;
  std::int64_t local_evaluations = 5000;
  double exponent_min = 0.01, exponent_max = 3.0;
  double coefficient_max = 1000.0;
  double C_min = 1e-8, C_max = 1e8;
};

template <class Field>
void describe(FitOptions& o, Field&& field) {
  field("bootstrap", o.bootstrap, "bootstrap draws (runs resampled, every fit redone)",
        core::Bound{10.0, 1e6, false, false, "an integer in [10, 1000000]"});
  field("bootstrap_mode", o.bootstrap_mode,
        "what a bootstrap draw resamples: runs, conditions (all seeds of a (U, gamma')) or "
        "two_stage (conditions, then their seeds)");
  field("seed", o.seed, "seed of the bootstrap and of NLopt's random numbers",
        core::bounds::non_negative);
  field("delta_threshold", o.delta_threshold,
        "runs with <delta> >= this enter the C1, C2 fit [sigma1]", core::bounds::non_negative);
  field("F_error_floor", o.F_error_floor,
        "error of F = <f>/gamma at least this fraction of F", core::bounds::positive);
  field("delta_error_floor", o.delta_error_floor,
        "error of <delta> at least this fraction of <delta>", core::bounds::positive);
  field("phi", o.phi, "area fraction of the model (default: the runs' measured dilated-layer phi)",
        core::bounds::unit_interval_open_closed);
  field("law", o.law, "contact law of the runs to fit (default: the table's only law)");
  field("models", o.models,
        "F(x) models to fit: all, or a comma-separated list of three_term_alpha_fixed, "
        "three_term, pure_power, two_power");
  field("F_model", o.F_model,
        "F(x) used with C1, C2: best_aic, three_term_alpha_fixed, three_term, pure_power, two_power");
  field("global_algorithm", o.global_algorithm, "global stage: mlsl_lds or direct_l");
  field("global_evaluations", o.global_evaluations, "evaluation budget of the global stage",
        core::Bound{10.0, 1e8, false, false, "an integer in [10, 1e8]"});
  field("local_evaluations", o.local_evaluations, "evaluation budget of one local search",
        core::Bound{10.0, 1e8, false, false, "an integer in [10, 1e8]"});
  field("exponent_min", o.exponent_min, "lower bound of the exponents of F", core::bounds::finite);
  field("exponent_max", o.exponent_max, "upper bound of the exponents of F", core::bounds::finite);
  field("coefficient_max", o.coefficient_max, "bound |c| of the coefficients of F",
        core::bounds::positive);
  field("C_min", o.C_min, "lower bound of C1 and C2", core::bounds::positive);
  field("C_max", o.C_max, "upper bound of C1 and C2", core::bounds::positive);
}

/// ConfigError for inconsistent options (exponent_min >= exponent_max, C_min >= C_max, an
/// unknown model, F_model or global_algorithm, an F_model not among the models).
void validate(const FitOptions& o);

/// The models `models` names ("all": every one), in kScalingModels order.
[[nodiscard]] std::vector<ScalingModel> selected_models(const std::string& models);

/// One parameter of a fit, with its bootstrap spread.
struct ParameterResult {
  std::string name;
  double value = 0.0;
  bool derived = false;                 // a function of the fitted ones (no bounds)
  double lower_bound = 0.0, upper_bound = 0.0;
  int on_bound = 0;                     // −1 lower, +1 upper, 0 inside
  ParameterSpread spread;
  std::optional<double> paper;          // the paper's value, where it gives one
  std::string paper_note;               // how the paper states it
};

struct FitResult {
  std::string name;     // "three_term_alpha_fixed", ..., "dilation"
  std::string formula;  // what was fitted
  bool fitted = false;  // false: too few distinct points (see `skipped_because`)
  std::string skipped_because;
  std::vector<ParameterResult> parameters;
  std::vector<double> correlation;  // k×k row-major over all parameters (derived included)
  std::vector<double> draws;        // [accepted draws][k] row-major
  std::size_t accepted_draws = 0;
  std::size_t skipped_draws = 0;    // resamples with too few distinct points for this fit
  std::size_t failed_draws = 0;     // refits that failed (an exception; counted, excluded)
  std::size_t n_points = 0;
  std::size_t n_fitted_parameters = 0;
  double chi2 = 0.0, chi2_per_dof = 0.0, aic = 0.0, bic = 0.0;
  std::vector<StageReport> stages;
  [[nodiscard]] bool any_on_bound() const;
};

struct FitReport {
  std::string table_file;
  std::string law;
  double sigma = 1.0, g = 1.0;             // of the runs (must agree)
  std::vector<CollectedPoint> points;      // the table's points of `law`
  std::vector<double> F_error;             // per point: the error used for F
  std::vector<double> delta_error;         // per point: the error used for ⟨δ⟩
  std::vector<std::uint8_t> used_for_F, used_for_delta;
  std::vector<UcEstimate> uc;              // the table's U_c(γ') estimates of `law`

  std::vector<FitResult> scaling;          // kScalingModels order (unselected: not fitted)
  std::vector<reduced::ScalingFunction> scaling_functions;  // the same, as the reduced model's F
  std::string F_model;                     // the F used with C1, C2
  FitResult dilation;                      // C1, C2 and derived C1 phi, K = U_c/(σ γ F^{3/5})
  DilationFit dilation_fit;                // algebraic start, χ² at it, bounds
  double phi = 0.8;
  std::string phi_source;
  reduced::ModelParameters reduced_model;  // what `dilatancy-model --fit` uses

  FitOptions options;
  std::string options_text;                // canonical "key=value ..."
  std::size_t draws = 0;
  std::vector<std::string> warnings;
  double seconds = 0.0;                    // wall time of fit_theory
};

/// Everything above. ConfigError for a table without usable points, several laws without
/// `law`, runs that disagree on σ or g, or no F(x) model that can be fitted. C1, C2 are left
/// unfitted (dilation.fitted = false, with the reason and a warning) when fewer than 3 runs
/// lie above the threshold or the chosen F(x) ≤ 0 at one of their γ'.
[[nodiscard]] FitReport fit_theory(const CollectedTable& table, const FitOptions& options,
                                   const std::string& table_file = "");

/// The canonical text of the options, "key=value ..." (stored with the results).
[[nodiscard]] std::string options_text(FitOptions options);

}  // namespace dilatancy::fit
