# engine/: the full disk simulation, and the small core every tool shares
# (errors, configuration fields, command line, JSON, HDF5, TOML, provenance).

configure_file(src/build_info.hpp.in
  ${CMAKE_CURRENT_BINARY_DIR}/generated/dilatancy/core/build_info.hpp @ONLY)
# The git hash is written at every build, not only at configure time: a configure-time hash
# named the commit of the last configure, clean, whatever was built after it.
set(build_info_hash ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info_hash.cpp)
set(write_build_info ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DTEMPLATE=${CMAKE_CURRENT_SOURCE_DIR}/src/build_info_hash.cpp.in -DOUTPUT=${build_info_hash}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/write_build_info.cmake)
execute_process(COMMAND ${write_build_info})
add_custom_target(dilatancy_build_info COMMAND ${write_build_info} BYPRODUCTS ${build_info_hash} VERBATIM)

add_library(dilatancy_core STATIC
  src/fields.cpp
  src/command_line.cpp
  src/json_writer.cpp
  src/toml_document.cpp
  src/h5_file.cpp
  src/atomic_output.cpp
  src/run_file.cpp
  src/checkpoint.cpp
  src/plot.cpp
  src/tool_main.cpp
  ${build_info_hash})
add_library(dilatancy::core ALIAS dilatancy_core)
add_dependencies(dilatancy_core dilatancy_build_info)
target_include_directories(dilatancy_core PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_include_directories(dilatancy_core SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(dilatancy_core
  PUBLIC dilatancy_warnings
  PRIVATE tomlplusplus::tomlplusplus ${HDF5_C_LIBRARIES})

# The engine library (namespace dilatancy::engine): every .cpp under src/engine/.
file(GLOB_RECURSE engine_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/engine/*.cpp)
add_library(dilatancy_engine STATIC ${engine_sources})
add_library(dilatancy::engine ALIAS dilatancy_engine)
target_include_directories(dilatancy_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(Threads REQUIRED)  # parallel::ThreadTeam (integrator.threads)
target_link_libraries(dilatancy_engine PUBLIC dilatancy::core Boost::headers Eigen3::Eigen Threads::Threads)
# SUNDIALS for the CVODE piston (piston/cvode_piston.hpp); private: no SUNDIALS header is public.
target_link_libraries(dilatancy_engine PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial
  SUNDIALS::sunlinsoldense SUNDIALS::sunmatrixdense)
# ARKODE IMEX with matrix-free GMRES for damping-dominated grains (dynamics/imex_grains.hpp).
target_link_libraries(dilatancy_engine PRIVATE SUNDIALS::arkode SUNDIALS::sunlinsolspgmr)

add_executable(dilatancy-sim apps/dilatancy_sim.cpp apps/precision_command.cpp apps/sweep_refinement.cpp)
# dilatancy::fit (defined later, in fitting/; it depends on core only): the precision command's
# error bars of <delta> (block averaging, tau_int).
target_link_libraries(dilatancy-sim PRIVATE dilatancy::engine dilatancy::fit)
