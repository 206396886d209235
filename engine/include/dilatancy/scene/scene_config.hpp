#pragma once
/// A scene: everything SPEC §1–3 lets a user choose, as plain data described once (STYLE P6).
/// The TOML file has one table per struct below; `--set table.key=value` overrides any key.
/// Defaults are the paper's scene (N = 4000, Lx = 60, M = 100, P = 10, k' = 2e5, Δt = 1e-4).
/// A scene uses only what it names: walls, piston, gravity and the preparation can be left out
/// (walls.bottom / walls.top = false, gravity.g = 0, prepare.enabled = false), and grains can be
/// listed explicitly, so a two-disk collision is a scene file like the paper's run.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dilatancy/core/fields.hpp"
#include "dilatancy/core/parameter.hpp"

namespace dilatancy::scene {

namespace bounds = core::bounds;
inline constexpr core::Bound fraction{0.0, 1.0, false, false, "a number in [0, 1]"};
inline constexpr core::Bound count{0.0, 1e7, false, false, "an integer in [0, 10^7]"};

/// [grains] — the binary mixture (SPEC §1): equal masses, two diameters.
struct GrainsConfig {
  std::int64_t N = 4000;
  double sigma1 = 1.0;          // small diameter [σ1]
  double sigma2 = 1.4;          // large diameter [σ1]
  double fraction_large = 0.5;  // share of large grains
  double mass = 1.0;            // every grain [m]; mass does not scale with size
  /// Explicit grains (optional): then N is their number and no preparation inserts grains.
  std::vector<double> x, y, vx, vy, species;  // [σ1], [σ1/time], 0 = small, 1 = large
};
template <class F>
void describe(GrainsConfig& c, F&& field) {
  field("N", c.N, "number of grains (ignored when x, y list them)", count);
  field("sigma1", c.sigma1, "small-grain diameter [sigma1]", bounds::positive);
  field("sigma2", c.sigma2, "large-grain diameter [sigma1]", bounds::positive);
  field("fraction_large", c.fraction_large, "fraction of large grains", fraction);
  field("mass", c.mass, "mass of every grain [m]", bounds::positive);
  field("x", c.x, "explicit grain x positions [sigma1] (optional)", bounds::finite);
  field("y", c.y, "explicit grain y positions [sigma1] (optional)", bounds::finite);
  field("vx", c.vx, "explicit grain x velocities (optional, default 0)", bounds::finite);
  field("vy", c.vy, "explicit grain y velocities (optional, default 0)", bounds::finite);
  field("species", c.species, "explicit species, 0 small / 1 large (optional, default 0)",
        core::Bound{0.0, 1.0, false, false, "0 or 1"});
}

/// [box] — periodic in x (SPEC §1).
struct BoxConfig {
  double Lx = 60.0;  // [σ1]
};
template <class F>
void describe(BoxConfig& c, F&& field) {
  field("Lx", c.Lx, "periodic box width Lx [sigma1]", bounds::positive);
}

/// [walls] — rows of glued disks, diameters uniform in [d_min, d_max], centres on a line.
struct WallsConfig {
  bool bottom = true;  // fixed row at y = 0
  bool top = true;     // the piston's row (see [piston])
  double d_min = 1.0;  // [σ1]
  double d_max = 2.0;  // [σ1]
};
template <class F>
void describe(WallsConfig& c, F&& field) {
  field("bottom", c.bottom, "fixed bottom wall of glued disks at y = 0");
  field("top", c.top, "top wall (the piston) of glued disks");
  field("d_min", c.d_min, "smallest wall-disk diameter [sigma1]", bounds::positive);
  field("d_max", c.d_max, "largest wall-disk diameter [sigma1]", bounds::positive);
}

/// [piston] — the top wall: free in y, x velocity U, mass M, load P·Lx + M·g (SPEC §1).
struct PistonConfig {
  double M = 100.0;                    // [m]
  double P = 10.0;                     // force per length [m g / σ1]... per unit Lx
  std::string motion = "free";         // "free" (integrated in y) or "fixed" (held at Y0)
  std::string integrator = "auto";     // "explicit" (in the grains' vector), "sundials" (CVODE),
                                       // or "auto": sundials where the explicit piston would be
                                       // unstable or inaccurate (dynamics/stability.hpp)
  std::optional<double> Y0;            // initial height [σ1]; default: from the preparation
};
template <class F>
void describe(PistonConfig& c, F&& field) {
  field("M", c.M, "piston mass M [m]", bounds::positive);
  field("P", c.P, "pressure P: the load is P*Lx + M*g", bounds::non_negative);
  field("motion", c.motion, "\"free\" (y integrated) or \"fixed\" (held at Y0)");
  field("integrator", c.integrator,
        "piston integrator: \"explicit\", \"sundials\" (CVODE BDF, for light pistons) or \"auto\"");
  field("Y0", c.Y0, "initial piston height [sigma1] (default: from the preparation)",
        bounds::positive);
}

/// [gravity]
struct GravityConfig {
  double g = 1.0;  // on grains and piston, along −y
};
template <class F>
void describe(GravityConfig& c, F&& field) {
  field("g", c.g, "gravitational acceleration along -y", bounds::non_negative);
}

/// [shear]
struct ShearConfig {
  double U = 14.0;  // piston x velocity [σ1/time]
  /// The hysteresis protocol (SPEC §4 predicts bistability): U takes these values in order,
  /// each for an equal share of run.duration; empty, U stays at shear.U. shear.U must be the
  /// first plateau's value, so that the scene says what it starts at.
  std::vector<double> ramp;
};
template <class F>
void describe(ShearConfig& c, F&& field) {
  field("U", c.U, "piston x velocity U", bounds::non_negative);
  field("ramp", c.ramp, "U plateaus in order, each run.duration / their number long (optional)",
        bounds::non_negative);
}

/// The largest U a scene shears at: shear.U, or the top of its ramp.
[[nodiscard]] double max_shear_velocity(const ShearConfig& c);

/// [contact] — normal force only (SPEC §1). Damping as γ' (default 10), or for Hookean as a
/// restitution e or a damping ratio ζ of the grain–grain class; give at most one of the three.
struct ContactConfig {
  std::string law = "hooke";  // "hooke" or "hertz"
  double k = 2e5;             // k'
  std::optional<double> gamma, restitution, damping_ratio;
  bool clip_attraction = false;
};
template <class F>
void describe(ContactConfig& c, F&& field) {
  field("law", c.law, "\"hooke\" or \"hertz\"");
  field("k", c.k, "spring constant k'", bounds::positive);
  field("gamma", c.gamma, "damping gamma' (default 10)", bounds::non_negative);
  field("restitution", c.restitution, "grain-grain restitution e, instead of gamma (hooke)",
        core::Bound{0.0, 1.0, false, false, "a number in [0, 1]"});
  field("damping_ratio", c.damping_ratio, "grain-grain damping ratio zeta, instead of gamma (hooke)",
        bounds::non_negative);
  field("clip_attraction", c.clip_attraction, "clip net attractive contact forces to zero");
}

/// The most grain sub-steps per dt, asked (integrator.substeps) or automatic (the stability
/// check refuses a scene that would need more).
inline constexpr std::int64_t kMaxSubsteps = 10000;

/// ceil(ratio) sub-steps of dt for a ratio dt / (the step it needs), or none past kMaxSubsteps
/// (and for NaN): decided before the count is made an integer, whose cast past int64 is
/// undefined (contact.k = 2e50 asked for 3.7e22, tests/fuzz). Every automatic count goes
/// through here: the stability check's and the damping study's.
[[nodiscard]] inline std::optional<std::int64_t> substeps_within_limit(double ratio) noexcept {
  const double needed = std::ceil(ratio);
  if (!(needed <= static_cast<double>(kMaxSubsteps))) return std::nullopt;
  return static_cast<std::int64_t>(needed);
}

/// [integrator]
struct IntegratorConfig {
  double dt = 1e-4;
  std::string stepper = "half_step_verlet";  // or "velocity_verlet" (odeint's, for comparison)
  double skin = 0.3;                         // Verlet-list skin [σ1]
  std::int64_t substeps = 0;  // grain sub-steps per dt; 0 = as many as stability needs
  double max_overlap = 0.2;   // refuse / stop beyond this overlap / smaller diameter
  std::int64_t threads = 1;   // threads of the step; the results are the same bit for bit
  std::int64_t sort_every = 10;  // list rebuilds between renumberings in cell order; 0 = off
};
template <class F>
void describe(IntegratorConfig& c, F&& field) {
  field("dt", c.dt, "time step", bounds::positive);
  field("stepper", c.stepper, "\"half_step_verlet\" or \"velocity_verlet\" (odeint)");
  field("skin", c.skin, "neighbour-list skin [sigma1]", bounds::positive);
  field("substeps", c.substeps, "sub-steps per dt (0 = automatic, from the stability check)",
        core::Bound{0.0, static_cast<double>(kMaxSubsteps), false, false, "an integer in [0, 10000]"});
  field("max_overlap", c.max_overlap,
        "largest overlap / smaller diameter: refused by the check, stops a run",
        core::Bound{0.0, 1.0, true, false, "a number in (0, 1]"});
  field("threads", c.threads,
        "threads of the step (forces, neighbour lists, stepper); results bitwise independent of it",
        core::Bound{1.0, 64.0, false, false, "an integer in [1, 64]"});
  field("sort_every", c.sort_every,
        "neighbour-list rebuilds between renumberings of the grains in cell order (0 = off; "
        "half_step_verlet only; output stays in original grain order)",
        core::Bound{0.0, 1e6, false, false, "an integer in [0, 1000000]"});
}

/// [prepare] — SPEC §2: insertion, compression without gravity to P0, settling under gravity
/// and load with a global drag η until at rest.
struct PrepareConfig {
  bool enabled = true;
  double insert_area_fraction = 0.3;  // random insertion, no overlap
  double P0 = 0.1;                    // compression target pressure
  double compress_speed = 10.0;       // piston speed while compressing [σ1/time]
  double compress_drag = 0.3;         // η while compressing [1/time]
  double settle_drag = 2.0;           // η while settling
  double rest_kinetic_energy = 1e-8;  // per grain [m g σ1]: "at rest" below this …
  double rest_piston_speed = 1e-5;    // … and |Ẏ| below this
  double max_time = 400.0;            // give up (NumericalError) after this long
  std::string cache_dir = "";         // prepared states are kept here ("" = beside the output)
};
template <class F>
void describe(PrepareConfig& c, F&& field) {
  field("enabled", c.enabled, "run the preparation protocol of SPEC section 2");
  field("insert_area_fraction", c.insert_area_fraction, "area fraction of the random insertion",
        core::Bound{0.0, 0.5, true, false, "a number in (0, 0.5]"});
  field("P0", c.P0, "pressure that ends the compression", bounds::positive);
  field("compress_speed", c.compress_speed, "piston speed while compressing", bounds::positive);
  field("compress_drag", c.compress_drag, "global drag eta while compressing", bounds::non_negative);
  field("settle_drag", c.settle_drag, "global drag eta while settling", bounds::positive);
  field("rest_kinetic_energy", c.rest_kinetic_energy, "kinetic energy per grain counted as rest",
        bounds::positive);
  field("rest_piston_speed", c.rest_piston_speed, "piston |vy| counted as rest", bounds::positive);
  field("max_time", c.max_time, "longest preparation before giving up", bounds::positive);
  field("cache_dir", c.cache_dir, "folder for prepared states (\"\" = beside the output)");
}

/// [run]
struct RunConfig {
  double duration = 200.0;           // sheared time after the preparation
  double sample_dt = 0.01;           // observables cadence (SPEC §3)
  double snapshot_dt = 10.0;         // grain snapshots (first and last frame always)
  double checkpoint_interval = 10.0; // complete state, atomically
  std::int64_t seed = 1;
  std::int64_t profile_bins = 100;
  std::optional<double> profile_start;  // profiles are averaged over t ≥ this (default: T/2)
};
template <class F>
void describe(RunConfig& c, F&& field) {
  field("duration", c.duration, "simulated time of the run (after preparation)", bounds::positive);
  field("sample_dt", c.sample_dt, "interval between samples of the observables", bounds::positive);
  field("snapshot_dt", c.snapshot_dt, "interval between grain snapshots", bounds::positive);
  field("checkpoint_interval", c.checkpoint_interval, "simulated time between checkpoints",
        bounds::positive);
  field("seed", c.seed, "random seed (insertion, walls)", core::Bound{0.0, 9.2e18, false, false,
        "an integer >= 0"});
  field("profile_bins", c.profile_bins, "number of bins of the y profiles", core::Bound{1.0, 1e6, false, false, "an integer in [1, 10^6]"});
  field("profile_start", c.profile_start,
        "time from which profiles are averaged (default: half the duration, past the transient)",
        bounds::non_negative);
}

struct SceneConfig {
  GrainsConfig grains;
  BoxConfig box;
  WallsConfig walls;
  PistonConfig piston;
  GravityConfig gravity;
  ShearConfig shear;
  ContactConfig contact;
  IntegratorConfig integrator;
  PrepareConfig prepare;
  RunConfig run;
};

/// Calls f(table_name, FieldList) for each table, in file order.
template <class F>
void for_each_table(SceneConfig& s, F&& f) {
  f("grains", core::fields_of(s.grains));
  f("box", core::fields_of(s.box));
  f("walls", core::fields_of(s.walls));
  f("piston", core::fields_of(s.piston));
  f("gravity", core::fields_of(s.gravity));
  f("shear", core::fields_of(s.shear));
  f("contact", core::fields_of(s.contact));
  f("integrator", core::fields_of(s.integrator));
  f("prepare", core::fields_of(s.prepare));
  f("run", core::fields_of(s.run));
}

/// Reads a scene file (defaults for what it leaves out), then applies `--set table.key=value`
/// overrides in order, then validates the whole. ConfigError names file, key, value, allowed.
/// An empty path is the built-in default scene: the defaults with N = 1000, Lx = 15.
[[nodiscard]] SceneConfig load_scene(const std::filesystem::path& file,
                                     const std::vector<std::string>& overrides);
/// Applies one "table.key=value" override.
void apply_override(SceneConfig& scene, std::string_view assignment);
/// Cross-key checks (choices, list lengths, d_min ≤ d_max, one damping form, …).
void validate(SceneConfig& scene);
/// The resolved scene as TOML text: every key with its effective value.
[[nodiscard]] std::string to_toml(SceneConfig& scene);

/// γ' after resolving restitution / damping_ratio (grain–grain class, m_eff = m/2).
[[nodiscard]] double resolved_gamma(const SceneConfig& scene);
/// The number of grains: explicit list length, else N.
[[nodiscard]] std::int64_t grain_count(const SceneConfig& scene);

}  // namespace dilatancy::scene
