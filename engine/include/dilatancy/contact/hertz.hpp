#pragma once
/// The Hertzian normal law with damping ∝ sqrt(ξ) (SPEC §1).
#include <algorithm>
#include <cmath>

#include "dilatancy/contact/contact.hpp"

namespace dilatancy::contact {

/// Hertzian spring-dashpot, SPEC §1:
///   k_eff = k' sqrt(ξ R_ij),  γ_eff = γ' sqrt(ξ R_ij),  F = k_eff ξ − (γ_eff/2) v_n
/// along n = (r_i − r_j)/r, on i; positive F repels. Not clipped (wrap in NoTension).
/// Because both parts scale with sqrt(ξ), e depends on the impact speed (SPEC §7,
/// pair_class.hpp: hertz_restitution, hertz_contact_time).
struct Hertz {
  double k;      // k' [m g / σ1²]
  double gamma;  // γ' [m sqrt(g) / σ1^(3/2)]

  [[nodiscard]] NormalForce force(const Contact& c) const noexcept {
    const double s = root_overlap(c);
    return {k * s * c.xi, -0.5 * gamma * s * c.v_n};
  }
  /// (2/5) k' sqrt(R_ij) ξ^(5/2), whose −d/dξ is the elastic part above (SPEC §3).
  [[nodiscard]] double energy(const Contact& c) const noexcept {
    return 0.4 * k * root_overlap(c) * c.xi * c.xi;
  }

 private:
  /// sqrt(ξ R_ij). The max() costs one branch-free instruction and keeps a caller that
  /// evaluates a non-touching pair at zero force instead of NaN (SPEC §6: never silent NaN).
  [[nodiscard]] static double root_overlap(const Contact& c) noexcept {
    return std::sqrt(std::max(c.xi, 0.0) * c.r_ij);
  }
};

static_assert(NormalLaw<Hertz>);

}  // namespace dilatancy::contact
