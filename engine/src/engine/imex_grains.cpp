#include "dilatancy/dynamics/imex_grains.hpp"

#include <arkode/arkode.h>
#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_butcher.h>
#include <arkode/arkode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_spgmr.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <span>
#include <string>
#include <type_traits>

#include "dilatancy/core/error.hpp"
#include "sundials_handles.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::dynamics {

const char* method_name(ImexMethod method) noexcept {
  switch (method) {
    case ImexMethod::ark324: return "ark324";
    case ImexMethod::ark436: return "ark436";
    case ImexMethod::ars222: return "ars222";
  }
  return "?";
}

const char* partition_name(ImexPartition partition) noexcept {
  switch (partition) {
    case ImexPartition::kinematics_explicit: return "kinematics_explicit";
    case ImexPartition::kinematics_implicit: return "kinematics_implicit";
  }
  return "?";
}

namespace {

using sundials::num;
using sundials::require;

/// ARKODE's name for a return flag (it mallocs the string; we free it).
std::string flag_name(long flag) {
  char* name = ARKStepGetReturnFlagName(flag);
  std::string out = name != nullptr ? name : "unknown flag";
  std::free(name);
  return out;
}

// The solver's own object kinds; the shared ones are in sundials_handles.hpp.
struct ArkodeFree {
  void operator()(void* mem) const noexcept { ARKStepFree(&mem); }
};
struct TableFree {
  void operator()(ARKodeButcherTable t) const noexcept { ARKodeButcherTable_Free(t); }
};

using sundials::ContextHandle;
using sundials::VectorHandle;
using sundials::LinearSolverHandle;
using ArkodeHandle = std::unique_ptr<void, ArkodeFree>;
using TableHandle = std::unique_ptr<std::remove_pointer_t<ARKodeButcherTable>, TableFree>;

void check_setup(int flag, const char* call) {
  if (flag >= 0) return;
  std::string message = "ImexIntegrator: ";
  message.append(call).append(" failed (").append(flag_name(flag)).append(")");
  throw core::NumericalError(message);
}

// Vector kernels. Debian 12's libsundials_nvecserial 6.4.1 is compiled without optimisation
// (its N_VDotProd_Serial keeps the loop counter and the sum on the stack: ~3.5 ns an element,
// measured 4.2 µs CPU for a dot product of 1204 doubles), which made GMRES's Gram–Schmidt
// 12× the cost of the force passes it orchestrates. These are the same operations, compiled
// with ours, put in the ops table of the template vector before any solver clones it (N_VClone
// copies the table). Only the operations ARKStep, its Newton solver and SPGMR use in their
// loops are replaced; the rest keep SUNDIALS's own.
namespace kernels {

std::span<sunrealtype> data(N_Vector v) noexcept {
  return {N_VGetArrayPointer(v), static_cast<std::size_t>(N_VGetLength(v))};
}

void linear_sum(sunrealtype a, N_Vector x, sunrealtype b, N_Vector y, N_Vector z) {
  const auto X = data(x), Y = data(y), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = a * X[i] + b * Y[i];
}
void constant(sunrealtype c, N_Vector z) {
  const auto Z = data(z);
  std::fill(Z.begin(), Z.end(), c);
}
void product(N_Vector x, N_Vector y, N_Vector z) {
  const auto X = data(x), Y = data(y), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = X[i] * Y[i];
}
void divide(N_Vector x, N_Vector y, N_Vector z) {
  const auto X = data(x), Y = data(y), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = X[i] / Y[i];
}
void scale(sunrealtype c, N_Vector x, N_Vector z) {
  const auto X = data(x), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = c * X[i];
}
void absolute(N_Vector x, N_Vector z) {
  const auto X = data(x), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = std::abs(X[i]);
}
void inverse(N_Vector x, N_Vector z) {
  const auto X = data(x), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = 1.0 / X[i];
}
void add_constant(N_Vector x, sunrealtype b, N_Vector z) {
  const auto X = data(x), Z = data(z);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = X[i] + b;
}
sunrealtype dot(N_Vector x, N_Vector y) {
  const auto X = data(x), Y = data(y);
  sunrealtype sum = 0.0;
  for (std::size_t i = 0; i < X.size(); ++i) sum += X[i] * Y[i];
  return sum;
}
sunrealtype max_norm(N_Vector x) {
  sunrealtype m = 0.0;
  for (const sunrealtype v : data(x)) m = std::max(m, std::abs(v));
  return m;
}
sunrealtype weighted_square_sum(N_Vector x, N_Vector w) {
  const auto X = data(x), W = data(w);
  sunrealtype sum = 0.0;
  for (std::size_t i = 0; i < X.size(); ++i) sum += (X[i] * W[i]) * (X[i] * W[i]);
  return sum;
}
sunrealtype weighted_rms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(weighted_square_sum(x, w) / static_cast<sunrealtype>(N_VGetLength(x)));
}
sunrealtype minimum(N_Vector x) {
  const auto X = data(x);
  return X.empty() ? 0.0 : *std::min_element(X.begin(), X.end());
}
/// z = Σ c_k X_k; z may be X_0, never a later X_k (SUNDIALS's contract for this operation).
int linear_combination(int count, sunrealtype* c, N_Vector* X, N_Vector z) {
  const auto Z = data(z);
  if (count < 1) return -1;
  // z = c_0 X_0 first (in place when z is X_0), then one pass per further term.
  const sunrealtype* X0 = N_VGetArrayPointer(X[0]);
  for (std::size_t i = 0; i < Z.size(); ++i) Z[i] = c[0] * X0[i];
  for (int k = 1; k < count; ++k) {
    const sunrealtype* Xk = N_VGetArrayPointer(X[k]);
    const sunrealtype ck = c[k];
    for (std::size_t i = 0; i < Z.size(); ++i) Z[i] += ck * Xk[i];
  }
  return 0;
}
/// Z_k = a_k x + Y_k (Z_k may be Y_k).
int scale_add_multi(int count, sunrealtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const auto X = data(x);
  for (int k = 0; k < count; ++k) {
    const auto Yk = data(Y[k]), Zk = data(Z[k]);
    for (std::size_t i = 0; i < X.size(); ++i) Zk[i] = a[k] * X[i] + Yk[i];
  }
  return 0;
}
int dot_multi(int count, N_Vector x, N_Vector* Y, sunrealtype* out) {
  for (int k = 0; k < count; ++k) out[k] = dot(x, Y[k]);
  return 0;
}

void install(N_Vector v) noexcept {
  N_Vector_Ops ops = v->ops;
  ops->nvlinearsum = linear_sum;
  ops->nvconst = constant;
  ops->nvprod = product;
  ops->nvdiv = divide;
  ops->nvscale = scale;
  ops->nvabs = absolute;
  ops->nvinv = inverse;
  ops->nvaddconst = add_constant;
  ops->nvdotprod = dot;
  ops->nvdotprodlocal = dot;
  ops->nvmaxnorm = max_norm;
  ops->nvmaxnormlocal = max_norm;
  ops->nvwrmsnorm = weighted_rms_norm;
  ops->nvwsqrsumlocal = weighted_square_sum;
  ops->nvmin = minimum;
  ops->nvminlocal = minimum;
  ops->nvlinearcombination = linear_combination;
  ops->nvscaleaddmulti = scale_add_multi;
  ops->nvdotprodmulti = dot_multi;
}

}  // namespace kernels

/// ARS(2,2,2), Ascher, Ruuth & Spiteri, Appl. Numer. Math. 25 (1997) 151, §2.6: with
/// g = 1 − 1/√2 and d = 1 − 1/(2g),
///   implicit  c = (0, g, 1), A = [0 0 0; 0 g 0; 0 1−g g], b = (0, 1−g, g)   (L-stable SDIRK,
///             stiffly accurate: the last stage is the solution)
///   explicit  A = [0 0 0; g 0 0; d 1−d 0], b = (d, 1−d, 0).
/// Second order, no embedded method (ARKODE then needs a fixed step).
std::pair<TableHandle, TableHandle> ars222_tables() {
  const double g = 1.0 - 1.0 / std::sqrt(2.0);
  const double d = 1.0 - 1.0 / (2.0 * g);
  double c[3] = {0.0, g, 1.0};
  double a_implicit[9] = {0.0, 0.0, 0.0, 0.0, g, 0.0, 0.0, 1.0 - g, g};
  double b_implicit[3] = {0.0, 1.0 - g, g};
  double a_explicit[9] = {0.0, 0.0, 0.0, g, 0.0, 0.0, d, 1.0 - d, 0.0};
  double b_explicit[3] = {d, 1.0 - d, 0.0};
  TableHandle implicit(ARKodeButcherTable_Create(3, 2, 0, c, a_implicit, b_implicit, nullptr));
  TableHandle explicit_(ARKodeButcherTable_Create(3, 2, 0, c, a_explicit, b_explicit, nullptr));
  if (!implicit || !explicit_)
    throw core::NumericalError("ImexIntegrator: ARKodeButcherTable_Create failed (ars222)");
  return {std::move(implicit), std::move(explicit_)};
}

}  // namespace

/// Built in this order, freed in the reverse: ARKODE memory, linear solver, vectors, context.
struct ImexIntegrator::Solver {
  ContextHandle context;
  VectorHandle y;         // (u, v), 2 × size
  VectorHandle abstol;    // (atol_position…, atol_velocity…)
  LinearSolverHandle linear_solver;
  ArkodeHandle mem;
};

/// The C callbacks; the user data is the ImexIntegrator, cast in `self` only.
struct ImexIntegrator::Callbacks {
  static ImexIntegrator& self(void* user_data) noexcept {
    return *static_cast<ImexIntegrator*>(user_data);
  }

  static bool finite(const state::Coords& a) noexcept {
    return std::all_of(a.begin(), a.end(), [](double x) { return std::isfinite(x); });
  }

  /// f_E(y) = (v or 0, a_elastic(q, v)), q = q_ref + u (ImexPartition).
  static int explicit_rhs(sunrealtype /*t*/, N_Vector y, N_Vector y_dot, void* user_data) noexcept {
    ImexIntegrator& me = self(user_data);
    try {
      const sunrealtype* s = N_VGetArrayPointer(y);
      sunrealtype* f = N_VGetArrayPointer(y_dot);
      me.load(s);
      me.forces_.explicit_acceleration(me.q_eval_, me.v_eval_, me.a_eval_);
      ++me.own_explicit_;
      if (!finite(me.a_eval_)) return 1;  // recoverable: ARKODE retries with a smaller step
      const std::size_t m = me.size_;
      if (me.options_.partition == ImexPartition::kinematics_explicit)
        std::copy(s + m, s + 2 * m, f);
      else
        std::fill(f, f + m, 0.0);
      std::copy(me.a_eval_.begin(), me.a_eval_.end(), f + m);
      return 0;
    } catch (...) {
      me.callback_error_ = std::current_exception();
      return -1;
    }
  }

  /// f_I(y) = (0 or v, a_damping(q, v)).
  static int implicit_rhs(sunrealtype /*t*/, N_Vector y, N_Vector y_dot, void* user_data) noexcept {
    ImexIntegrator& me = self(user_data);
    try {
      const sunrealtype* s = N_VGetArrayPointer(y);
      sunrealtype* f = N_VGetArrayPointer(y_dot);
      me.load(s);
      me.forces_.damping_acceleration(me.q_eval_, me.v_eval_, me.a_eval_);
      ++me.own_implicit_;
      if (!finite(me.a_eval_)) return 1;
      const std::size_t m = me.size_;
      if (me.options_.partition == ImexPartition::kinematics_implicit)
        std::copy(s + m, s + 2 * m, f);
      else
        std::fill(f, f + m, 0.0);
      std::copy(me.a_eval_.begin(), me.a_eval_.end(), f + m);
      return 0;
    } catch (...) {
      me.callback_error_ = std::current_exception();
      return -1;
    }
  }

  /// J_I w = (0 or w_v, a_damping(q, w_v)): the dashpot is linear in the velocities at fixed q
  /// (the q-dependence of the normals is left out, see the header).
  static int jacobian_times(N_Vector w, N_Vector j_w, sunrealtype /*t*/, N_Vector y,
                            N_Vector /*f_y*/, void* user_data, N_Vector /*tmp*/) noexcept {
    ImexIntegrator& me = self(user_data);
    try {
      const sunrealtype* s = N_VGetArrayPointer(y);
      const sunrealtype* direction = N_VGetArrayPointer(w);
      sunrealtype* out = N_VGetArrayPointer(j_w);
      const std::size_t m = me.size_;
      for (std::size_t i = 0; i < m; ++i) {
        me.q_eval_[i] = me.q_ref_[i] + s[i];
        me.v_eval_[i] = direction[m + i];
      }
      me.forces_.damping_acceleration(me.q_eval_, me.v_eval_, me.a_eval_);
      ++me.own_products_;
      if (!finite(me.a_eval_)) return 1;
      if (me.options_.partition == ImexPartition::kinematics_implicit)
        std::copy(direction + m, direction + 2 * m, out);  // ∂(q̇)/∂v = I
      else
        std::fill(out, out + m, 0.0);
      std::copy(me.a_eval_.begin(), me.a_eval_.end(), out + m);
      return 0;
    } catch (...) {
      me.callback_error_ = std::current_exception();
      return -1;
    }
  }

  /// Keeps ARKODE's message for advance's exception instead of printing it.
  static void error_handler(int error_code, const char* module, const char* function, char* msg,
                            void* user_data) noexcept {
    if (error_code == ARK_WARNING) return;
    try {
      std::string& out = self(user_data).arkode_message_;
      out.assign(module != nullptr ? module : "?").append(".");
      out.append(function != nullptr ? function : "?").append(": ");
      out.append(msg != nullptr ? msg : "");
    } catch (...) {  // out of memory while keeping a message: the flag still reports
    }
  }
};

ImexIntegrator::ImexIntegrator(const SplitForces& forces, const state::Coords& q,
                               const state::Coords& v, double t0, const ImexOptions& options)
    : forces_(forces), options_(options), size_(q.size()), t_(t0), q_ref_(q), q_(q), v_(v) {
  const ImexOptions& o = options_;
  require(std::isfinite(o.rtol) && o.rtol > 0.0, "imex.rtol", o.rtol, "must be finite and > 0");
  require(std::isfinite(o.atol_position) && o.atol_position > 0.0, "imex.atol_position",
          o.atol_position, "must be finite and > 0");
  require(std::isfinite(o.atol_velocity) && o.atol_velocity > 0.0, "imex.atol_velocity",
          o.atol_velocity, "must be finite and > 0");
  require(std::isfinite(o.fixed_step) && o.fixed_step >= 0.0, "imex.fixed_step", o.fixed_step,
          "must be finite and >= 0 (0: adaptive)");
  require(o.method != ImexMethod::ars222 || o.fixed_step > 0.0, "imex.fixed_step", o.fixed_step,
          "must be > 0 with method ars222 (it has no embedded error estimate)");
  require(o.krylov_dimension >= 1, "imex.krylov_dimension", o.krylov_dimension, "must be >= 1");
  require(std::isfinite(o.newton_divergence_ratio) && o.newton_divergence_ratio > 1.0,
          "imex.newton_divergence_ratio", o.newton_divergence_ratio, "must be finite and > 1");
  require(o.max_newton_iterations >= 1, "imex.max_newton_iterations", o.max_newton_iterations,
          "must be >= 1");
  require(o.max_steps_per_interval > 0, "imex.max_steps_per_interval",
          static_cast<double>(o.max_steps_per_interval), "must be > 0");
  if (v.size() != size_) {
    throw core::ConfigError("ImexIntegrator: q has " + std::to_string(size_) + " entries, v " +
                            std::to_string(v.size()) + "; expected the same length");
  }
  if (!std::isfinite(t0) || !Callbacks::finite(q) || !Callbacks::finite(v))
    throw core::NumericalError("ImexIntegrator: the initial state (t0 = " + num(t0) +
                               ") is not finite");
  q_eval_.assign(size_, 0.0);
  v_eval_.assign(size_, 0.0);
  a_eval_.assign(size_, 0.0);

  auto solver = std::make_unique<Solver>();
  SUNContext context = nullptr;
  check_setup(SUNContext_Create(nullptr, &context), "SUNContext_Create");
  solver->context.reset(context);
  const auto length = static_cast<sunindextype>(2 * size_);
  solver->y.reset(N_VNew_Serial(length, context));
  solver->abstol.reset(N_VNew_Serial(length, context));
  if (!solver->y || !solver->abstol) throw core::NumericalError("ImexIntegrator: N_VNew_Serial failed");
  if (o.fast_vector_kernels) {
    kernels::install(solver->y.get());  // before ARKODE and SPGMR clone it
    kernels::install(solver->abstol.get());
  }
  sunrealtype* y = N_VGetArrayPointer(solver->y.get());
  sunrealtype* atol = N_VGetArrayPointer(solver->abstol.get());
  for (std::size_t i = 0; i < size_; ++i) {
    y[i] = 0.0;  // u = q − q_ref
    y[size_ + i] = v[i];
    atol[i] = o.atol_position;
    atol[size_ + i] = o.atol_velocity;
  }

  solver->mem.reset(ARKStepCreate(Callbacks::explicit_rhs, Callbacks::implicit_rhs, t0,
                                  solver->y.get(), context));
  if (!solver->mem) throw core::NumericalError("ImexIntegrator: ARKStepCreate failed");
  void* mem = solver->mem.get();
  check_setup(ARKStepSetUserData(mem, this), "ARKStepSetUserData");
  check_setup(ARKStepSetErrHandlerFn(mem, Callbacks::error_handler, this), "ARKStepSetErrHandlerFn");
  check_setup(ARKStepSVtolerances(mem, o.rtol, solver->abstol.get()), "ARKStepSVtolerances");

  solver->linear_solver.reset(
      SUNLinSol_SPGMR(solver->y.get(), SUN_PREC_NONE, o.krylov_dimension, context));
  if (!solver->linear_solver) throw core::NumericalError("ImexIntegrator: SUNLinSol_SPGMR failed");
  check_setup(ARKStepSetLinearSolver(mem, solver->linear_solver.get(), nullptr),
              "ARKStepSetLinearSolver");
  check_setup(ARKStepSetJacTimes(mem, nullptr, Callbacks::jacobian_times), "ARKStepSetJacTimes");

  switch (o.method) {
    case ImexMethod::ark324:
      check_setup(ARKStepSetTableNum(mem, ARKODE_ARK324L2SA_DIRK_4_2_3, ARKODE_ARK324L2SA_ERK_4_2_3),
                  "ARKStepSetTableNum");
      break;
    case ImexMethod::ark436:
      check_setup(ARKStepSetTableNum(mem, ARKODE_ARK436L2SA_DIRK_6_3_4, ARKODE_ARK436L2SA_ERK_6_3_4),
                  "ARKStepSetTableNum");
      break;
    case ImexMethod::ars222: {
      auto [implicit, explicit_] = ars222_tables();
      // ARKODE copies the tables; ours are freed on leaving this scope.
      check_setup(ARKStepSetTables(mem, 2, 0, implicit.get(), explicit_.get()), "ARKStepSetTables");
      break;
    }
  }
  // f_I at a stage follows from the converged Newton solution, (z − data)/(h a_ii): one
  // damping pass per stage fewer.
  check_setup(ARKStepSetDeduceImplicitRhs(mem, SUNTRUE), "ARKStepSetDeduceImplicitRhs");
  if (o.fixed_step > 0.0) check_setup(ARKStepSetFixedStep(mem, o.fixed_step), "ARKStepSetFixedStep");
  check_setup(ARKStepSetMaxNumSteps(mem, o.max_steps_per_interval), "ARKStepSetMaxNumSteps");
  check_setup(ARKStepSetMaxNonlinIters(mem, o.max_newton_iterations), "ARKStepSetMaxNonlinIters");
  check_setup(ARKStepSetNonlinRDiv(mem, o.newton_divergence_ratio), "ARKStepSetNonlinRDiv");
  solver_ = std::move(solver);
}

ImexIntegrator::~ImexIntegrator() = default;

void ImexIntegrator::load(const double* y) {
  for (std::size_t i = 0; i < size_; ++i) {
    q_eval_[i] = q_ref_[i] + y[i];
    v_eval_[i] = y[size_ + i];
  }
}

void ImexIntegrator::advance(double t_stop) {
  if (!(std::isfinite(t_stop) && t_stop >= t_))
    throw core::ConfigError("ImexIntegrator::advance: t_stop = " + num(t_stop) +
                            ": expected a finite time >= the current " + num(t_));
  if (t_stop == t_) return;
  void* mem = solver_->mem.get();
  N_Vector y = solver_->y.get();
  check_setup(ARKStepSetStopTime(mem, t_stop), "ARKStepSetStopTime");
  callback_error_ = nullptr;
  arkode_message_.clear();
  sunrealtype t_reached = t_;
  const int flag = ARKStepEvolve(mem, t_stop, y, &t_reached, ARK_NORMAL);
  if (callback_error_) std::rethrow_exception(callback_error_);
  if (flag < 0) {
    std::string message = "ImexIntegrator: ARKStepEvolve failed at t = " + num(t_reached) +
                          " towards " + num(t_stop) + " (" + flag_name(flag) + ")";
    if (!arkode_message_.empty()) message.append(": ").append(arkode_message_);
    throw core::NumericalError(message);
  }
  ++intervals_;
  t_ = t_stop;
  const sunrealtype* s = N_VGetArrayPointer(y);
  for (std::size_t i = 0; i < size_; ++i) {
    q_[i] = q_ref_[i] + s[i];
    v_[i] = s[size_ + i];
  }
  if (!Callbacks::finite(q_) || !Callbacks::finite(v_))
    throw core::NumericalError("ImexIntegrator: non-finite state at t = " + num(t_));
}

namespace {

/// ARKODE's cumulative counters at one moment.
ImexStatistics arkode_counters(void* mem) {
  long steps = 0, attempts = 0, error_fails = 0, nonlinear = 0, nonlinear_fails = 0;
  long linear = 0, linear_fails = 0;
  ARKStepGetNumSteps(mem, &steps);
  ARKStepGetNumStepAttempts(mem, &attempts);
  ARKStepGetNumErrTestFails(mem, &error_fails);
  ARKStepGetNumNonlinSolvIters(mem, &nonlinear);
  ARKStepGetNumNonlinSolvConvFails(mem, &nonlinear_fails);
  ARKStepGetNumLinIters(mem, &linear);
  ARKStepGetNumLinConvFails(mem, &linear_fails);
  ImexStatistics s;
  s.steps = steps;
  s.step_attempts = attempts;
  s.error_test_failures = error_fails;
  s.nonlinear_iterations = nonlinear;
  s.nonlinear_failures = nonlinear_fails;
  s.linear_iterations = linear;
  s.linear_failures = linear_fails;
  return s;
}

void accumulate(ImexStatistics& into, const ImexStatistics& s) {
  into.steps += s.steps;
  into.step_attempts += s.step_attempts;
  into.error_test_failures += s.error_test_failures;
  into.nonlinear_iterations += s.nonlinear_iterations;
  into.nonlinear_failures += s.nonlinear_failures;
  into.linear_iterations += s.linear_iterations;
  into.linear_failures += s.linear_failures;
}

}  // namespace

void ImexIntegrator::rebase() {
  void* mem = solver_->mem.get();
  sunrealtype* y = N_VGetArrayPointer(solver_->y.get());
  for (std::size_t i = 0; i < size_; ++i) y[i] = 0.0;
  q_ref_ = q_;
  const ImexStatistics before = arkode_counters(mem);
  sunrealtype h_last = 0.0;
  ARKStepGetLastStep(mem, &h_last);
  // Without this the reset would make ARKODE estimate a first step again (extra f evaluations
  // and a cautious start); the step that worked is the best guess.
  if (options_.fixed_step == 0.0 && h_last > 0.0)
    check_setup(ARKStepSetInitStep(mem, h_last), "ARKStepSetInitStep");
  check_setup(ARKStepReset(mem, t_, solver_->y.get()), "ARKStepReset");
  // Whether a reset zeroes ARKODE's counters is not documented the same way in every version:
  // keep what they held if it did.
  if (arkode_counters(mem).steps < before.steps) accumulate(before_reset_, before);
  ++rebuilds_;
}

ImexStatistics ImexIntegrator::statistics() const {
  ImexStatistics s = before_reset_;
  accumulate(s, arkode_counters(solver_->mem.get()));
  s.intervals = intervals_;
  s.rebuilds = rebuilds_;
  s.explicit_evaluations = own_explicit_;
  s.implicit_evaluations = own_implicit_;
  s.jacobian_products = own_products_;
  return s;
}

}  // namespace dilatancy::dynamics
