#pragma once
/// The constants of a run that the forces need (what is not integrated), and where the piston
/// lives in the integrated vector.
///
/// The piston is integrated together with the grains, as the last two entries of the same
/// vector: q = [x_0..x_{n-1} | y_0..y_{n-1} | X, Y], v likewise (Ẋ = U prescribed, Ẏ free).
/// One velocity-Verlet step then advances grains and piston consistently (the explicit piston
/// of SPEC §1); the neighbour lists and observers see only the grain blocks. A scene without a
/// top wall has no piston entries at all.
#include <cstddef>

#include "dilatancy/scene/box.hpp"
#include "dilatancy/scene/walls.hpp"
#include "dilatancy/state/state.hpp"

namespace dilatancy::dynamics {

struct SceneGeometry {
  state::Grains grains;
  scene::Box box{60.0};
  scene::WallRow bottom;       // empty: no bottom wall
  scene::WallRow top;          // empty: no piston
  bool piston_free = true;     // false: held at its Y (prescribed motion only)
  bool piston_external = false;  // Y integrated outside the system (SUNDIALS piston): a_Y = 0 here
  double piston_mass = 100.0;  // M [m]
  double piston_load = 0.0;    // P·Lx, downward [m g]
  double g = 1.0;              // gravity on grains and piston, along −y
  double U = 0.0;              // piston x velocity (prescribed)

  [[nodiscard]] bool has_piston() const noexcept { return top.size() > 0; }
  [[nodiscard]] std::size_t grain_count() const noexcept { return grains.size(); }
  /// Length of q and v: 2n, plus 2 for the piston.
  [[nodiscard]] std::size_t state_size() const noexcept {
    return 2 * grains.size() + (has_piston() ? 2 : 0);
  }
  /// Index of X in q (Y is the next one); only meaningful with a piston.
  [[nodiscard]] std::size_t piston_x_index() const noexcept { return 2 * grains.size(); }
  [[nodiscard]] std::size_t piston_y_index() const noexcept { return 2 * grains.size() + 1; }
};

}  // namespace dilatancy::dynamics
