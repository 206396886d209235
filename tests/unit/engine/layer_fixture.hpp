#pragma once
/// The dense test scene of the threads and spatial-order suites: a compressed layer between
/// both wall rows, a triangular lattice of `rows` × `columns` disks at spacing 0.99 (every
/// neighbour pair of unit disks overlaps by ~0.01, jittered by up to ±0.003), so nearly every
/// grain has six contacts and the contact network is one connected piece; random velocities
/// up to v_max, gravity, the free piston (M = 10, P = 1) pressing on the top row and sheared
/// at U = 5.
///
/// The options make the spatial-order variant: grain indices shuffled over the sites, so that
/// index order says nothing about position (as after the preparation's random insertion), and
/// every third grain of species 1 with radius 0.47 instead of 0.5 (so a permutation of the
/// radii that went wrong changes the forces). Without them the grains are numbered row by row
/// and monodisperse (the lattice is the point, not the mixture). The random numbers are drawn
/// in one fixed order (wall rows, the shuffle if any, each grain's x and y jitter, the
/// velocities), so a seed always gives the same scene bit for bit.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "dilatancy/dynamics/scene_geometry.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::dynamics::testing {

struct LayerScene {
  SceneGeometry geometry;
  state::Coords q, v;
};

struct LayerOptions {
  double v_max = 1.0;             // velocity components uniform in [−v_max, v_max]
  bool shuffled = false;          // grain i at a random lattice site instead of site i
  bool bidisperse = false;        // grains 0, 3, 6, …: species 1, radius 0.47 (else 0.5)
};

inline LayerScene compressed_sheared_layer(std::uint64_t seed, std::size_t rows, std::size_t columns,
                                           const LayerOptions& options = {}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  constexpr double a = 0.99;  // lattice spacing [σ1]
  const double Lx = a * static_cast<double>(columns);
  LayerScene sc;
  SceneGeometry& s = sc.geometry;
  s.box = scene::Box{Lx};
  s.bottom = scene::make_wall_row(Lx, rng);
  s.top = scene::make_wall_row(Lx, rng);
  s.g = 1.0;
  s.piston_free = true;
  s.piston_mass = 10.0;
  s.piston_load = 1.0 * Lx;
  s.U = 5.0;
  const std::size_t n = rows * columns;
  std::vector<std::size_t> site(n);  // grain i sits at lattice site site[i]
  std::iota(site.begin(), site.end(), 0);
  if (options.shuffled) std::shuffle(site.begin(), site.end(), rng);
  s.grains.radius.assign(n, 0.5);
  s.grains.species.assign(n, 0);
  if (options.bidisperse) {
    for (std::size_t i = 0; i < n; i += 3) {
      s.grains.species[i] = 1;
      s.grains.radius[i] = 0.47;
    }
  }
  state::Coords x(n), y(n);
  // Bottom disks reach y ≤ 1 (R ≤ 1): the first row overlaps the largest by at most 0.05.
  const double y0 = 1.45, row_step = a * std::sqrt(3.0) / 2.0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = site[i] / columns, c = site[i] % columns;
    x[i] = s.box.wrap(a * (static_cast<double>(c) + 0.5 * static_cast<double>(r % 2)) + 0.003 * unit(rng));
    y[i] = y0 + row_step * static_cast<double>(r) + 0.003 * unit(rng);
  }
  sc.q = x;
  sc.q.insert(sc.q.end(), y.begin(), y.end());
  sc.q.push_back(0.0);                                                 // X
  sc.q.push_back(y0 + row_step * static_cast<double>(rows - 1) + 1.45);  // Y: on the top row
  for (std::size_t k = 0; k < 2 * n; ++k) sc.v.push_back(options.v_max * unit(rng));
  sc.v.push_back(s.U);
  sc.v.push_back(0.0);
  return sc;
}

}  // namespace dilatancy::dynamics::testing
