cmake_minimum_required(VERSION 3.25)
project(dilatancy VERSION 0.1.0 LANGUAGES C CXX)  # C: FindHDF5 probes with a C compile

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DILATANCY_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(DILATANCY_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DILATANCY_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DILATANCY_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only)" OFF)
option(DILATANCY_TSAN "Build with ThreadSanitizer (the threaded tests, preset tsan)" OFF)

# Warnings and sanitizers apply to every target of this project through one interface target.
add_library(dilatancy_warnings INTERFACE)
target_compile_options(dilatancy_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${DILATANCY_WERROR}>:-Werror>)
if(DILATANCY_SANITIZE)
  target_compile_options(dilatancy_warnings INTERFACE -fsanitize=address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(dilatancy_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(DILATANCY_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DILATANCY_FUZZ needs clang (libFuzzer): use the sanitize preset")
  endif()
  # Coverage feedback for libFuzzer in every library; only the harnesses link its main.
  target_compile_options(dilatancy_warnings INTERFACE -fsanitize=fuzzer-no-link)
  target_link_options(dilatancy_warnings INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(DILATANCY_TSAN)
  target_compile_options(dilatancy_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(dilatancy_warnings INTERFACE -fsanitize=thread)
endif()
# sqrt must not set errno in the hot loops, or it cannot be inlined/vectorised.
target_compile_options(dilatancy_warnings INTERFACE -fno-math-errno)
# No a*b + c contracted into an FMA: the force loop on several threads adds some products later
# than one thread does (granular_system.hpp), and the bits must not depend on where the
# compiler fused. (The portable x86-64 build has no FMA, so this changes nothing there.)
target_compile_options(dilatancy_warnings INTERFACE -ffp-contract=off)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(SUNDIALS REQUIRED)
find_package(NLopt REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(tomlplusplus REQUIRED)

# Provenance: the version here; the git hash at every build (engine/write_build_info.cmake).
set(DILATANCY_PYTHON "/usr/bin/python3" CACHE FILEPATH
  "Python with Debian's matplotlib, h5py and numpy, used to draw pictures")

add_subdirectory(engine)
add_subdirectory(reduced-model)
add_subdirectory(fitting)

if(DILATANCY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
