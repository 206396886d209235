// The dilated-layer definition on synthetic profiles with a known answer.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/dilated_layer.hpp"

namespace dilatancy::fit {
namespace {

/// A piston at Y = 60 over a packing whose flow decays exponentially with depth,
///   v_x(y) = U exp(−(Y − y)/ℓ),  φ(y) = φ_b − Δφ exp(−(Y − y)/ℓ)   (y < Y),
/// empty above Y, and a floor band φ = 0.4 for y < 1: bins of width 0.5.
struct Synthetic {
  double U = 14.0, Y = 60.0, ell = 4.0, phi_b = 0.84, dphi = 0.3;
  std::vector<double> y, vx, phi, T;
  Synthetic() {
    for (int i = 0; i < 150; ++i) {
      const double yc = 0.25 + 0.5 * i;
      const double e = yc < Y ? std::exp(-(Y - yc) / ell) : 0.0;
      y.push_back(yc);
      vx.push_back(U * e);
      phi.push_back(yc >= Y ? 0.0 : yc < 1.0 ? 0.4 : phi_b - dphi * e);
      T.push_back(yc < Y ? 2.0 * e : 0.0);
    }
  }
  [[nodiscard]] ProfileView view() const { return {y, vx, phi, T}; }
  /// Mean of φ(y) over [a, b] by the integral, for comparison with the bin average.
  [[nodiscard]] double phi_mean(double a, double b) const {
    const double integral = phi_b * (b - a) - dphi * ell * (std::exp(-(Y - b) / ell) - std::exp(-(Y - a) / ell));
    return integral / (b - a);
  }
};

TEST(DilatedLayer, ExponentialFlowProfile) {
  const Synthetic s;
  const DilatedLayer d = dilated_layer(s.view(), {s.U, s.Y, 1.0, 0.1});
  ASSERT_TRUE(d.found);
  EXPECT_FALSE(d.whole_packing);
  // v_x = 0.1 U at y_b = Y − ℓ ln 10 = 50.79. Linear interpolation of an exponential between
  // centres 0.5 apart errs by at most ℓ(Δy/ℓ)²/8 ≈ 0.008: allow 0.02.
  const double y_b = s.Y - s.ell * std::log(10.0);
  EXPECT_NEAR(d.bottom, y_b, 0.02);
  EXPECT_NEAR(d.thickness, s.ell * std::log(10.0), 0.02);
  // φ averaged over the bins in [y_b, Y − r_w] against the integral mean: the bin grid cuts the
  // interval at ±0.25, which moves a mean of a smooth profile by < 0.005.
  EXPECT_NEAR(d.phi, s.phi_mean(y_b, s.Y - 1.0), 0.005);
  EXPECT_NEAR(d.phi_bulk, s.phi_mean(1.0, y_b), 0.005);
  EXPECT_LT(d.phi, d.phi_bulk);  // the layer is the dilated one
  EXPECT_GT(d.temperature, 0.0);
}

TEST(DilatedLayer, ThresholdIsAParameter) {
  const Synthetic s;
  const DilatedLayer d = dilated_layer(s.view(), {s.U, s.Y, 1.0, 0.5});
  EXPECT_NEAR(d.thickness, s.ell * std::log(2.0), 0.02);  // v_x = U/2 at Y − ℓ ln 2
}

TEST(DilatedLayer, NoFlowAndWholePackingFlow) {
  Synthetic slow;
  for (double& v : slow.vx) v = 0.05 * slow.U;  // v_x < 0.1 U right under the piston
  const DilatedLayer none = dilated_layer(slow.view(), {slow.U, slow.Y, 1.0, 0.1});
  EXPECT_FALSE(none.found);
  EXPECT_EQ(none.thickness, 0.0);
  EXPECT_TRUE(std::isnan(none.phi));

  Synthetic plug;
  for (double& v : plug.vx) v = plug.U;  // the whole packing moves with the piston
  const DilatedLayer all = dilated_layer(plug.view(), {plug.U, plug.Y, 1.0, 0.1});
  EXPECT_TRUE(all.found && all.whole_packing);
  EXPECT_EQ(all.bottom, 0.0);
  EXPECT_EQ(all.thickness, plug.Y);
  EXPECT_TRUE(std::isnan(all.phi_bulk));  // no compact region left below
}

TEST(DilatedLayer, RefusesMismatchedProfilesAndNoShear) {
  const Synthetic s;
  const std::vector<double> short_vx(10, 1.0);
  EXPECT_THROW((void)dilated_layer({s.y, short_vx, s.phi, s.T}, {s.U, s.Y, 1.0, 0.1}),
               core::ConfigError);
  EXPECT_THROW((void)dilated_layer(s.view(), {0.0, s.Y, 1.0, 0.1}), core::ConfigError);
}

}  // namespace
}  // namespace dilatancy::fit
