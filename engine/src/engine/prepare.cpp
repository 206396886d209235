#include "dilatancy/dynamics/prepare.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "dilatancy/core/build_info.hpp"
#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"
#include "dilatancy/io/atomic_output.hpp"
#include "dilatancy/io/h5_file.hpp"

namespace dilatancy::dynamics {

SceneGeometry build_geometry(const scene::SceneConfig& s, SceneRandom& random) {
  SceneGeometry g;
  g.box = scene::Box{s.box.Lx};
  const scene::WallRowConfig rows{s.walls.d_min, s.walls.d_max};
  if (s.walls.bottom) g.bottom = scene::make_wall_row(s.box.Lx, random.engine(), rows);
  if (s.walls.top) g.top = scene::make_wall_row(s.box.Lx, random.engine(), rows);

  const std::size_t n = static_cast<std::size_t>(scene::grain_count(s));
  std::vector<std::uint8_t> species(n, 0);
  if (!s.grains.x.empty()) {
    for (std::size_t i = 0; i < s.grains.species.size(); ++i)
      species[i] = static_cast<std::uint8_t>(s.grains.species[i]);
  } else {
    const auto large = static_cast<std::size_t>(std::llround(s.grains.fraction_large * static_cast<double>(n)));
    std::fill(species.begin(), species.begin() + static_cast<std::ptrdiff_t>(large), std::uint8_t{1});
    for (std::size_t i = n; i > 1; --i) std::swap(species[i - 1], species[random.index(i)]);  // Fisher–Yates
  }
  g.grains.species = species;
  g.grains.radius.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    g.grains.radius[i] = 0.5 * (species[i] ? s.grains.sigma2 : s.grains.sigma1);
  g.grains.mass = s.grains.mass;
  g.piston_mass = s.piston.M;
  g.piston_load = s.piston.P * s.box.Lx;
  g.piston_free = s.piston.motion == "free";
  g.g = s.gravity.g;
  g.U = s.shear.U;
  return g;
}

state::Coords insert_grains(const SceneGeometry& geometry, double area_fraction, SceneRandom& random) {
  const std::size_t n = geometry.grain_count();
  const auto& radius = geometry.grains.radius;
  const double Lx = geometry.box.Lx;
  double area = 0.0, r_max = 0.0;
  for (const double r : radius) {
    area += std::numbers::pi * r * r;
    r_max = std::max(r_max, r);
  }
  const double floor_y = scene::max_radius(geometry.bottom);
  const double y_lo = floor_y + r_max + 0.01;
  double height = std::max(area / (area_fraction * Lx), 2.0 * r_max);

  // Random sequential insertion on a grid of cells ≥ 2 R_max, periodic in x.
  const double cell = 2.0 * r_max > 0.0 ? 2.0 * r_max : 1.0;
  const std::size_t columns = std::max<std::size_t>(1, static_cast<std::size_t>(Lx / cell));
  const double cell_width = Lx / static_cast<double>(columns);
  std::vector<std::vector<std::uint32_t>> cells;
  auto row_of = [&](double y) { return static_cast<std::size_t>(std::max(0.0, (y - y_lo) / cell)); };
  state::Coords q(geometry.state_size(), 0.0);
  auto p = state::components(q, n);
  const scene::Box& box = geometry.box;
  for (std::size_t i = 0; i < n; ++i) {
    for (int attempt = 0;; ++attempt) {
      if (attempt == 2000) {  // the region is too full for this grain: make it taller
        height *= 1.05;
        attempt = 0;
      }
      const double x = random.uniform() * Lx;
      const double y = y_lo + random.uniform() * height;
      const std::size_t col = std::min(columns - 1, static_cast<std::size_t>(x / cell_width));
      const std::size_t row = row_of(y);
      bool free = true;
      for (std::size_t dr = (row == 0 ? 0 : row - 1); dr <= row + 1 && free; ++dr) {
        if (dr >= cells.size() / columns) continue;
        for (int dc = -1; dc <= 1 && free; ++dc) {
          const std::size_t c = (col + columns + static_cast<std::size_t>(static_cast<long>(columns) + dc)) % columns;
          for (const std::uint32_t j : cells[dr * columns + c]) {
            const double dx = box.dx(x, p.x[j]), dy = y - p.y[j];
            const double reach = radius[i] + radius[j];
            if (dx * dx + dy * dy < reach * reach) {
              free = false;
              break;
            }
          }
        }
      }
      if (!free) continue;
      p.x[i] = x;
      p.y[i] = y;
      if ((row + 1) * columns > cells.size()) cells.resize((row + 2) * columns);
      cells[row * columns + col].push_back(static_cast<std::uint32_t>(i));
      break;
    }
  }
  if (geometry.has_piston()) {
    double top = y_lo;
    for (std::size_t i = 0; i < n; ++i) top = std::max(top, p.y[i] + radius[i]);
    q[geometry.piston_x_index()] = 0.0;
    q[geometry.piston_y_index()] = top + scene::max_radius(geometry.top) + 0.05;
  }
  return q;
}

std::string preparation_key(scene::SceneConfig s) {
  // The preparation does not depend on the shear or on the run's length and sampling, nor on
  // where its file is kept, nor on integrator.threads (the same bits with any thread count; left
  // out, so states prepared before that key existed still match), nor on integrator.sort_every
  // (the preparation sorts at its own fixed cadence); it does depend on the engine's version,
  // on that cadence and on kPreparationRevision, which change the bits (states prepared before
  // are not reused).
  s.prepare.cache_dir.clear();
  std::string key = "# dilatancy " + std::string(core::build_info::version) + " prepared state\n";
  key += "# preparation revision " + std::to_string(kPreparationRevision) + ": half-step stepper's grains in cell order every " +
         std::to_string(kPreparationSortEvery) + " list rebuilds\n";
  scene::for_each_table(s, [&](std::string_view name, const core::FieldList& fields) {
    if (name == "shear" || name == "run") return;
    key.append("[").append(name).append("]\n");
    for (const auto& f : fields) {
      if (name == "integrator" && (f.key == "threads" || f.key == "sort_every")) continue;
      const std::string value = core::field_value_text(f);
      if (value.empty() || value == "[]") continue;
      key.append(f.key).append(" = ").append(value).append("\n");
    }
  });
  key += "[run]\nseed = " + std::to_string(s.run.seed) + "\n";
  return key;
}

std::filesystem::path preparation_file(const std::filesystem::path& folder, const std::string& key) {
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a, 64 bit
  for (const unsigned char c : key) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  char name[40];
  std::snprintf(name, sizeof name, "prepared-%016llx.h5", static_cast<unsigned long long>(hash));
  return folder / name;
}

std::optional<PreparedState> load_prepared(const std::filesystem::path& file, const std::string& key,
                                           const SceneGeometry& geometry) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return std::nullopt;
  const io::H5File h5 = io::H5File::open_read(file);
  const io::H5Group root = h5.root();
  const std::string schema = root.has_attribute("schema") ? root.read_string_attribute("schema") : "";
  if (schema != "dilatancy.prepared/1")
    throw core::ConfigError(file.string() + ": not a dilatancy prepared state (expected schema "
                            "dilatancy.prepared/1, found " + (schema.empty() ? "none" : schema) +
                            "; remove it to prepare again)");
  if (root.read_string_attribute("key") != key) return std::nullopt;  // a hash collision
  PreparedState p;
  p.q = root.read_doubles("q");
  p.v = root.read_doubles("v");
  if (p.q.size() != geometry.state_size() || p.v.size() != geometry.state_size() ||
      root.read_doubles("radius") != geometry.grains.radius)
    throw core::ConfigError(file.string() + ": prepared state does not match the scene (" +
                            std::to_string(p.q.size()) + " numbers, expected " +
                            std::to_string(geometry.state_size()) + ")");
  p.rest_height = root.read_double_attribute("rest_height");
  p.prepare_time = root.read_double_attribute("prepare_time");
  p.compress_time = root.read_double_attribute("compress_time");
  // Stored as a double (save_prepared); converting one outside int64's range is undefined
  // behaviour, so a damaged file is refused first (found by tests/fuzz, prepared_state).
  const double steps = root.read_double_attribute("steps");
  if (!(steps >= 0.0 && steps <= 0x1p53 && std::floor(steps) == steps))
    throw core::ConfigError(file.string() + ": attribute 'steps' = " + core::format_double(steps) +
                            ": expected an integer in [0, 2^53] (a damaged prepared state?)");
  p.steps = static_cast<std::int64_t>(steps);
  // save_prepared() writes a state at rest, all finite; anything else was damaged afterwards,
  // and a run started from it would only fail later, far from the cause.
  for (const auto& [name, values] : {std::pair{"q", &p.q}, {"v", &p.v}})
    for (std::size_t i = 0; i < values->size(); ++i)
      if (!std::isfinite((*values)[i]))
        throw core::ConfigError(file.string() + ": dataset '" + name + "' holds " +
                                core::format_double((*values)[i]) + " at index " + std::to_string(i) +
                                ": a prepared state holds finite numbers only (damaged file? remove it to "
                                "prepare again)");
  if (!(std::isfinite(p.rest_height) && p.rest_height > 0.0))
    throw core::ConfigError(file.string() + ": attribute rest_height = " + core::format_double(p.rest_height) +
                            ": expected a finite height > 0 (damaged file? remove it to prepare again)");
  p.reused = true;
  p.file = file;
  return p;
}

void save_prepared(const std::filesystem::path& file, const std::string& key, const PreparedState& p,
                   const SceneGeometry& geometry) {
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  io::AtomicOutput out(file);
  {
    io::H5File h5 = io::H5File::create(out.temporary());
    {
      const io::H5Group root = h5.root();
      io::write_provenance(root, "dilatancy-sim", "dilatancy.prepared/1", "prepare");
      root.attribute("key", std::string_view(key));
      root.attribute("rest_height", p.rest_height);
      root.attribute("prepare_time", p.prepare_time);
      root.attribute("compress_time", p.compress_time);
      root.attribute("steps", static_cast<double>(p.steps));
      root.write("q", p.q, {"sigma1", "positions [x... | y... | X, Y] at rest"});
      root.write("v", p.v, {"sigma1/time", "velocities, same layout"});
      root.write("radius", geometry.grains.radius, {"sigma1", "grain radii"});
    }
    h5.close();
  }
  out.commit();
}

}  // namespace dilatancy::dynamics
