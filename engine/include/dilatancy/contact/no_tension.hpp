#pragma once
/// Optional clipping of net attraction (SPEC §1: off by default).
#include <algorithm>

#include "dilatancy/contact/contact.hpp"

namespace dilatancy::contact {

/// Wraps a law so that the net normal force never attracts: F = max(F_law, 0) (SPEC §1, STYLE P2).
/// Only the damping part is clipped, to −elastic, so the elastic energy (and its −dE/dξ) is the
/// wrapped law's; the clipped dashpot dissipates −damping·v_n as before. For Hooke the contact
/// then ends at F = 0 instead of ξ = 0, with the closed forms t_F, e of SPEC §7 (pair_class.hpp).
template <NormalLaw L>
struct NoTension {
  L law;

  [[nodiscard]] NormalForce force(const Contact& c) const noexcept {
    const NormalForce f = law.force(c);
    return {f.elastic, std::max(-f.elastic, f.damping)};  // net force >= 0
  }
  [[nodiscard]] double energy(const Contact& c) const noexcept { return law.energy(c); }
};

}  // namespace dilatancy::contact
