# fitting/: data reduction and NLopt fits (issues 6 and 7), namespace dilatancy::fit.
add_library(dilatancy_fit STATIC
  src/steady_state.cpp
  src/spectrum.cpp
  src/dilated_layer.cpp
  src/reduction.cpp
  src/collected_table.cpp
  src/uc_estimate.cpp
  src/collect.cpp
  src/nlopt_minimizer.cpp
  src/scaling_fit.cpp
  src/dilation_fit.cpp
  src/bootstrap.cpp
  src/theory_fit.cpp
  src/fit_output.cpp)
add_library(dilatancy::fit ALIAS dilatancy_fit)
target_include_directories(dilatancy_fit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Eigen: its FFT module (unsupported/Eigen/FFT, the kissfft backend) for Welch and C(t), and
# the rank-revealing QR of the F(x) fits' linear coefficients.
target_link_libraries(dilatancy_fit PUBLIC dilatancy::core dilatancy::reduced
  PRIVATE NLopt::nlopt Eigen3::Eigen)

add_executable(dilatancy-fit apps/dilatancy_fit.cpp apps/collect_command.cpp
  apps/fit_command.cpp)
target_link_libraries(dilatancy-fit PRIVATE dilatancy::fit)
