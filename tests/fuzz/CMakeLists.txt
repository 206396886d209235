# libFuzzer harnesses (issue 8): one per input the tools read. Each harness is built twice:
#   fuzz_replay_NAME — with replay_main.cpp, in every build: ctest fuzz.replay.NAME runs it on
#                      seeds/NAME and regressions/NAME, which must be refused with a clean
#                      error (label unit; under the sanitize preset, under ASan + UBSan too);
#   fuzz_NAME        — with libFuzzer's main, only with DILATANCY_FUZZ (preset sanitize, clang):
#                      scripts/fuzz runs them.
set(dilatancy_fuzz_harnesses
  scene_toml=dilatancy::engine
  sweep_toml=dilatancy::engine
  run_file=dilatancy::fit
  checkpoint=dilatancy::core
  prepared_state=dilatancy::engine
  collected_table=dilatancy::fit
  fit_file=dilatancy::reduced)

set(dilatancy_fuzz_targets)
foreach(entry IN LISTS dilatancy_fuzz_harnesses)
  string(REPLACE "=" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 library)
  set(source ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp)

  add_executable(fuzz_replay_${name} ${source} replay_main.cpp)
  target_link_libraries(fuzz_replay_${name} PRIVATE ${library})
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${name})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND inputs --refused ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  add_test(NAME fuzz.replay.${name} COMMAND fuzz_replay_${name} ${inputs})
  set_tests_properties(fuzz.replay.${name} PROPERTIES LABELS unit TIMEOUT 120)

  if(DILATANCY_FUZZ)
    add_executable(fuzz_${name} ${source})
    target_link_libraries(fuzz_${name} PRIVATE ${library})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    list(APPEND dilatancy_fuzz_targets fuzz_${name})
  endif()
endforeach()
if(DILATANCY_FUZZ)
  # `cmake --build --preset fuzz --target fuzz_harnesses`: every harness, nothing else.
  add_custom_target(fuzz_harnesses DEPENDS ${dilatancy_fuzz_targets})
endif()
