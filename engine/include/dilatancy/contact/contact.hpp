#pragma once
/// One normal contact between two disks, and what a normal contact law is (SPEC §1, STYLE P1/P2).
///
/// Sign convention, written once for every law: for disks i and j with d = r_i − r_j
/// (minimum image), r = |d| and n = d / r,
///   ξ   = R_i + R_j − r          overlap, > 0 in contact
///   v_n = (v_i − v_j) · n         < 0 while the disks approach
///   F_i = (elastic + damping) n,  F_j = −F_i,
/// so a positive force pushes the disks apart.
#include <concepts>

namespace dilatancy::contact {

/// What a law sees of one contact. Laws are evaluated only for ξ > 0 (the caller's test).
struct Contact {
  double xi;    // ξ = R_i + R_j − r, overlap [σ1]
  double v_n;   // (v_i − v_j)·n, normal relative velocity [σ1 sqrt(g/σ1)]
  double r_ij;  // R_i R_j / (R_i + R_j), reduced radius [σ1]
};

/// The normal force on i along n, in two parts: the elastic part feeds the elastic energy, the
/// damping part the dissipated power −damping·v_n (SPEC §3), so the energy balance can be closed.
struct NormalForce {
  double elastic;  // [m g]
  double damping;  // [m g]
};

/// The net force on i along n (positive = repulsive).
[[nodiscard]] constexpr double net(const NormalForce& f) noexcept { return f.elastic + f.damping; }

/// A normal contact law: a small value type that sees one contact (STYLE P1). `energy` is the
/// elastic energy stored in the contact, whose −dE/dξ is the elastic part of the force.
template <class L>
concept NormalLaw = requires(const L& l, const Contact& c) {
  { l.force(c) } -> std::same_as<NormalForce>;
  { l.energy(c) } -> std::same_as<double>;
};

}  // namespace dilatancy::contact
