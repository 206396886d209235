#include "dilatancy/reduced/cubic_oracles.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <complex>
#include <vector>

namespace dilatancy::reduced::oracle {

namespace {

CubicRoots keep_real(const std::vector<std::complex<double>>& roots, double imag_tol) {
  double largest = 0.0;
  for (const auto& z : roots) largest = std::max(largest, std::abs(z));
  std::vector<double> real;
  for (const auto& z : roots)
    if (std::abs(z.imag()) <= imag_tol * largest) real.push_back(z.real());
  std::sort(real.begin(), real.end());
  CubicRoots out;
  out.count = static_cast<int>(real.size());
  std::copy(real.begin(), real.end(), out.values.begin());
  return out;
}

}  // namespace

CubicRoots cardano_roots(double p, double q, double imag_tol) {
  using C = std::complex<double>;
  // t³ + P t + Q = 0 with P = −p, Q = q:  t = C_k − P/(3 C_k),
  // C_k = ω^k · cbrt(−Q/2 + sqrt(Q²/4 + P³/27)) with principal complex branches.
  const double P = -p, Q = q;
  const C inner = std::sqrt(C(Q * Q / 4.0 + P * P * P / 27.0, 0.0));
  // Of the two equivalent signs of the square root take the one that adds magnitudes
  // (Q ≥ 0 here), or C → 0 by cancellation when p³ ≪ q² and the formula divides by it.
  const C base = std::pow(C(-Q / 2.0, 0.0) - inner, 1.0 / 3.0);
  const C omega(-0.5, std::sqrt(3.0) / 2.0);
  std::vector<C> roots;
  C ck = base;
  for (int k = 0; k < 3; ++k, ck *= omega) roots.push_back(ck - P / (3.0 * ck));
  return keep_real(roots, imag_tol);
}

CubicRoots companion_roots(double p, double q, double imag_tol) {
  // Balanced first: δ = s t with s = max(√p, ∛q) makes both coefficients of
  // t³ − (p/s²) t + q/s³ at most 1, so the eigenvalues are well conditioned whatever the
  // magnitudes of p and q (Eigen does not balance the matrix itself).
  const double s = std::max(std::sqrt(p), std::cbrt(q));
  Eigen::Matrix3d m;
  m << 0.0, 0.0, -q / (s * s * s),
       1.0, 0.0, p / (s * s),
       0.0, 1.0, 0.0;
  const Eigen::EigenSolver<Eigen::Matrix3d> solver(m, /*computeEigenvectors=*/false);
  std::vector<std::complex<double>> roots;
  for (int i = 0; i < 3; ++i) roots.push_back(s * solver.eigenvalues()[i]);
  return keep_real(roots, imag_tol);
}

}  // namespace dilatancy::reduced::oracle
