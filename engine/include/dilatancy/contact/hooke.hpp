#pragma once
/// The Hookean spring-dashpot normal law (SPEC §1).
#include "dilatancy/contact/contact.hpp"

namespace dilatancy::contact {

/// Hookean spring-dashpot, SPEC §1:  F = k ξ − (γ/2) v_n  along n = (r_i − r_j)/r, on i.
/// Positive F repels. The force is not clipped (the paper's law literally): near the end of a
/// contact the dashpot pulls (F < 0); wrap in NoTension to forbid that.
/// With the overlap ODE m_eff ξ̈ + (γ/2) ξ̇ + k ξ = 0 it has the closed forms of SPEC §7
/// (pair_class.hpp).
struct Hooke {
  double k;      // k', spring constant [m g / σ1]
  double gamma;  // γ', the swept damping [m sqrt(g/σ1)]

  [[nodiscard]] NormalForce force(const Contact& c) const noexcept {
    return {k * c.xi, -0.5 * gamma * c.v_n};
  }
  /// ½ k ξ² (SPEC §3).
  [[nodiscard]] double energy(const Contact& c) const noexcept { return 0.5 * k * c.xi * c.xi; }
};

static_assert(NormalLaw<Hooke>);

}  // namespace dilatancy::contact
