# ctest `install_consumer` (label install): installs the built seedsim into a
# temporary prefix, checks the package files, builds examples/consumer against
# it with find_package(seedsim), installs that program under the same prefix
# and runs one reading with it (data found in <prefix>/share/seedsim, with
# $SEEDSIM_DATA_DIR unset); then compiles and runs a program through seedsim.pc.
# Arguments: -DBUILD_DIR= -DSOURCE_DIR= -DWORK_DIR= -DVERSION=
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_out "${out}" PARENT_SCOPE)
endfunction()

set(prefix "${WORK_DIR}/prefix")
file(REMOVE_RECURSE "${WORK_DIR}")
run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")

include(GNUInstallDirs)  # the layout the package was installed with (prefix /usr/local: lib/)
file(GLOB_RECURSE config "${prefix}/*/seedsimConfig.cmake")
file(GLOB_RECURSE config_version "${prefix}/*/seedsimConfigVersion.cmake")
file(GLOB_RECURSE pc "${prefix}/*/seedsim.pc")
if(NOT config OR NOT config_version OR NOT pc)
  message(FATAL_ERROR "missing seedsimConfig.cmake, seedsimConfigVersion.cmake or seedsim.pc under ${prefix}")
endif()
foreach(f bin/seedsim include/seedsim/version.h include/seedsim/circuit/chain.h include/seedsim/pipeline/pipeline.h
          include/seedsim/progress/progress.h share/seedsim/netlists/chain_bench.cir
          share/seedsim/models/reduced/params.json share/seedsim/calibration/calibration.csv
          share/seedsim/calibration/default.toml)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
file(GLOB_RECURSE tests_installed "${prefix}/include/*_test.cc" "${prefix}/include/*.cc")
if(tests_installed)
  message(FATAL_ERROR "sources installed as headers: ${tests_installed}")
endif()

# The installed program reports the version.
run("${prefix}/bin/seedsim" --version)
if(NOT run_out MATCHES "seedsim ${VERSION}")
  message(FATAL_ERROR "seedsim --version: ${run_out}")
endif()

# A consumer project with find_package(seedsim), installed under the same prefix.
run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/examples/consumer" -B "${WORK_DIR}/consumer"
    -DCMAKE_BUILD_TYPE=Release "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_INSTALL_PREFIX=${prefix}")
run(${CMAKE_COMMAND} --build "${WORK_DIR}/consumer" -j2)
run(${CMAKE_COMMAND} --install "${WORK_DIR}/consumer")
run(${CMAKE_COMMAND} -E env --unset=SEEDSIM_DATA_DIR "${prefix}/bin/seedsim_one_reading")
message(STATUS "consumer output:\n${run_out}")
file(REAL_PATH "${prefix}/share/seedsim" share)
if(NOT run_out MATCHES "data dir: ([^\n]*)\n")
  message(FATAL_ERROR "consumer printed no data dir")
endif()
file(REAL_PATH "${CMAKE_MATCH_1}" used)
if(NOT used STREQUAL share)
  message(FATAL_ERROR "consumer used data from ${used}, not the install's ${share}")
endif()
if(NOT run_out MATCHES "reading_v: 0\\.[0-9]+" AND NOT run_out MATCHES "reading_v: [1-9]")
  message(FATAL_ERROR "consumer gave no positive reading")
endif()

# seedsim.pc: flags good enough to compile and link a program.
find_program(PKG_CONFIG pkg-config REQUIRED)
get_filename_component(pcdir "${pc}" DIRECTORY)
set(ENV{PKG_CONFIG_PATH} "${pcdir}")
run(${PKG_CONFIG} --modversion seedsim)
string(STRIP "${run_out}" pc_version)
if(NOT pc_version STREQUAL VERSION)
  message(FATAL_ERROR "seedsim.pc version ${pc_version} != ${VERSION}")
endif()
run(${PKG_CONFIG} --cflags --libs seedsim)
string(STRIP "${run_out}" flags)
separate_arguments(flags UNIX_COMMAND "${flags}")
file(WRITE "${WORK_DIR}/pc.cc" [=[
#include <cstdio>
#include <seedsim/circuit/data_dir.h>
#include <seedsim/progress/progress.h>
#include <seedsim/version.h>
int main() {
  std::printf("%s %s\n", seedsim::kVersion, seedsim::progress::FormatDuration(185).c_str());
  return seedsim::circuit::DataDirCandidates().empty();
}
]=])
run(c++ "${WORK_DIR}/pc.cc" -o "${WORK_DIR}/pc_consumer" ${flags})
run("${WORK_DIR}/pc_consumer")
if(NOT run_out STREQUAL "${VERSION} 3m05s\n")
  message(FATAL_ERROR "pkg-config consumer printed: ${run_out}")
endif()
file(REMOVE_RECURSE "${WORK_DIR}")
message(STATUS "install test passed: ${prefix}")
