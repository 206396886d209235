#pragma once
/// Independent solvers of δ³ − p δ + q = 0, kept as oracles for the trigonometric form in
/// cubic.hpp (tests and `dilatancy-model verify`). Neither is used to produce results.
#include "dilatancy/reduced/cubic.hpp"

namespace dilatancy::reduced::oracle {

/// Cardano's formula with complex principal branches (the paper's Eq. 15 generalised to all
/// three cube roots); roots whose imaginary part is below `imag_tol` times the largest root's
/// magnitude are kept as real.
[[nodiscard]] CubicRoots cardano_roots(double p, double q, double imag_tol = 1e-7);

/// Eigenvalues of the companion matrix (Eigen), real ones kept as above.
[[nodiscard]] CubicRoots companion_roots(double p, double q, double imag_tol = 1e-7);

}  // namespace dilatancy::reduced::oracle
