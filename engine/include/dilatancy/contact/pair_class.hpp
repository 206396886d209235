#pragma once
/// The derived numbers of one class of damped contact (grain–grain, grain–bottom wall,
/// grain–piston), for reporting and for choosing γ from e or ζ (SPEC §1, §6, §7; STYLE P6).
///
/// The overlap of a head-on Hookean contact obeys (SPEC §7)
///   m_eff ξ̈ + (γ/2) ξ̇ + k ξ = 0,   ξ(0) = 0, ξ̇(0) = v0 > 0,
/// the same law and the same γ/2 for every pair class (SPEC §1); only m_eff differs:
/// 1/2 for two grains, 1 for a grain on a fixed wall disk, 100/101 on the piston.
#include "dilatancy/contact/hertz.hpp"

namespace dilatancy::contact {

/// m_i m_j / (m_i + m_j), written as 1/(1/m_i + 1/m_j) so that a fixed wall disk
/// (m_j = +∞) gives m_i (SPEC §7).
[[nodiscard]] double effective_mass(double m_i, double m_j) noexcept;

/// One Hookean pair class: the analytic collision of SPEC §7 and the stability limit of §6.
/// Every member is a closed form; none throws.
struct PairClass {
  double m_eff;  // effective mass [m]
  double k;      // k' [m g / σ1]
  double gamma;  // γ' [m sqrt(g/σ1)]

  /// ω0 = sqrt(k / m_eff) (SPEC §7).
  [[nodiscard]] double natural_frequency() const noexcept;
  /// β = γ / (4 m_eff): the dashpot is γ/2, so ξ̈ + 2β ξ̇ + ω0² ξ = 0 (SPEC §7).
  [[nodiscard]] double decay_rate() const noexcept;
  /// ζ = β / ω0 = γ / (4 sqrt(k m_eff)) (SPEC §6, §7; = γ/1264.9 for two grains, k' = 2e5).
  [[nodiscard]] double damping_ratio() const noexcept;
  /// ζ >= 1: the unclipped contact never ends (ξ → 0+ only as t → ∞).
  [[nodiscard]] bool overdamped() const noexcept;
  /// ω = sqrt(ω0² − β²); 0 when overdamped (SPEC §7).
  [[nodiscard]] double damped_frequency() const noexcept;

  /// Unclipped law, contact ends at ξ = 0 (SPEC §7): t_c = π / ω, independent of v0.
  /// +∞ when overdamped (ζ >= 1).
  [[nodiscard]] double contact_time() const noexcept;
  /// Unclipped law (SPEC §7): e = exp(−π ζ / sqrt(1 − ζ²)), independent of v0; 0 when ζ >= 1.
  [[nodiscard]] double restitution() const noexcept;

  /// NoTension<Hooke>, contact ends at F = 0 (ξ̈ = 0), SPEC §7:
  ///   t_F = [π − atan2(2βω, ω² − β²)] / ω = 2 atan2(ω, β) / ω   (ζ < 1; → 2/β as ζ → 1),
  /// evaluated in the second form, which does not cancel as ω → 0.
  /// Also finite when overdamped (the net force still reaches 0): with κ = sqrt(β² − ω0²),
  ///   t_F = ln((β + κ)/(β − κ)) / κ = 2 atanh(κ/β) / κ   (our extension of §7, derived from
  /// the same ODE).
  [[nodiscard]] double clipped_contact_time() const noexcept;
  /// NoTension<Hooke> (SPEC §7): e = exp(−β t_F) for ζ < 1, >= the unclipped e (the attractive
  /// tail is gone). Overdamped: e = ((β − κ)/(β + κ)) exp(−(β − κ) t_F), continuous at ζ = 1
  /// where both give exp(−2).
  [[nodiscard]] double clipped_restitution() const noexcept;

  /// The explicit stability limit of one damped contact (SPEC §6):
  ///   ω0 Δt < 2 (sqrt(1 + ζ²) − ζ)  ⇒  Δt_crit = 2 (sqrt(1 + ζ²) − ζ) / ω0.
  /// This is exactly the limit of dynamics::HalfStepVerlet on the linear contact (its
  /// characteristic polynomial λ² − (2 − 2βΔt − ω0²Δt²) λ + 1 − 2βΔt has a root −1 there).
  /// Several contacts per grain raise the effective ω0; treat this as an upper bound.
  [[nodiscard]] double critical_time_step() const noexcept;
};

/// γ for a wanted unclipped restitution e ∈ [0, 1] (SPEC §1 option, inverse of
/// PairClass::restitution): with L = −ln e, ζ = L / sqrt(π² + L²), γ = 4 ζ sqrt(k m_eff).
/// e = 0 gives critical damping ζ = 1, the smallest γ with e = 0.
/// Throws core::ConfigError if e, k or m_eff is out of range.
[[nodiscard]] double gamma_from_restitution(double e, double k, double m_eff);

/// γ for a wanted damping ratio ζ >= 0 (SPEC §1 option): γ = 4 ζ sqrt(k m_eff).
/// Throws core::ConfigError if ζ, k or m_eff is out of range.
[[nodiscard]] double gamma_from_damping_ratio(double zeta, double k, double m_eff);

/// γ for a wanted clipped restitution e ∈ (0, 1] (inverse of PairClass::clipped_restitution,
/// which falls monotonically with γ), found by bisection to round-off.
/// Throws core::ConfigError if e, k or m_eff is out of range.
[[nodiscard]] double gamma_from_clipped_restitution(double e, double k, double m_eff);

/// Hertzian head-on collision at impact speed v0, small dissipation (SPEC §7):
///   1 − e ≈ 1.15345 (γ'/(2k')) (k' sqrt(R_ij)/m_eff)^(2/5) v0^(1/5).
/// First order in γ': the relative error of 1 − e grows like (1 − e) itself.
[[nodiscard]] double hertz_restitution(const Hertz& law, double r_ij, double m_eff,
                                       double v0) noexcept;

/// Hertzian head-on contact time (SPEC §7, elastic limit):
///   t_c ≈ 3.218 (m_eff / (k' sqrt(R_ij)))^(2/5) v0^(−1/5).
[[nodiscard]] double hertz_contact_time(const Hertz& law, double r_ij, double m_eff,
                                        double v0) noexcept;

}  // namespace dilatancy::contact
