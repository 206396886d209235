#include "dilatancy/piston/cvode_piston.hpp"

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include "dilatancy/core/error.hpp"
#include "sundials_handles.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::piston {

namespace {

using sundials::num;
using sundials::require;

/// CVODE's name for a return flag (it mallocs the string; we free it).
std::string flag_name(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name != nullptr ? name : "unknown flag";
  std::free(name);
  return out;
}

// The solver's own object kind; the shared ones are in sundials_handles.hpp.
struct CvodeFree {
  void operator()(void* mem) const noexcept { CVodeFree(&mem); }
};

using sundials::ContextHandle;
using sundials::VectorHandle;
using sundials::MatrixHandle;
using sundials::LinearSolverHandle;
using CvodeHandle = std::unique_ptr<void, CvodeFree>;

}  // namespace

/// Declared in the order they must be built (each needs the ones above it), so they are freed
/// in the reverse order: CVODE memory, linear solver, matrix, vector, context.
struct CvodePiston::Solver {
  ContextHandle context;
  VectorHandle y;  // (u, Ẏ) = (Y − Y_ref, Ẏ)
  MatrixHandle jacobian;
  LinearSolverHandle linear_solver;
  CvodeHandle mem;
};

/// The C callbacks. The user data is the CvodePiston; `self` is the one place it is cast.
struct CvodePiston::Callbacks {
  static CvodePiston& self(void* user_data) noexcept { return *static_cast<CvodePiston*>(user_data); }

  /// The ODE in CVODE's variables:  u̇ = Ẏ,  Ÿ = (F(Y_ref + u, Ẏ) − P Lx)/M − g − η Ẏ.
  static int rhs(sunrealtype t, N_Vector y, N_Vector y_dot, void* user_data) noexcept {
    CvodePiston& me = self(user_data);
    try {
      const sunrealtype* s = N_VGetArrayPointer(y);
      sunrealtype* f = N_VGetArrayPointer(y_dot);
      const ForceSample F = me.force_->evaluate(t, me.y_ref_ + s[0], s[1]);
      if (!std::isfinite(F.force)) {
        std::string message = "CvodePiston: contact force on the piston is ";
        message.append(num(F.force)).append(" at Y = ").append(num(me.y_ref_ + s[0]));
        message.append(", Ydot = ").append(num(s[1]));
        throw core::NumericalError(message);
      }
      const PistonParameters& p = me.parameters_;
      f[0] = s[1];
      f[1] = (F.force - p.load) / p.mass - p.g - p.drag * s[1];
      return 0;
    } catch (...) {
      me.callback_error_ = std::current_exception();
      return -1;  // unrecoverable: CVODE returns at once and advance rethrows
    }
  }

  /// J = ∂(u̇, Ÿ)/∂(u, Ẏ) = [[0, 1], [F_Y / M, F_Ẏ / M − η]], column-major dense storage.
  static int jacobian(sunrealtype t, N_Vector y, N_Vector /*f_y*/, SUNMatrix J,
                      void* user_data, N_Vector /*tmp1*/, N_Vector /*tmp2*/,
                      N_Vector /*tmp3*/) noexcept {
    CvodePiston& me = self(user_data);
    try {
      const sunrealtype* s = N_VGetArrayPointer(y);
      const ForceSample F = me.force_->evaluate(t, me.y_ref_ + s[0], s[1]);
      const PistonParameters& p = me.parameters_;
      sunrealtype* column0 = SUNDenseMatrix_Column(J, 0);
      sunrealtype* column1 = SUNDenseMatrix_Column(J, 1);
      column0[0] = 0.0;
      column0[1] = F.d_force_d_y / p.mass;
      column1[0] = 1.0;
      column1[1] = F.d_force_d_y_dot / p.mass - p.drag;
      if (!(std::isfinite(column0[1]) && std::isfinite(column1[1]))) {
        std::string message = "CvodePiston: Jacobian of the piston force is not finite at Y = ";
        message.append(num(me.y_ref_ + s[0])).append(", Ydot = ").append(num(s[1]));
        throw core::NumericalError(message);
      }
      return 0;
    } catch (...) {
      me.callback_error_ = std::current_exception();
      return -1;
    }
  }

  /// Keeps CVODE's message for advance's exception instead of printing it to stderr.
  static void error_handler(int error_code, const char* module, const char* function, char* msg,
                            void* user_data) noexcept {
    if (error_code == CV_WARNING) return;  // e.g. "t + h = t": not a failure by itself
    try {
      std::string& out = self(user_data).cvode_message_;
      out.assign(module != nullptr ? module : "?").append(".");
      out.append(function != nullptr ? function : "?").append(": ");
      out.append(msg != nullptr ? msg : "");
    } catch (...) {  // out of memory while keeping a message: drop it, the flag still reports
    }
  }
};

namespace {

/// Throws core::NumericalError naming the SUNDIALS call that failed during set-up.
void check_setup(int flag, const char* call) {
  if (flag >= 0) return;
  std::string message = "CvodePiston: ";
  message.append(call).append(" failed (").append(flag_name(flag)).append(")");
  throw core::NumericalError(message);
}

void check_parameters(const PistonParameters& p) {
  require(std::isfinite(p.mass) && p.mass > 0.0, "piston.mass", p.mass, "must be finite and > 0");
  require(std::isfinite(p.load), "piston.load", p.load, "must be finite");
  require(std::isfinite(p.g), "piston.g", p.g, "must be finite");
  require(std::isfinite(p.drag) && p.drag >= 0.0, "piston.drag", p.drag,
          "must be finite and >= 0");
}

void check_state(const PistonState& s) {
  if (std::isfinite(s.t) && std::isfinite(s.y) && std::isfinite(s.y_dot)) return;
  std::string message = "CvodePiston: state is not finite: t = ";
  message.append(num(s.t)).append(", Y = ").append(num(s.y)).append(", Ydot = ");
  message.append(num(s.y_dot));
  throw core::NumericalError(message);
}

}  // namespace

CvodePiston::CvodePiston(const PistonParameters& parameters, const PistonState& initial,
                         const CvodeOptions& options)
    : parameters_(parameters), options_(options), state_(initial), y_ref_(initial.y) {
  check_parameters(parameters_);
  check_state(state_);
  const CvodeOptions& o = options_;
  require(std::isfinite(o.rtol) && o.rtol > 0.0, "cvode.rtol", o.rtol, "must be finite and > 0");
  require(std::isfinite(o.atol_y) && o.atol_y > 0.0, "cvode.atol_y", o.atol_y,
          "must be finite and > 0");
  require(std::isfinite(o.atol_y_dot) && o.atol_y_dot > 0.0, "cvode.atol_y_dot", o.atol_y_dot,
          "must be finite and > 0");
  require(o.max_order >= 1 && o.max_order <= 5, "cvode.max_order", o.max_order,
          "must be 1 ... 5 (BDF)");
  require(o.max_steps_per_advance > 0, "cvode.max_steps_per_advance",
          static_cast<double>(o.max_steps_per_advance), "must be > 0");

  auto solver = std::make_unique<Solver>();
  SUNContext context = nullptr;
  check_setup(SUNContext_Create(nullptr, &context), "SUNContext_Create");
  solver->context.reset(context);

  solver->y.reset(N_VNew_Serial(2, context));
  if (!solver->y) throw core::NumericalError("CvodePiston: N_VNew_Serial failed");
  sunrealtype* y = N_VGetArrayPointer(solver->y.get());
  y[0] = 0.0;
  y[1] = state_.y_dot;

  solver->mem.reset(CVodeCreate(CV_BDF, context));
  if (!solver->mem) throw core::NumericalError("CvodePiston: CVodeCreate failed");
  void* mem = solver->mem.get();
  check_setup(CVodeSetErrHandlerFn(mem, &Callbacks::error_handler, this), "CVodeSetErrHandlerFn");
  check_setup(CVodeInit(mem, &Callbacks::rhs, state_.t, solver->y.get()), "CVodeInit");
  check_setup(CVodeSetUserData(mem, this), "CVodeSetUserData");
  {
    // CVODE copies the tolerance vector, so this one may go at the end of the scope.
    const VectorHandle atol(N_VNew_Serial(2, context));
    if (!atol) throw core::NumericalError("CvodePiston: N_VNew_Serial failed");
    sunrealtype* a = N_VGetArrayPointer(atol.get());
    a[0] = o.atol_y;
    a[1] = o.atol_y_dot;
    check_setup(CVodeSVtolerances(mem, o.rtol, atol.get()), "CVodeSVtolerances");
  }
  solver->jacobian.reset(SUNDenseMatrix(2, 2, context));
  if (!solver->jacobian) throw core::NumericalError("CvodePiston: SUNDenseMatrix failed");
  solver->linear_solver.reset(SUNLinSol_Dense(solver->y.get(), solver->jacobian.get(), context));
  if (!solver->linear_solver) throw core::NumericalError("CvodePiston: SUNLinSol_Dense failed");
  check_setup(CVodeSetLinearSolver(mem, solver->linear_solver.get(), solver->jacobian.get()),
              "CVodeSetLinearSolver");
  check_setup(CVodeSetJacFn(mem, &Callbacks::jacobian), "CVodeSetJacFn");
  check_setup(CVodeSetMaxOrd(mem, o.max_order), "CVodeSetMaxOrd");
  check_setup(CVodeSetMaxNumSteps(mem, o.max_steps_per_advance), "CVodeSetMaxNumSteps");
  solver_ = std::move(solver);
}

CvodePiston::~CvodePiston() = default;

void CvodePiston::reinitialise() {
  y_ref_ = state_.y;
  sunrealtype* y = N_VGetArrayPointer(solver_->y.get());
  y[0] = 0.0;
  y[1] = state_.y_dot;
  check_setup(CVodeReInit(solver_->mem.get(), state_.t, solver_->y.get()), "CVodeReInit");
  restart_pending_ = false;
  ++statistics_.restarts;
}

PistonState CvodePiston::advance(double t_stop, const PistonForce& force) {
  if (!(std::isfinite(t_stop) && t_stop >= state_.t)) {
    std::string message = "CvodePiston::advance: t_stop = ";
    message.append(num(t_stop)).append(": must be finite and >= the piston's t = ");
    message.append(num(state_.t));
    throw core::ConfigError(message);
  }
  if (t_stop == state_.t) return state_;
  if (restart_pending_ || options_.restart == RestartPolicy::every_advance) reinitialise();

  void* mem = solver_->mem.get();
  long steps0 = 0, rhs0 = 0, jac0 = 0, setups0 = 0, iterations0 = 0, failures0 = 0;
  CVodeGetNumSteps(mem, &steps0);
  CVodeGetNumRhsEvals(mem, &rhs0);
  CVodeGetNumJacEvals(mem, &jac0);
  CVodeGetNumLinSolvSetups(mem, &setups0);
  CVodeGetNumNonlinSolvIters(mem, &iterations0);
  CVodeGetNumErrTestFails(mem, &failures0);

  // The force is the caller's, alive for this call only; clear the pointer on every exit.
  struct ForceScope {
    const PistonForce*& slot;
    ~ForceScope() { slot = nullptr; }
  } scope{force_};
  force_ = &force;
  callback_error_ = nullptr;
  cvode_message_.clear();

  check_setup(CVodeSetStopTime(mem, t_stop), "CVodeSetStopTime");
  sunrealtype t_reached = state_.t;
  const int flag = CVode(mem, t_stop, solver_->y.get(), &t_reached, CV_NORMAL);

  long steps1 = 0, rhs1 = 0, jac1 = 0, setups1 = 0, iterations1 = 0, failures1 = 0;
  CVodeGetNumSteps(mem, &steps1);
  CVodeGetNumRhsEvals(mem, &rhs1);
  CVodeGetNumJacEvals(mem, &jac1);
  CVodeGetNumLinSolvSetups(mem, &setups1);
  CVodeGetNumNonlinSolvIters(mem, &iterations1);
  CVodeGetNumErrTestFails(mem, &failures1);
  ++statistics_.advances;
  statistics_.steps += steps1 - steps0;
  statistics_.rhs_evaluations += rhs1 - rhs0;
  statistics_.jacobian_evaluations += jac1 - jac0;
  statistics_.linear_setups += setups1 - setups0;
  statistics_.nonlinear_iterations += iterations1 - iterations0;
  statistics_.error_test_failures += failures1 - failures0;
  statistics_.last_advance_steps = steps1 - steps0;

  if (flag < 0) {
    // The history is now unusable: whatever the caller does next starts afresh.
    restart_pending_ = true;
    if (callback_error_) std::rethrow_exception(callback_error_);
    std::string message = "CvodePiston: CVODE failed (";
    message.append(flag_name(flag)).append(") advancing the piston from t = ");
    message.append(num(state_.t)).append(" (Y = ").append(num(state_.y));
    message.append(", Ydot = ").append(num(state_.y_dot)).append(") to t = ");
    message.append(num(t_stop)).append(", reached t = ").append(num(t_reached));
    if (!cvode_message_.empty()) message.append(": ").append(cvode_message_);
    throw core::NumericalError(message);
  }
  const sunrealtype* y = N_VGetArrayPointer(solver_->y.get());
  const PistonState next{t_stop, y_ref_ + y[0], y[1]};
  if (!(std::isfinite(next.y) && std::isfinite(next.y_dot))) {
    restart_pending_ = true;
    check_state(next);
  }
  state_ = next;
  return state_;
}

void CvodePiston::set_state(const PistonState& state) {
  check_state(state);
  state_ = state;
  restart_pending_ = true;
}

void CvodePiston::set_parameters(const PistonParameters& parameters) {
  check_parameters(parameters);
  parameters_ = parameters;
  restart_pending_ = true;
}

}  // namespace dilatancy::piston
