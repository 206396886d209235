#include "dilatancy/contact/pair_class.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "dilatancy/core/error.hpp"

namespace dilatancy::contact {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void require_positive(const char* name, double value) {
  if (!(std::isfinite(value) && value > 0.0)) {
    throw core::ConfigError(std::string(name) + " = " + std::to_string(value) +
                            ": must be finite and > 0");
  }
}

}  // namespace

double effective_mass(double m_i, double m_j) noexcept { return 1.0 / (1.0 / m_i + 1.0 / m_j); }

double PairClass::natural_frequency() const noexcept { return std::sqrt(k / m_eff); }

double PairClass::decay_rate() const noexcept { return gamma / (4.0 * m_eff); }

double PairClass::damping_ratio() const noexcept { return gamma / (4.0 * std::sqrt(k * m_eff)); }

bool PairClass::overdamped() const noexcept { return damping_ratio() >= 1.0; }

double PairClass::damped_frequency() const noexcept {
  const double omega0 = natural_frequency();
  const double zeta = damping_ratio();
  // ω0 sqrt((1 − ζ)(1 + ζ)) rather than sqrt(ω0² − β²): no cancellation near ζ = 1.
  return overdamped() ? 0.0 : omega0 * std::sqrt((1.0 - zeta) * (1.0 + zeta));
}

double PairClass::contact_time() const noexcept {
  return overdamped() ? kInf : std::numbers::pi / damped_frequency();
}

double PairClass::restitution() const noexcept {
  const double zeta = damping_ratio();
  return overdamped() ? 0.0 : std::exp(-std::numbers::pi * zeta / std::sqrt(1.0 - zeta * zeta));
}

double PairClass::clipped_contact_time() const noexcept {
  // β and κ from ζ and ω0 (not γ/(4 m_eff)), so that the branch test and κ² = β² − ω0² agree
  // to the last bit at ζ ≈ 1 (else κ = sqrt(−0) can be NaN).
  const double omega0 = natural_frequency();
  const double zeta = damping_ratio();
  const double beta = zeta * omega0;
  if (!overdamped()) {
    // π − atan2(2βω, ω² − β²) = 2 atan2(ω, β): the same angle without cancellation as ω → 0.
    const double omega = damped_frequency();
    return omega > 0.0 ? 2.0 * std::atan2(omega, beta) / omega : 2.0 / beta;
  }
  const double kappa = omega0 * std::sqrt((zeta - 1.0) * (zeta + 1.0));
  // ln((β + κ)/(β − κ)) / κ = 2 atanh(κ/β) / κ, finite (→ 2/β) as κ → 0.
  return kappa > 0.0 ? 2.0 * std::atanh(kappa / beta) / kappa : 2.0 / beta;
}

double PairClass::clipped_restitution() const noexcept {
  const double omega0 = natural_frequency();
  const double zeta = damping_ratio();
  const double beta = zeta * omega0;
  const double t_f = clipped_contact_time();
  if (!overdamped()) return std::exp(-beta * t_f);
  const double kappa = omega0 * std::sqrt((zeta - 1.0) * (zeta + 1.0));
  // ξ = v0 (e^{r1 t} − e^{r2 t}) / (2κ), r1,2 = −β ± κ; at ξ̈ = 0, −ξ̇/v0 = (r1/r2) e^{r1 t_F}.
  return (beta - kappa) / (beta + kappa) * std::exp(-(beta - kappa) * t_f);
}

double PairClass::critical_time_step() const noexcept {
  const double zeta = damping_ratio();
  // 2/(sqrt(1+ζ²) + ζ) equals 2(sqrt(1+ζ²) − ζ) without cancellation at large ζ.
  return 2.0 / ((std::sqrt(1.0 + zeta * zeta) + zeta) * natural_frequency());
}

double gamma_from_restitution(double e, double k, double m_eff) {
  require_positive("k", k);
  require_positive("m_eff", m_eff);
  if (!(e >= 0.0 && e <= 1.0)) {
    throw core::ConfigError("restitution e = " + std::to_string(e) + ": must be in [0, 1]");
  }
  if (e == 0.0) return 4.0 * std::sqrt(k * m_eff);  // critical damping
  const double l = -std::log(e);
  const double zeta = l / std::sqrt(std::numbers::pi * std::numbers::pi + l * l);
  return 4.0 * zeta * std::sqrt(k * m_eff);
}

double gamma_from_damping_ratio(double zeta, double k, double m_eff) {
  require_positive("k", k);
  require_positive("m_eff", m_eff);
  if (!(std::isfinite(zeta) && zeta >= 0.0)) {
    throw core::ConfigError("damping ratio zeta = " + std::to_string(zeta) +
                            ": must be finite and >= 0");
  }
  return 4.0 * zeta * std::sqrt(k * m_eff);
}

double gamma_from_clipped_restitution(double e, double k, double m_eff) {
  require_positive("k", k);
  require_positive("m_eff", m_eff);
  if (!(e > 0.0 && e <= 1.0)) {
    throw core::ConfigError("clipped restitution e = " + std::to_string(e) +
                            ": must be in (0, 1]");
  }
  const double gamma_critical = 4.0 * std::sqrt(k * m_eff);
  const auto e_of = [&](double g) { return PairClass{m_eff, k, g}.clipped_restitution(); };
  double lo = 0.0;
  double hi = gamma_critical;
  while (e_of(hi) > e) {  // clipped e > 0 for every finite γ: widen until bracketed
    lo = hi;
    hi *= 2.0;
    if (!std::isfinite(hi)) {
      throw core::ConfigError("clipped restitution e = " + std::to_string(e) +
                              ": too small to reach with a finite gamma");
    }
  }
  for (int i = 0; i < 200 && hi - lo > 4.0 * std::numeric_limits<double>::epsilon() * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (e_of(mid) > e ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double hertz_restitution(const Hertz& law, double r_ij, double m_eff, double v0) noexcept {
  const double stiffness = law.k * std::sqrt(r_ij);  // k' sqrt(R_ij)
  return 1.0 - 1.15345 * (law.gamma / (2.0 * law.k)) * std::pow(stiffness / m_eff, 0.4) *
                   std::pow(v0, 0.2);
}

double hertz_contact_time(const Hertz& law, double r_ij, double m_eff, double v0) noexcept {
  return 3.218 * std::pow(m_eff / (law.k * std::sqrt(r_ij)), 0.4) * std::pow(v0, -0.2);
}

}  // namespace dilatancy::contact
