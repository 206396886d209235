#include "dilatancy/reduced/phase_diagram.hpp"

#include <cmath>

#include "dilatancy/core/fields.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::reduced {

PhaseDiagram compute_phase_diagram(const ModelParameters& params, const GridConfig& grid) {
  validate(grid);
  PhaseDiagram pd;
  pd.U = log_spaced(grid.U_min, grid.U_max, grid.n_U);
  pd.gamma = log_spaced(grid.gamma_min, grid.gamma_max, grid.n_gamma);
  const std::size_t nU = pd.U.size(), nG = pd.gamma.size(), n = nU * nG;
  for (auto* f : {&pd.delta_plus, &pd.delta_minus, &pd.asymptote, &pd.dlndelta_dlnU,
                  &pd.dlndelta_dlngamma})
    f->assign(n, 0.0);
  pd.dilated.assign(n, 0);
  pd.exponents_defined.assign(n, 0);
  pd.per_gamma.reserve(nG);
  for (std::size_t j = 0; j < nG; ++j) {
    const GammaState& g = pd.per_gamma.emplace_back(evaluate_gamma(params, pd.gamma[j]));
    for (std::size_t i = 0; i < nU; ++i) {
      const PointState p = evaluate_point(g, pd.U[i]);
      const std::size_t k = j * nU + i;
      pd.delta_plus[k] = p.delta_plus;
      pd.asymptote[k] = p.asymptote;
      if (p.delta_minus) {
        pd.delta_minus[k] = *p.delta_minus;
        pd.dilated[k] = 1;
      }
      if (p.dlndelta_dlnU) {
        pd.dlndelta_dlnU[k] = *p.dlndelta_dlnU;
        pd.dlndelta_dlngamma[k] = *p.dlndelta_dlngamma;
        pd.exponents_defined[k] = 1;
      }
    }
  }
  return pd;
}

Scan compute_scan(const ModelParameters& params, double gamma, const GridConfig& grid) {
  validate(grid);
  Scan s{evaluate_gamma(params, gamma), {}};
  for (const double U : log_spaced(grid.U_min, grid.U_max, grid.n_U))
    s.points.push_back(evaluate_point(s.at_gamma, U));
  return s;
}

std::vector<double> universal_u_values(double u_max, std::int64_t n) {
  std::vector<double> u{1.0};
  const double s_lo = -6.0, s_hi = std::log10(u_max - 1.0);
  for (std::int64_t i = 0; i + 1 < n; ++i)
    u.push_back(1.0 + std::pow(10.0, s_lo + (s_hi - s_lo) * static_cast<double>(i) /
                                              static_cast<double>(n - 2)));
  return u;
}

namespace {

using io::DatasetInfo;

void write_parameters(const io::H5Group& root, ModelParameters& params, GridConfig* grid) {
  const io::H5Group group = root.create_group("parameters");
  group.attributes(core::fields_of(params));
  if (grid != nullptr) group.attributes(core::fields_of(*grid));
}

std::vector<double> column(const std::vector<GammaState>& states, double GammaState::*member) {
  std::vector<double> v;
  v.reserve(states.size());
  for (const auto& s : states) v.push_back(s.*member);
  return v;
}

void write_per_gamma(const io::H5Group& group, const std::vector<GammaState>& states) {
  group.write("x", column(states, &GammaState::x), {"1", "scaling variable x = sqrt(g/sigma)/gamma"});
  group.write("F", column(states, &GammaState::F), {"1", "scaling function F(x) = <f>/gamma"});
  group.write("dlnF_dlnx", column(states, &GammaState::dlnF_dlnx),
              {"1", "local exponent d ln F / d ln x"});
  group.write("a", column(states, &GammaState::a),
              {"sigma1 time^2", "coefficient a = C1 phi sigma / (gamma^2 F^3)"});
  group.write("b", column(states, &GammaState::b),
              {"time^3 / sigma1^2", "coefficient b = C2 / (sigma gamma^3 F^3)"});
  group.write("U_c", column(states, &GammaState::U_c),
              {"sigma1/time", "critical shear velocity U_c = (27 a^2 / (4 b^3))^(1/5)"});
  group.write("delta_c", column(states, &GammaState::delta_c),
              {"sigma1", "dilation at the fold, delta_c = 3a / (2 b U_c)"});
  group.write("dlnUc_dlngamma", column(states, &GammaState::dlnUc_dlngamma),
              {"1", "local exponent d ln U_c / d ln gamma = 1 - (3/5) d ln F/d ln x"});
}

void write_file(const std::filesystem::path& file, std::string_view schema,
                const OutputContext& ctx, const auto& body) {
  io::AtomicOutput out(file);
  {
    io::H5File h5 = io::H5File::create(out.temporary());
    {
      const io::H5Group root = h5.root();
      io::write_provenance(root, "dilatancy-model", schema, ctx.command_line);
      body(root);
    }
    h5.close();
  }
  out.commit();
}

}  // namespace

void write_phase_diagram(const std::filesystem::path& file, const PhaseDiagram& pd,
                         ModelParameters params, GridConfig grid, const OutputContext& ctx,
                         const MeasuredPoints* measured) {
  write_file(file, "dilatancy.phase_diagram/1", ctx, [&](const io::H5Group& root) {
    if (measured != nullptr) {
      const io::H5Group m = root.create_group("measured");
      m.attribute("source", measured->source);
      m.write("U", measured->U, {"sigma1/time", "shear velocity U of each measured run"});
      m.write("gamma", measured->gamma, {"1/time", "damping gamma' of each measured run"});
      m.write("mean_delta", measured->mean_delta, {"sigma1", "its measured <delta>"});
      m.write("mean_delta_error", measured->mean_delta_error, {"sigma1", "the error of <delta>"});
    }
    write_parameters(root, params, &grid);
    const io::H5Group g = root.create_group("grid");
    g.write("U", pd.U, {"sigma1/time", "shear velocity U (log-spaced); column index of fields"});
    g.write("gamma", pd.gamma, {"1/time", "damping gamma (log-spaced); row index of fields"});
    write_per_gamma(root.create_group("per_gamma"), pd.per_gamma);
    const io::H5Group f = root.create_group("phase");
    const std::vector<std::uint64_t> dims{pd.gamma.size(), pd.U.size()};
    f.write("delta_plus", pd.delta_plus,
            {"sigma1", "stable dilation delta+ [gamma, U]; 0 below U_c (no dilation)"}, dims);
    f.write("delta_minus", pd.delta_minus,
            {"sigma1", "unstable threshold delta- [gamma, U]; 0 where dilated == 0 (undefined)"},
            dims);
    f.write("asymptote", pd.asymptote,
            {"sigma1", "large-U asymptote sqrt(b) U^(3/2) [gamma, U]"}, dims);
    f.write("dlndelta_dlnU", pd.dlndelta_dlnU,
            {"1", "local exponent d ln delta+ / d ln U [gamma, U]; 0 where exponents_defined == 0"},
            dims);
    f.write("dlndelta_dlngamma", pd.dlndelta_dlngamma,
            {"1", "local exponent d ln delta+ / d ln gamma [gamma, U]; 0 where exponents_defined == 0"},
            dims);
    f.write("dilated", pd.dilated, {"1", "1 where U >= U_c(gamma): delta+ > 0 and delta- exist"},
            dims);
    f.write("exponents_defined", pd.exponents_defined,
            {"1", "1 where U > U_c(gamma): the local exponents are finite"}, dims);
  });
}

void write_scan(const std::filesystem::path& file, const Scan& scan, ModelParameters params,
                GridConfig grid, const OutputContext& ctx) {
  write_file(file, "dilatancy.scan/1", ctx, [&](const io::H5Group& root) {
    write_parameters(root, params, &grid);
    const io::H5Group s = root.create_group("scan");
    const GammaState& g = scan.at_gamma;
    s.attribute("gamma", g.gamma);
    for (const auto& [name, value] :
         {std::pair{"x", g.x}, {"F", g.F}, {"dlnF_dlnx", g.dlnF_dlnx}, {"a", g.a}, {"b", g.b},
          {"U_c", g.U_c}, {"delta_c", g.delta_c}, {"dlnUc_dlngamma", g.dlnUc_dlngamma}})
      s.attribute(name, value);
    std::vector<double> U, plus, minus, negative, asymptote, slope;
    std::vector<std::uint8_t> dilated, defined;
    for (const auto& p : scan.points) {
      U.push_back(p.U);
      plus.push_back(p.delta_plus);
      minus.push_back(p.delta_minus.value_or(0.0));
      negative.push_back(p.roots.values[0]);
      asymptote.push_back(p.asymptote);
      slope.push_back(p.dlndelta_dlnU.value_or(0.0));
      dilated.push_back(p.delta_minus ? 1 : 0);
      defined.push_back(p.dlndelta_dlnU ? 1 : 0);
    }
    s.write("U", U, {"sigma1/time", "shear velocity U"});
    s.write("delta_plus", plus, {"sigma1", "stable dilation delta+; 0 below U_c"});
    s.write("delta_minus", minus, {"sigma1", "unstable threshold delta-; 0 where dilated == 0"});
    s.write("delta_negative", negative, {"sigma1", "the negative (unphysical) root"});
    s.write("asymptote", asymptote, {"sigma1", "large-U asymptote sqrt(b) U^(3/2)"});
    s.write("dlndelta_dlnU", slope,
            {"1", "local exponent d ln delta+ / d ln U; 0 where exponents_defined == 0"});
    s.write("dilated", dilated, {"1", "1 where U >= U_c"});
    s.write("exponents_defined", defined, {"1", "1 where U > U_c"});
  });
}

void write_universal(const std::filesystem::path& file, const std::vector<double>& u,
                     const OutputContext& ctx) {
  write_file(file, "dilatancy.universal/1", ctx, [&](const io::H5Group& root) {
    const io::H5Group g = root.create_group("universal");
    std::vector<double> plus, minus, fold_plus, fold_minus, next_plus, next_minus;
    for (const double ui : u) {
      const CubicRoots r = universal_roots(ui);
      plus.push_back(r.values[2]);
      minus.push_back(r.values[1]);
      const NearFold first = near_fold_expansion(ui, false), next = near_fold_expansion(ui, true);
      fold_plus.push_back(first.plus);
      fold_minus.push_back(first.minus);
      next_plus.push_back(next.plus);
      next_minus.push_back(next.minus);
    }
    g.write("u", u, {"1", "u = U / U_c (>= 1)"});
    g.write("delta_plus_over_delta_c", plus, {"1", "delta+ / delta_c, a function of u alone"});
    g.write("delta_minus_over_delta_c", minus, {"1", "delta- / delta_c, a function of u alone"});
    g.write("near_fold_plus", fold_plus, {"1", "1 + sqrt(5 (u-1) / 3)"});
    g.write("near_fold_minus", fold_minus, {"1", "1 - sqrt(5 (u-1) / 3)"});
    g.write("near_fold_plus_next_order", next_plus, {"1", "1 + sqrt(5 (u-1)/3) + (11/9)(u-1)"});
    g.write("near_fold_minus_next_order", next_minus, {"1", "1 - sqrt(5 (u-1)/3) + (11/9)(u-1)"});
  });
}

}  // namespace dilatancy::reduced
