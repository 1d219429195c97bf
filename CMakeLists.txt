cmake_minimum_required(VERSION 3.25)
project(seedsim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Options structs are filled with designated initializers; GCC 12 warns about
# every member left at its default there, so that warning is off.
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)

# ---------------------------------------------------------------------------
# Dependencies: all from Debian 12 packages, installed by .ci/setup.
# ---------------------------------------------------------------------------
function(seedsim_require found what package)
  if(NOT ${found})
    message(FATAL_ERROR
      "seedsim: missing dependency ${what} (Debian package ${package}). "
      "Run `bash .ci/setup` as root to install every dependency.")
  endif()
endfunction()

find_package(PkgConfig)
seedsim_require(PkgConfig_FOUND "pkg-config" "pkg-config")

# libngspice is loaded at run time with dlopen (a private copy per engine), so
# we need its header and the path of the shared object, not a link dependency.
pkg_check_modules(NGSPICE QUIET ngspice)
find_path(NGSPICE_INCLUDE_DIR ngspice/sharedspice.h HINTS ${NGSPICE_INCLUDE_DIRS}/..)
find_file(NGSPICE_SHARED_OBJECT NAMES libngspice.so.0 libngspice.so
          HINTS ${NGSPICE_LIBRARY_DIRS} PATHS /usr/lib/x86_64-linux-gnu /usr/lib /usr/local/lib)
seedsim_require(NGSPICE_INCLUDE_DIR "ngspice/sharedspice.h" "libngspice0-dev")
seedsim_require(NGSPICE_SHARED_OBJECT "libngspice.so.0" "libngspice0")

find_package(Eigen3 3.3 CONFIG QUIET)
seedsim_require(Eigen3_FOUND "Eigen3" "libeigen3-dev")
find_package(GSL QUIET)
seedsim_require(GSL_FOUND "GSL" "libgsl-dev")
pkg_check_modules(FFTW3 QUIET IMPORTED_TARGET fftw3)
seedsim_require(FFTW3_FOUND "FFTW3" "libfftw3-dev")
# Keyed BLAKE2b tags of cache entries (libsim/dem/cache_auth.h).
pkg_check_modules(SODIUM QUIET IMPORTED_TARGET libsodium)
seedsim_require(SODIUM_FOUND "libsodium" "libsodium-dev")
find_package(nlohmann_json 3 CONFIG QUIET)
seedsim_require(nlohmann_json_FOUND "nlohmann-json" "nlohmann-json3-dev")
find_package(tomlplusplus CONFIG QUIET)
seedsim_require(tomlplusplus_FOUND "toml++" "libtomlplusplus-dev")
find_package(CLI11 CONFIG QUIET)
seedsim_require(CLI11_FOUND "CLI11" "libcli11-dev")
find_package(Threads REQUIRED)
# The tests and benchmarks (GoogleTest, Google Benchmark) can be left out.
option(SEEDSIM_BUILD_TESTS "build and register the tests and benchmarks" ON)
if(SEEDSIM_BUILD_TESTS)
  find_package(GTest CONFIG QUIET)
  seedsim_require(GTest_FOUND "GoogleTest" "libgtest-dev")
  find_package(benchmark CONFIG QUIET)
  seedsim_require(benchmark_FOUND "Google Benchmark" "libbenchmark-dev")
endif()

# The data (netlists/, models/, ...) of a program run from this build tree:
# libsim/circuit/data_dir.h (an installed program uses <prefix>/share/seedsim).
set(SEEDSIM_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
include(GNUInstallDirs)
include(cmake/seedsim_install.cmake)

enable_testing()
include(GoogleTest)

# seedsim_test(NAME SOURCES... LIBS ...): one gtest executable registered with ctest.
# With SEEDSIM_BUILD_TESTS=OFF it only declares a target that is never built
# (so the CMakeLists may still set its properties) and registers nothing.
function(seedsim_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  # tests/support/cache_key_env.cc: the cache key in a private temporary folder.
  if(NOT SEEDSIM_BUILD_TESTS)
    add_executable(${name} EXCLUDE_FROM_ALL ${T_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/cache_key_env.cc)
    return()
  endif()
  add_executable(${name} ${T_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/cache_key_env.cc)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "${T_LABELS}" ENVIRONMENT "SEEDSIM_DATA_DIR=${SEEDSIM_DATA_DIR}")
endfunction()

add_subdirectory(libsim)
add_subdirectory(apps)
if(SEEDSIM_BUILD_TESTS)
  add_subdirectory(tests)
  add_subdirectory(bench)
endif()
seedsim_finish_install()
