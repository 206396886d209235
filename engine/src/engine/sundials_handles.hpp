#pragma once
/// RAII over the SUNDIALS objects the engine creates (the CVODE piston, the ARKODE IMEX grains):
/// one deleter per object kind, each called once by its unique_ptr, and the small helpers both
/// solvers' set-up code shares. Private to engine/src/engine (no SUNDIALS header is public).
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include <memory>
#include <string>
#include <type_traits>

#include "dilatancy/core/error.hpp"
#include "dilatancy/core/json_writer.hpp"

namespace dilatancy::sundials {

struct ContextFree {
  void operator()(SUNContext c) const noexcept { SUNContext_Free(&c); }
};
struct VectorFree {
  void operator()(N_Vector v) const noexcept { N_VDestroy(v); }
};
struct MatrixFree {
  void operator()(SUNMatrix m) const noexcept { SUNMatDestroy(m); }
};
struct LinearSolverFree {
  void operator()(SUNLinearSolver s) const noexcept { SUNLinSolFree(s); }
};

using ContextHandle = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextFree>;
using VectorHandle = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorFree>;
using MatrixHandle = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixFree>;
using LinearSolverHandle = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinearSolverFree>;

inline std::string num(double v) { return core::format_double(v); }

/// ConfigError "field = value: expected" unless ok.
inline void require(bool ok, const char* field, double value, const char* expected) {
  if (ok) return;
  std::string message = field;
  message.append(" = ").append(num(value)).append(": ").append(expected);
  throw core::ConfigError(message);
}

}  // namespace dilatancy::sundials
