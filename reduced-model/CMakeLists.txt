# reduced-model/: the cubic balance model of SPEC §4, its phase diagram, and dilatancy-model.
add_library(dilatancy_reduced STATIC
  src/scaling_function.cpp
  src/cubic.cpp
  src/cubic_oracles.cpp
  src/balance_model.cpp
  src/grid.cpp
  src/phase_diagram.cpp)
add_library(dilatancy::reduced ALIAS dilatancy_reduced)
target_include_directories(dilatancy_reduced PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dilatancy_reduced PUBLIC dilatancy::core PRIVATE Eigen3::Eigen)

add_executable(dilatancy-model apps/dilatancy_model.cpp)
target_link_libraries(dilatancy-model PRIVATE dilatancy::reduced)

# `cmake --build --preset release --target bench-model`: the time of the default 200x200
# phase diagram with local exponents (target: under 50 ms on one core).
add_custom_target(bench-model COMMAND dilatancy-model bench USES_TERMINAL)
