#pragma once
/// What `dilatancy-fit fit` writes (docs/fitting.md §6): FIT.h5 with every fit, the data it
/// used and the curves the pictures draw, and FIT.md, the summary table with the paper's values
/// beside ours. Both atomically (NAME.partial, then renamed).
///
/// FIT.h5 (schema "dilatancy.fit/1"):
///   /              provenance (tool, schema, dilatancy_version, git_hash, command_line), table,
///                  table_created_by, law, F_model, phi, phi_source, bootstrap, seed, options,
///                  seconds, warnings (string array, when there are any)
///   /options       every FitOptions key as an attribute
///   /data          the runs of the law: U, gamma, seed, mean_delta, mean_delta_error,
///                  delta_error (the error used), f_mean, f_mean_error, F, F_error (used), x,
///                  phi (0 where phi_measured = 0), phi_measured, used_for_F, used_for_delta
///   /uc            the table's estimated U_c(γ'): gamma, U_c, U_c_error, bracketed, and
///                  F (the chosen fit at that γ'), Uc_over_F35 = U_c / F^{3/5}, its error
///   /fits/NAME     one group per fit (three_term_alpha_fixed, three_term, pure_power,
///                  two_power, dilation): attributes fitted, formula, chi2, chi2_per_dof, aic,
///                  bic, delta_aic, delta_bic (F models: against the lowest), draws counts,
///                  parameter_names; datasets value, lower_bound, upper_bound, on_bound,
///                  derived, sd, ci68_lo, ci68_hi, ci95_lo, ci95_hi, paper_value,
///                  has_paper_value, correlation [k, k], draws [n, k]; a subgroup per NLopt
///                  stage (/fits/NAME/nlopt/{global,local,polish}); F models: scaling_function
///                  attributes c0 c1 alpha c2 beta (the reduced model's form)
///   /reduced_model attributes C1 C2 phi sigma g c0 c1 alpha c2 beta (ModelParameters' keys,
///                  read by `dilatancy-model --fit`), F_model; only when C1, C2 were fitted
///   /curves        F/{x, paper, MODEL...}; delta/{gamma, U, delta_plus [gamma, U], U_c,
///                  delta_c, defined}; collapse/{gamma, sqrt_b}; uc/{gamma, model, paper}
#include <filesystem>
#include <string>

#include "dilatancy/fit/theory_fit.hpp"

namespace dilatancy::fit {

inline constexpr std::string_view kFitSchema = "dilatancy.fit/1";

struct FitOutputContext {
  std::string command_line;
  std::string table_created_by, table_tool_version, sweep_dir;
};

void write_fit_file(const std::filesystem::path& file, const FitReport& report,
                    const FitOutputContext& context);

/// The summary table as markdown (FIT.md).
[[nodiscard]] std::string fit_markdown(const FitReport& report);

/// Writes `text` to `file` atomically.
void write_text_file(const std::filesystem::path& file, const std::string& text);

}  // namespace dilatancy::fit
