#pragma once
/// U_c(γ'), the shear velocity below which there is no dilation (SPEC §3): at fixed (law, γ'),
/// the U where the measured ⟨δ⟩(U) crosses one small-disk diameter, ⟨δ⟩ = σ1
/// (docs/reduction.md §8).
///
/// Method. Runs at the same U (several seeds) are averaged first. The crossing is found between
/// two neighbouring U with ⟨δ⟩ on either side of the threshold θ, and the straight line through
/// them is solved for ⟨δ⟩ = θ:
///
///   u_c = u_a + t (u_b − u_a),   t = (θ − δ_a) / (δ_b − δ_a),   u = U  (or ln U, `axis`)
///
/// Linear in U by default: for the convex rise δ ∝ U^(3/2) above U_c a straight line in U is
/// closer than one in ln U (which makes the curve more convex still). When no neighbouring pair
/// brackets θ, the line through the two points nearest to it (the two highest U when every ⟨δ⟩
/// is below θ, the two lowest when every one is above) is extrapolated, flagged
/// bracketed = false. Fewer than two distinct U: no estimate.
///
/// Error. First-order propagation of the two points' error bars ε_a, ε_b through u_c:
///
///   ε(u_c) = |u_b − u_a| / |δ_b − δ_a| · sqrt((1 − t)² ε_a² + t² ε_b²)
///
/// (ε(U_c) = U_c ε(u_c) on the ln U axis). It is exact to first order in ε/|δ_b − δ_a|; below
/// two error bars of separation the ratio's distribution has heavy tails and a warning says so.
/// It does not include the systematic error of the straight line itself (the model predicts a
/// jump of ⟨δ⟩ at U_c, SPEC §4): refining the U grid near U_c (suggest_refinement) shrinks it.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/core/parameter.hpp"
#include "dilatancy/fit/collected_table.hpp"

namespace dilatancy::fit {

/// Flags of `dilatancy-fit collect` for U_c.
struct UcOptions {
  std::optional<double> uc_threshold;  // ⟨δ⟩ level [σ1]; unset: each group's grains.sigma1
  std::string uc_axis = "U";           // "U" (linear) or "logU" (linear in ln U)
};
template <class Field>
void describe(UcOptions& o, Field&& field) {
  field("uc_threshold", o.uc_threshold,
        "<delta> level that defines U_c [sigma1] (default: the runs' grains.sigma1)",
        core::bounds::positive);
  field("uc_axis", o.uc_axis, "interpolation axis of U_c: \"U\" or \"logU\"");
}

/// ⟨δ⟩ at one U (the mean over the seeds run there).
struct DeltaAtU {
  double U = 0.0;      // [σ1/time]
  double delta = 0.0;  // [σ1]
  double error = 0.0;  // [σ1]
};

/// U_c of one group from its points (any order, distinct U). `axis` as UcOptions::uc_axis.
/// Fills every field of UcEstimate but gamma and law. ConfigError for an unknown axis.
[[nodiscard]] UcEstimate estimate_uc(std::vector<DeltaAtU> points, double threshold,
                                     std::string_view axis);

/// The points of one group averaged per U: ⟨δ⟩ the mean over seeds; its error the larger of
/// sqrt(Σ ε_i²)/n (the runs' own error bars) and s/sqrt(n) (their scatter, n ≥ 2), so that
/// seeds that disagree beyond their error bars widen the error instead of hiding. Rows with a
/// non-finite ⟨δ⟩ or error are left out.
[[nodiscard]] std::vector<DeltaAtU> average_over_seeds(const std::vector<CollectedPoint>& group);

/// U_c of every (law, γ') group of `points`, sorted by law then γ'.
[[nodiscard]] std::vector<UcEstimate> estimate_uc(const std::vector<CollectedPoint>& points,
                                                  const UcOptions& options);

/// Where to run next to pin U_c down (printed by --suggest-refinement): when bracketed, U_c and
/// the midpoints between U_c and the two bracketing U (halving the bracket on either side);
/// when extrapolated, U_c and U_c ± max(2 ε(U_c), 0.2 |U_c − nearest U|). Three significant
/// digits, positive, ascending; empty without an estimate.
[[nodiscard]] std::vector<double> suggest_refinement(const UcEstimate& estimate);

}  // namespace dilatancy::fit
