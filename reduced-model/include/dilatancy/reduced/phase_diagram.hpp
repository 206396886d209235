#pragma once
/// The model over a (U, γ) grid (SPEC §4 "phase diagram"), a U-scan at one γ, and the
/// universal curve, with their HDF5 writers. Every value comes from evaluate_gamma /
/// evaluate_point, so a grid point equals the single-point result bit for bit.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dilatancy/reduced/balance_model.hpp"
#include "dilatancy/reduced/grid.hpp"

namespace dilatancy::reduced {

/// Fields are row-major [n_gamma][n_U]: value(i_gamma, i_U) = field[i_gamma * n_U + i_U].
/// Where a quantity is undefined (δ− and δ+ exponents below or at U_c) the field holds 0 and
/// the mask says so; no NaN is ever stored.
struct PhaseDiagram {
  std::vector<double> U, gamma;
  std::vector<GammaState> per_gamma;
  std::vector<double> delta_plus, delta_minus, asymptote, dlndelta_dlnU, dlndelta_dlngamma;
  std::vector<std::uint8_t> dilated;            // 1 where U ≥ U_c (δ+ > 0, δ− exists)
  std::vector<std::uint8_t> exponents_defined;  // 1 where U > U_c
};

[[nodiscard]] PhaseDiagram compute_phase_diagram(const ModelParameters& params,
                                                 const GridConfig& grid);

struct Scan {
  GammaState at_gamma;
  std::vector<PointState> points;
};
[[nodiscard]] Scan compute_scan(const ModelParameters& params, double gamma,
                                const GridConfig& grid);

/// u = U/U_c values for the universal curve: u = 1 exactly, then 1 + 10^s with s evenly
/// spaced in [−6, log10(u_max − 1)], so the √(u − 1) fold is resolved.
[[nodiscard]] std::vector<double> universal_u_values(double u_max, std::int64_t n);

/// What the writers record besides the data: the tool's command line, for provenance.
struct OutputContext {
  std::string_view command_line;
};

/// Measured ⟨δ⟩(U, γ) of simulated runs, drawn over the diagram (`phase --table`); written as
/// /measured/{U, gamma, mean_delta, mean_delta_error} with the attribute `source`.
struct MeasuredPoints {
  std::vector<double> U, gamma, mean_delta, mean_delta_error;
  std::string source;
};

void write_phase_diagram(const std::filesystem::path& file, const PhaseDiagram& pd,
                         ModelParameters params, GridConfig grid, const OutputContext& ctx,
                         const MeasuredPoints* measured = nullptr);
void write_scan(const std::filesystem::path& file, const Scan& scan, ModelParameters params,
                GridConfig grid, const OutputContext& ctx);
void write_universal(const std::filesystem::path& file, const std::vector<double>& u,
                     const OutputContext& ctx);

}  // namespace dilatancy::reduced
