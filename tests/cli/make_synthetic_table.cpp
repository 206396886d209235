// Writes a collected table made from a known reduced model (tests/unit/fit/synthetic_table.hpp)
// for fitcmd_cli_test.sh: 12 γ' from 0.5 to 500, U = 2 … 80, F with 3% noise, ⟨δ⟩ with 5%,
// and U_c(γ') of the model itself as the /uc part.
//   make_synthetic_table OUT.h5 [mixed]     mixed: every other run is marked "hertz"
#include <cstdio>
#include <random>
#include <string>

#include "dilatancy/fit/collected_table.hpp"
#include "dilatancy/reduced/balance_model.hpp"
#include "../unit/fit/synthetic_table.hpp"

int main(int argc, char** argv) {
  using namespace dilatancy;
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: make_synthetic_table OUT.h5 [mixed]\n");
    return 2;
  }
  reduced::ModelParameters truth;  // the paper's F(x), U_c from 3 to 26 over γ' = 1 … 100
  truth.C1 = 5e-3;
  truth.C2 = 6e-3;
  fit::testing::SyntheticDesign design;
  design.Us = {2.0, 5.0, 10.0, 20.0, 40.0, 80.0};
  std::mt19937_64 rng(2024);
  fit::CollectedTable table = fit::testing::synthetic_table(truth, design, rng);
  table.created_by = "make_synthetic_table";
  table.sweep_dir = "synthetic";
  for (const double gamma : design.gammas) {
    const reduced::GammaState g = reduced::evaluate_gamma(truth, gamma);
    fit::UcEstimate u;
    u.gamma = gamma;
    u.U_c = g.U_c;
    u.U_c_error = 0.05 * g.U_c;
    u.method = "the model's own U_c (synthetic)";
    u.bracketed = gamma < 100.0;
    u.law = "hooke";
    u.estimated = true;
    table.uc.push_back(u);
  }
  if (argc == 3 && std::string(argv[2]) == "mixed")
    for (std::size_t i = 0; i < table.points.size(); i += 2) table.points[i].law = "hertz";
  fit::write_collected_table(table, argv[1], "");
  return 0;
}
