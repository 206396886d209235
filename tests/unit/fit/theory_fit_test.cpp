// The whole fit of a collected table (fit_theory) and its outputs: the sign question settled
// by data made with either sign, reproducibility from the seed, models skipped when the table
// has too few distinct γ', refusals of tables that cannot be fitted, and FIT.h5 / FIT.md
// carrying what `dilatancy-model --fit` and the reader need, with no NaN anywhere.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "dilatancy/core/error.hpp"
#include "dilatancy/fit/fit_output.hpp"
#include "dilatancy/fit/theory_fit.hpp"
#include "dilatancy/io/h5_file.hpp"
#include "synthetic_table.hpp"

namespace dilatancy::fit {
namespace {

namespace fs = std::filesystem;

reduced::ModelParameters simulated_truth(double c2) {
  reduced::ModelParameters m;
  m.C1 = 5e-4;
  m.C2 = 6e-3;
  m.F.c2 = c2;
  return m;
}

FitOptions quick() {
  FitOptions o;
  o.bootstrap = 30;
  o.global_evaluations = 400;
  return o;
}

const FitResult& model(const FitReport& r, const std::string& name) {
  for (const FitResult& f : r.scaling)
    if (f.name == name) return f;
  throw std::runtime_error("no model " + name);
}

TEST(TheoryFit, DataSettleTheSignQuestion) {
  // SPEC §4: printed, F = 0.035 + 2.781 x^(2/3) − 1.942 x^(5/9) has a minimum near x = 0.0077;
  // with + 1.942 (c2 = −1.942 here) it rises monotonically. Data made either way (2% noise,
  // γ' from 0.5 to 500) must give back that shape: a minimum within a factor 2 of 0.0077 and
  // a 95% interval of c2 above 0 for the printed sign; no minimum on the data's range and a
  // negative c2 for the other. (With + the two rising terms of close exponents are nearly
  // degenerate, so c2's interval is wide there: the shape, not c2's sign alone, is the answer.)
  for (const double c2 : {1.942, -1.942}) {
    std::mt19937_64 rng(11);
    testing::SyntheticDesign d;
    d.F_noise = 0.02;
    const FitReport r = fit_theory(testing::synthetic_table(simulated_truth(c2), d, rng), quick());
    const FitResult& f = model(r, "three_term_alpha_fixed");
    const ParameterResult& p = f.parameters[2];
    ASSERT_EQ(p.name, "c2");
    const reduced::ScalingFunction& F = r.scaling_functions[0];
    double x_min = 0.0, F_min = 1e300;
    for (const double x : reduced::log_spaced(1.0 / 500.0, 2.0, 400))
      if (F.value(x) < F_min) F_min = F.value(x), x_min = x;
    std::printf("[ measured ] data made with c2 = %+.3f: fitted c2 = %.4g, 68%% [%.4g, %.4g], "
                "95%% [%.4g, %.4g], beta = %.4g; min of F on the data at x = %.4g\n",
                c2, p.value, p.spread.ci68_lo, p.spread.ci68_hi, p.spread.ci95_lo,
                p.spread.ci95_hi, f.parameters[3].value, x_min);
    if (c2 > 0) {
      EXPECT_GT(p.spread.ci95_lo, 0.0);
      EXPECT_GT(x_min, 0.0077 / 2.0);
      EXPECT_LT(x_min, 0.0077 * 2.0);
    } else {
      EXPECT_LT(p.value, 0.0);
      EXPECT_EQ(x_min, 1.0 / 500.0) << "no interior minimum: F rises over the whole range";
    }
  }
}

TEST(TheoryFit, TheSeedMakesTheBootstrapReproducible) {
  std::mt19937_64 rng(4);
  const CollectedTable table = testing::synthetic_table(simulated_truth(1.942), {}, rng);
  FitOptions o = quick();
  const FitReport a = fit_theory(table, o), b = fit_theory(table, o);
  o.seed = 2;
  const FitReport c = fit_theory(table, o);
  for (std::size_t m = 0; m < a.scaling.size(); ++m) {
    EXPECT_EQ(a.scaling[m].draws, b.scaling[m].draws) << a.scaling[m].name;
    EXPECT_NE(a.scaling[m].draws, c.scaling[m].draws) << a.scaling[m].name;
    EXPECT_EQ(a.scaling[m].parameters[0].value, c.scaling[m].parameters[0].value)
        << "the point estimate does not depend on the bootstrap's seed";
  }
  EXPECT_EQ(a.dilation.draws, b.dilation.draws);
  EXPECT_TRUE(a.dilation.fitted);
  // Every draw is accounted for; a draw whose refitted F(x) is ≤ 0 at a γ' of the C1, C2 fit
  // fails (counted, left out), which may happen now and then with 30 points.
  EXPECT_EQ(a.dilation.accepted_draws + a.dilation.failed_draws + a.dilation.skipped_draws, 30u);
  EXPECT_GE(a.dilation.accepted_draws, 27u) << a.dilation.failed_draws << " failed, "
                                            << a.dilation.skipped_draws << " skipped";
}

TEST(TheoryFit, SeveralSeedsPerConditionAreResampledAsGroups) {
  std::mt19937_64 rng(5);
  testing::SyntheticDesign d;
  d.seeds = 3;
  d.gammas = reduced::log_spaced(0.5, 500.0, 8);
  const FitReport r = fit_theory(testing::synthetic_table(simulated_truth(1.942), d, rng), quick());
  EXPECT_EQ(r.points.size(), 8u * 3u * 3u);
  EXPECT_EQ(model(r, "pure_power").accepted_draws, 30u);
}

TEST(TheoryFit, ModelsNeedingMoreGammasThanTheTableHasAreSkipped) {
  // Three γ' values: pure_power (2 parameters) can be fitted, the others cannot; best_aic
  // then uses pure_power for C1, C2.
  std::mt19937_64 rng(6);
  testing::SyntheticDesign d;
  d.gammas = {2.0, 10.0, 50.0};
  d.Us = {5.0, 10.0, 20.0, 40.0, 80.0};
  const FitReport r = fit_theory(testing::synthetic_table(simulated_truth(1.942), d, rng), quick());
  EXPECT_TRUE(model(r, "pure_power").fitted);
  EXPECT_FALSE(model(r, "three_term").fitted);
  EXPECT_FALSE(model(r, "three_term_alpha_fixed").fitted);
  EXPECT_EQ(r.F_model, "pure_power");
  EXPECT_TRUE(r.dilation.fitted);
  bool warned = false;
  for (const std::string& w : r.warnings) warned = warned || w.find("three_term not fitted") != std::string::npos;
  EXPECT_TRUE(warned);
  FitOptions o = quick();
  o.F_model = "three_term";
  EXPECT_THROW((void)fit_theory(testing::synthetic_table(simulated_truth(1.942), d, rng), o),
               core::ConfigError);
}

TEST(TheoryFit, RefusesTablesItCannotFit) {
  std::mt19937_64 rng(7);
  CollectedTable table = testing::synthetic_table(simulated_truth(1.942), {}, rng);
  EXPECT_THROW((void)fit_theory(CollectedTable{}, quick()), core::ConfigError);
  CollectedTable mixed = table;
  mixed.points[0].law = "hertz";
  EXPECT_THROW((void)fit_theory(mixed, quick()), core::ConfigError);  // two laws, no --law
  FitOptions hooke = quick();
  hooke.law = "hooke";
  EXPECT_NO_THROW((void)fit_theory(mixed, hooke));
  CollectedTable sigma = table;
  sigma.points[3].sigma = 1.4;
  EXPECT_THROW((void)fit_theory(sigma, quick()), core::ConfigError);
  FitOptions bad = quick();
  bad.exponent_min = 2.0;
  bad.exponent_max = 1.0;
  EXPECT_THROW((void)fit_theory(table, bad), core::ConfigError);
  bad = quick();
  bad.models = "pure_power";
  bad.F_model = "three_term";
  EXPECT_THROW(validate(bad), core::ConfigError);
}

TEST(TheoryFit, PhiIsMeasuredGivenOrTheDefault) {
  std::mt19937_64 rng(9);
  CollectedTable table = testing::synthetic_table(simulated_truth(1.942), {}, rng);
  for (CollectedPoint& p : table.points) p.phi = 0.6;
  table.points[0].phi = std::nan("");  // a run without profiles does not enter the mean
  FitOptions o = quick();
  o.bootstrap = 10;
  o.models = "pure_power";
  EXPECT_DOUBLE_EQ(fit_theory(table, o).phi, 0.6);
  o.phi = 0.7;
  const FitReport given = fit_theory(table, o);
  EXPECT_DOUBLE_EQ(given.phi, 0.7);
  EXPECT_DOUBLE_EQ(given.reduced_model.phi, 0.7);
  o.phi.reset();
  for (CollectedPoint& p : table.points) p.phi = std::nan("");
  const FitReport none = fit_theory(table, o);
  EXPECT_DOUBLE_EQ(none.phi, 0.8);
  EXPECT_NE(none.phi_source.find("default"), std::string::npos);
}

/// Every float dataset under `g`, recursively, is finite.
void expect_finite(const io::H5Group& g) {
  for (const std::string& name : g.member_names()) {
    bool is_group = false;  // H5Group opens only groups: a dataset throws
    try {
      (void)g.open_group(name);
      is_group = true;
    } catch (const std::exception&) {
    }
    if (is_group) {
      expect_finite(g.open_group(name));
      continue;
    }
    for (const double v : g.read_doubles(name)) EXPECT_TRUE(std::isfinite(v)) << g.name() << "/" << name;
  }
}

TEST(FitOutput, TheFileCarriesTheReducedModelAndNoNaN) {
  std::mt19937_64 rng(8);
  CollectedTable table = testing::synthetic_table(simulated_truth(1.942), {}, rng);
  table.points[2].phi = std::nan("");  // a run without profiles
  UcEstimate uc;
  uc.gamma = 10.0;
  uc.U_c = 3.0;
  uc.U_c_error = 0.2;
  uc.law = "hooke";
  uc.estimated = uc.bracketed = true;
  table.uc.push_back(uc);
  UcEstimate none = uc;  // not estimated: U_c is NaN and must not reach the file
  none.gamma = 20.0;
  none.estimated = false;
  none.U_c = none.U_c_error = std::nan("");
  table.uc.push_back(none);
  const FitReport r = fit_theory(table, quick(), "synthetic.h5");
  const fs::path file = fs::temp_directory_path() / "dilatancy_fit_output_test.h5";
  write_fit_file(file, r, {"test", "collect", "0.1.0", "sweep"});
  const io::H5File h5 = io::H5File::open_read(file);
  const io::H5Group root = h5.root();
  EXPECT_EQ(root.read_string_attribute("schema"), kFitSchema);
  const io::H5Group rm = root.open_group("reduced_model");
  EXPECT_EQ(rm.read_double_attribute("C1"), r.reduced_model.C1);
  EXPECT_EQ(rm.read_double_attribute("C2"), r.reduced_model.C2);
  EXPECT_EQ(rm.read_double_attribute("phi"), r.phi);
  EXPECT_EQ(rm.read_double_attribute("beta"), r.reduced_model.F.beta);
  EXPECT_EQ(rm.read_string_attribute("F_model"), r.F_model);
  const io::H5Group f = root.open_group("fits").open_group("three_term_alpha_fixed");
  EXPECT_EQ(f.read_doubles("value").size(), 4u);
  EXPECT_EQ(f.dims("correlation"), (std::vector<std::uint64_t>{4, 4}));
  EXPECT_EQ(f.dims("draws"), (std::vector<std::uint64_t>{30, 4}));
  EXPECT_TRUE(f.open_group("nlopt").has("global"));
  EXPECT_EQ(root.open_group("uc").read_doubles("gamma").size(), 1u);
  EXPECT_EQ(root.open_group("data").read_bytes("phi_measured")[2], 0);
  expect_finite(root);
  fs::remove(file);

  const std::string md = fit_markdown(r);
  for (const char* text : {"0.55 +- 0.03", "2.781", "| c2 |", "C1_phi", "NLopt", "AIC"})
    EXPECT_NE(md.find(text), std::string::npos) << text;
}

}  // namespace
}  // namespace dilatancy::fit
