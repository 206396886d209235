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
# h5_file_test writes what other writers (h5py) make with the C API, then damages it.
target_include_directories(core_unit_tests SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(core_unit_tests PRIVATE ${HDF5_C_LIBRARIES})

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

# dilatancy-sim sweep: a 2x2 sweep of a tiny scene, killed and resumed, under mpirun -np 2,
# as Slurm array tasks (about 20 s).
add_test(NAME cli.sweep_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/sweep_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/sweep_cli_work $<TARGET_FILE:dilatancy-fit>)
set_tests_properties(cli.sweep_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# dilatancy-sim precision --quick: the work-precision study on a small scene (about 10 s),
# files, JSON and observed orders.
add_test(NAME cli.precision_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/precision_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/precision_cli_work)
set_tests_properties(cli.precision_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# dilatancy-sim damping-study --quick: IMEX vs sub-stepping on the two damping-dominated
# scenes (about 6 s of CPU), JSON figures and the report files.
add_test(NAME cli.damping_study_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/damping_study_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/damping_study_cli_work)
set_tests_properties(cli.damping_study_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# The extreme scenes of issue 4: run with the energy balance, or stop naming the limit.
add_test(NAME cli.extreme_scenes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/extreme_scenes_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/extreme_work)
set_tests_properties(cli.extreme_scenes PROPERTIES LABELS unit TIMEOUT 300)
add_test(NAME cli.extreme_scenes_slow
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/extreme_scenes_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/extreme_slow_work --slow)
set_tests_properties(cli.extreme_scenes_slow PROPERTIES LABELS slow TIMEOUT 900)

# integrator.threads: 2 threads give the same run file bit for bit as 1 thread, and a run
# stopped on 2 threads resumes on 1 (about 10 s).
add_test(NAME cli.threads_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/threads_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/threads_cli_work)
set_tests_properties(cli.threads_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# The regression scene's closing figures against the stored answers (tests/regression).
add_test(NAME cli.regression
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/regression/check.py $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/regression_work)
set_tests_properties(cli.regression PROPERTIES LABELS unit TIMEOUT 300)

# dilatancy-fit reduce on a real small run (made with dilatancy-sim, a few seconds).
add_test(NAME cli.fit_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/fit_cli_test.sh $<TARGET_FILE:dilatancy-fit>
          $<TARGET_FILE:dilatancy-sim> ${CMAKE_CURRENT_BINARY_DIR}/fit_cli_work)
set_tests_properties(cli.fit_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# dilatancy-fit collect on a sweep-like folder of three tiny runs (N = 80, about 10 s).
add_test(NAME cli.collect_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/collect_cli_test.sh $<TARGET_FILE:dilatancy-fit>
          $<TARGET_FILE:dilatancy-sim> ${CMAKE_CURRENT_BINARY_DIR}/collect_cli_work)
set_tests_properties(cli.collect_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# dilatancy-fit fit on a synthetic collected table (written by make_synthetic_table from a
# known model), and dilatancy-model phase --fit reading the result.
add_executable(make_synthetic_table cli/make_synthetic_table.cpp)
target_link_libraries(make_synthetic_table PRIVATE dilatancy::fit)
add_test(NAME cli.fitcmd_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/fitcmd_cli_test.sh $<TARGET_FILE:dilatancy-fit>
          $<TARGET_FILE:dilatancy-model> $<TARGET_FILE:make_synthetic_table>
          ${CMAKE_CURRENT_BINARY_DIR}/fitcmd_cli_work)
set_tests_properties(cli.fitcmd_end_to_end PROPERTIES LABELS unit TIMEOUT 120)

# shear.ramp, the hysteresis protocol: U follows the plateaus, each plateau's <delta> matches
# the series, SIGKILL + resume bitwise (about 15 s).
add_test(NAME cli.ramp_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/ramp_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/ramp_cli_work $<TARGET_FILE:dilatancy-fit>)
set_tests_properties(cli.ramp_end_to_end PROPERTIES LABELS unit TIMEOUT 300)

# [sweep] refine: two refinement rounds near U_c, their requests, packing reuse, collect over
# the rounds, SIGKILL during a round and rerun (about 40 s).
add_test(NAME cli.refine_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/refine_cli_test.sh $<TARGET_FILE:dilatancy-sim>
          $<TARGET_FILE:dilatancy-fit> ${CMAKE_CURRENT_BINARY_DIR}/refine_cli_work)
set_tests_properties(cli.refine_end_to_end PROPERTIES LABELS unit TIMEOUT 600)
# The malformed-input corpus (issue 8, tests/corpus): every case of cases.tsv must be refused
# with exit 2 and one line naming the file/key, the value and what is allowed; no crash, no hang,
# no output claiming completion. h5_edit damages copies of a small real run (about 30 s).
add_executable(h5_edit corpus/h5_edit.cpp)
target_include_directories(h5_edit SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(h5_edit PRIVATE ${HDF5_C_LIBRARIES})
add_test(NAME cli.corpus
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/corpus/run_corpus.sh $<TARGET_FILE:dilatancy-sim>
          $<TARGET_FILE:dilatancy-fit> $<TARGET_FILE:dilatancy-model> $<TARGET_FILE:h5_edit>
          $<TARGET_FILE:make_synthetic_table> ${CMAKE_CURRENT_BINARY_DIR}/corpus_work)
set_tests_properties(cli.corpus PROPERTIES LABELS unit TIMEOUT 300)
# Fuzz harnesses (tests/fuzz): replayed on their seeds and regression inputs in every build;
# the libFuzzer binaries only with DILATANCY_FUZZ (preset sanitize, scripts/fuzz).
add_subdirectory(fuzz)

# Crash safety (issue 8, docs/reliability.md). These four run alone (RUN_SERIAL) when ctest runs
# tests in parallel (scripts/test, .ci/run: -j nproc): their kill moments are scaled to a run
# timed in the same script, which a test starting or ending beside them would make wrong.
# SIGKILL at random moments and resume, for a run
# (20 kills) and a sweep with its children (10 kills), bitwise equal to uninterrupted (~45 s);
# the slow version kills 50 and 25 times.
add_test(NAME cli.kill_resume
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/kill_resume_test.sh $<TARGET_FILE:dilatancy-sim>
          $<TARGET_FILE:dilatancy-fit> ${CMAKE_CURRENT_BINARY_DIR}/kill_resume_work 20 10)
set_tests_properties(cli.kill_resume PROPERTIES LABELS unit TIMEOUT 300 RUN_SERIAL ON)
add_test(NAME cli.kill_resume_slow
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/kill_resume_test.sh $<TARGET_FILE:dilatancy-sim>
          $<TARGET_FILE:dilatancy-fit> ${CMAKE_CURRENT_BINARY_DIR}/kill_resume_slow_work 50 25)
set_tests_properties(cli.kill_resume_slow PROPERTIES LABELS long TIMEOUT 900 RUN_SERIAL ON)  # by hand: ctest -L long

# Disk full and read-only folders on tmpfs mounts (needs root and mount; skipped otherwise,
# exit 77): clean exit 4, the last checkpoint intact and resumable bitwise (~50 s).
add_test(NAME cli.disk_full
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/disk_full_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/disk_full_work)
set_tests_properties(cli.disk_full PROPERTIES LABELS unit TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL ON)

# One writer per run output (RUN.h5.lock) and per sweep point; two sweeps on one folder (~20 s).
add_test(NAME cli.locks
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/lock_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/lock_work)
set_tests_properties(cli.locks PROPERTIES LABELS unit TIMEOUT 300 RUN_SERIAL ON)

# The overlap guard mid-run: exit 3 at the first sample beyond integrator.max_overlap, naming
# the grain, step and time; the last checkpoint and a finite .partial left (~2 s).
add_test(NAME cli.overlap_guard
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/guard_test.sh $<TARGET_FILE:dilatancy-sim>
          ${CMAKE_CURRENT_BINARY_DIR}/guard_work)
set_tests_properties(cli.overlap_guard PROPERTIES LABELS unit TIMEOUT 120)
