#pragma once
/// The fit of the reduced model's constants C1, C2 (SPEC §4–5) to the measured ⟨δ⟩(U, γ):
///
///   χ²(C1, C2) = Σ_i ((δ+(U_i, γ_i; C1, C2, φ, F) − ⟨δ⟩_i) / s_i)²
///
/// over the runs with ⟨δ⟩ ≥ a threshold ("a few disk diameters", where the theory claims to
/// hold), δ+ the reduced model's stable root (0 below U_c, reduced::evaluate_point), F(x) a
/// fitted scaling function, φ one area fraction for all points (the measured dilated-layer φ
/// averaged over the fitted runs, or a given value). C1 and φ enter only as the product C1 φ
/// (a = C1 φ σ/(γ² F³)), so φ cannot be fitted beside C1: C1 is fitted at the chosen φ.
///
/// Steps:
///   1. algebraic start: the balance divided by δ, δ² = C2 B U³ − C1 A U²/δ with
///      A = φσ/(γ²F³), B = 1/(σγ³F³), is linear in (C1, C2); weighted least squares with the
///      error of the left side, 2 δ s.
///   2. global stage (NLopt, bounds C ∈ [C_min, C_max], searched in ln C) on the geometric
///      residual χ² above; 3. local BOBYQA from the better of the global optimum and the start.
/// χ² jumps where a point crosses U_c (δ+ falls from δ_c to 0): derivative-free algorithms only.
#include <span>
#include <string>
#include <vector>

#include "dilatancy/fit/nlopt_minimizer.hpp"
#include "dilatancy/reduced/model_parameters.hpp"

namespace dilatancy::fit {

struct DilationPoint {
  double U = 0.0;      // [σ1/time]
  double gamma = 0.0;  // [1/time]
  double delta = 0.0;  // ⟨δ⟩ [σ1]
  double error = 0.0;  // s_i > 0 [σ1]
};

struct DilationFitOptions {
  double C_min = 1e-8, C_max = 1e8;  // bounds of C1 and C2
  MinimizerOptions minimizer;
};

/// The linear-in-(C1, C2) least-squares start (step 1).
struct AlgebraicStart {
  double C1 = 1.0, C2 = 1.0;  // clamped into [C_min, C_max]
  double raw_C1 = 0.0, raw_C2 = 0.0;  // the least-squares solution before clamping
  bool clamped = false;               // a raw value was ≤ 0 or outside the bounds
};

struct DilationFit {
  double C1 = 1.0, C2 = 1.0;
  double chi2 = 0.0;
  std::size_t n_points = 0;
  AlgebraicStart start;
  double start_chi2 = 0.0;          // χ² at the algebraic start
  Box box;                          // in ln C1, ln C2
  std::vector<int> on_bound;        // C1, C2: −1 lower, +1 upper, 0 inside
  std::vector<StageReport> stages;  // global, local
};

/// `model` supplies F, φ, σ, g; its C1 and C2 are ignored. NumericalError naming γ when F ≤ 0
/// at a point's γ; std::invalid_argument for fewer than two points.
[[nodiscard]] DilationFit fit_dilation(std::span<const DilationPoint> points,
                                       const reduced::ModelParameters& model,
                                       const DilationFitOptions& options);

/// A refit started from `from` (local stage only): the bootstrap's fit.
[[nodiscard]] DilationFit refit_dilation(const DilationFit& from,
                                         std::span<const DilationPoint> points,
                                         const reduced::ModelParameters& model,
                                         const DilationFitOptions& options);

[[nodiscard]] AlgebraicStart algebraic_start(std::span<const DilationPoint> points,
                                             const reduced::ModelParameters& model,
                                             const DilationFitOptions& options);

/// χ² of the model (with its C1, C2) against the points.
[[nodiscard]] double dilation_chi2(std::span<const DilationPoint> points,
                                   const reduced::ModelParameters& model);

/// δ+ of the model at (U, γ); 0 below U_c.
[[nodiscard]] double model_delta_plus(const reduced::ModelParameters& model, double U, double gamma);

/// A point whose U is the model's U_c(γ) to within a relative `tolerance`. χ² jumps there
/// (δ+ falls from δ_c to 0 just below U_c), so an optimum with a point at its jump is held by
/// that point's side of the step rather than by a minimum: the fitted C1, C2 move with it.
struct PointAtJump {
  std::size_t index = 0;  // into the points
  double U_c = 0.0;       // the model's, at the point's γ
  double delta_c = 0.0;   // δ+ just above U_c
};
[[nodiscard]] std::vector<PointAtJump> points_at_jump(std::span<const DilationPoint> points,
                                                      const reduced::ModelParameters& model,
                                                      double tolerance = 1e-4);

}  // namespace dilatancy::fit
