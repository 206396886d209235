# GoogleTest suites, one executable per component, labelled for ctest:
#   unit — fast (seconds), run on every change;  slow — long physics checks.
# Run apart with `ctest -L unit` or `ctest -L slow`.
find_package(GTest REQUIRED)
include(GoogleTest)

function(dilatancy_test_suite name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main ${DILATANCY_TEST_LIBS})
  target_compile_definitions(${name} PRIVATE
    DILATANCY_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} TEST_PREFIX "${name}." PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

file(GLOB core_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/core/*.cpp)
set(DILATANCY_TEST_LIBS dilatancy::core)
dilatancy_test_suite(core_unit_tests unit ${core_tests})

file(GLOB reduced_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/reduced/*.cpp)
set(DILATANCY_TEST_LIBS dilatancy::reduced Eigen3::Eigen)
dilatancy_test_suite(reduced_unit_tests unit ${reduced_tests})
# The bit-for-bit test compares the library with the tool's --json output.
target_compile_definitions(reduced_unit_tests PRIVATE
  DILATANCY_MODEL_TOOL="$<TARGET_FILE:dilatancy-model>")
add_dependencies(reduced_unit_tests dilatancy-model)

file(GLOB fit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/fit/*.cpp)
set(DILATANCY_TEST_LIBS dilatancy::fit)
dilatancy_test_suite(fit_unit_tests unit ${fit_tests})

# End-to-end checks of the command-line tools (bad input, JSON, files written).
add_test(NAME cli.model_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/model_cli_test.sh $<TARGET_FILE:dilatancy-model>
          ${CMAKE_CURRENT_BINARY_DIR}/cli_work)
set_tests_properties(cli.model_end_to_end PROPERTIES LABELS unit)

# Engine suites: fast ones in unit/engine, long physics checks in slow/engine.
file(GLOB engine_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/engine/*.cpp)
if(engine_tests)
  set(DILATANCY_TEST_LIBS dilatancy::engine)
  dilatancy_test_suite(engine_unit_tests unit ${engine_tests})
endif()
file(GLOB engine_slow_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slow/engine/*.cpp)
if(engine_slow_tests)
  set(DILATANCY_TEST_LIBS dilatancy::engine)
  dilatancy_test_suite(engine_slow_tests slow ${engine_slow_tests})
endif()

add_test(NAME cli.sim_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/sim_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/sim_cli_work)
set_tests_properties(cli.sim_end_to_end PROPERTIES LABELS unit TIMEOUT 600)

# dilatancy-fit reduce on a real small run (made with dilatancy-sim, a few seconds).
add_test(NAME cli.fit_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/fit_cli_test.sh $<TARGET_FILE:dilatancy-fit>
          $<TARGET_FILE:dilatancy-sim> ${CMAKE_CURRENT_BINARY_DIR}/fit_cli_work)
set_tests_properties(cli.fit_end_to_end PROPERTIES LABELS unit TIMEOUT 300)
