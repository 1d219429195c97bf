# ctest `install_consumer` (label install): installs the built seedsim into a
# private temporary prefix and checks that the install is self-contained:
#   - only the public headers, under include/seedsim/, including each other as
#     <seedsim/...>; the package files; a .pc without forced flags;
#   - `seedsim --version` and JSON output name version, git commit, ngspice;
#   - with its share/seedsim moved aside, the installed `seedsim` fails with an
#     error that lists what it tried and names SEEDSIM_DATA_DIR, and never
#     falls back to the (present) source tree;
#   - with the source and build trees hidden (an empty tmpfs over them in a
#     private mount namespace, `unshare --mount`; as root), every installed
#     header compiles with the .pc's flags alone, examples/consumer builds with
#     find_package(seedsim) and runs one reading both from its build folder and
#     installed under the prefix, a program built through seedsim.pc runs, and
#     each reports the install's share/seedsim as its data folder.
# Where mount namespaces are not permitted, the hidden phase runs with the
# trees in place (a warning says so).
# Arguments: -DBUILD_DIR= -DSOURCE_DIR= -DVERSION=  (internal: -DPHASE=main|hidden -DWORK_DIR=)
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(run_out "${out}" PARENT_SCOPE)
endfunction()

# The folder a program printed as "data dir: ..." must be the install's share/seedsim.
function(expect_installed_data what output)
  file(REAL_PATH "${WORK_DIR}/prefix/share/seedsim" share)
  if(NOT output MATCHES "data dir: ([^\n]*)\n")
    message(FATAL_ERROR "${what} printed no data dir:\n${output}")
  endif()
  file(REAL_PATH "${CMAKE_MATCH_1}" used)
  if(NOT used STREQUAL share)
    message(FATAL_ERROR "${what} used data from ${used}, not the install's ${share}")
  endif()
endfunction()

# ---------------------------------------------------------------------------
# Phase 2 (run by phase 1, inside the mount namespace): no source tree.
# ---------------------------------------------------------------------------
if(PHASE STREQUAL "hidden")
  set(prefix "${WORK_DIR}/prefix")
  unset(ENV{SEEDSIM_DATA_DIR})
  if(HIDDEN AND EXISTS "${SOURCE_DIR}/netlists")
    message(FATAL_ERROR "the source tree ${SOURCE_DIR} is still visible")
  endif()
  file(GLOB_RECURSE pc "${prefix}/*/seedsim.pc")
  get_filename_component(pcdir "${pc}" DIRECTORY)
  set(ENV{PKG_CONFIG_PATH} "${pcdir}")
  find_program(PKG_CONFIG pkg-config REQUIRED)

  # Every installed header, all in one program, with the .pc's flags only.
  run(${PKG_CONFIG} --cflags seedsim)
  string(STRIP "${run_out}" cflags)
  separate_arguments(cflags UNIX_COMMAND "${cflags}")
  file(GLOB_RECURSE headers RELATIVE "${prefix}/include" "${prefix}/include/*.h")
  set(all "")
  foreach(h IN LISTS headers)
    string(APPEND all "#include <${h}>\n")
  endforeach()
  file(WRITE "${WORK_DIR}/all_headers.cc" "${all}int main() { return 0; }\n")
  run(c++ -std=c++20 -fsyntax-only ${cflags} "${WORK_DIR}/all_headers.cc")

  # examples/consumer (copied out before the trees were hidden) with find_package(seedsim).
  run(${CMAKE_COMMAND} -S "${WORK_DIR}/consumer_src" -B "${WORK_DIR}/consumer"
      -DCMAKE_BUILD_TYPE=Release "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_INSTALL_PREFIX=${prefix}")
  run(${CMAKE_COMMAND} --build "${WORK_DIR}/consumer" -j2)
  # From its build folder: the data folder comes through the package config.
  run("${WORK_DIR}/consumer/seedsim_one_reading")
  message(STATUS "consumer (build folder) output:\n${run_out}")
  expect_installed_data("the consumer run from its build folder" "${run_out}")
  # Installed under seedsim's prefix: found next to the program.
  run(${CMAKE_COMMAND} --install "${WORK_DIR}/consumer")
  run("${prefix}/bin/seedsim_one_reading")
  message(STATUS "consumer (installed) output:\n${run_out}")
  expect_installed_data("the installed consumer" "${run_out}")
  if(NOT run_out MATCHES "reading_v: 0\\.[0-9]+" AND NOT run_out MATCHES "reading_v: [1-9]")
    message(FATAL_ERROR "consumer gave no positive reading")
  endif()

  # seedsim.pc: flags good enough to compile and link a program (static libraries).
  run(${PKG_CONFIG} --libs --static seedsim)
  string(STRIP "${run_out}" libs)
  separate_arguments(libs UNIX_COMMAND "${libs}")
  file(WRITE "${WORK_DIR}/pc.cc" [=[
#include <cstdio>
#include <seedsim/circuit/data_dir.h>
#include <seedsim/progress/progress.h>
#include <seedsim/version.h>
int main() {
  std::printf("%s %s %s\ndata dir: %s\n", seedsim::kVersion, seedsim::progress::FormatDuration(185).c_str(),
              seedsim::GitCommit(), seedsim::circuit::DataDir().c_str());
  return 0;
}
]=])
  run(c++ -std=c++20 "${WORK_DIR}/pc.cc" -o "${prefix}/bin/pc_consumer" ${cflags} ${libs})
  run("${prefix}/bin/pc_consumer")
  if(NOT run_out MATCHES "^${VERSION} 3m05s ([0-9a-f]+(-dirty)?|unknown)\n")
    message(FATAL_ERROR "pkg-config consumer printed: ${run_out}")
  endif()
  expect_installed_data("the pkg-config consumer" "${run_out}")
  return()
endif()

# ---------------------------------------------------------------------------
# Phase 0: a private temporary folder for phase 1, removed whatever happens.
# ---------------------------------------------------------------------------
if(NOT PHASE)
  execute_process(COMMAND mktemp -d -t seedsim_install_test.XXXXXX OUTPUT_VARIABLE WORK_DIR
                  OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  execute_process(COMMAND ${CMAKE_COMMAND} -DPHASE=main "-DWORK_DIR=${WORK_DIR}" "-DBUILD_DIR=${BUILD_DIR}"
                  "-DSOURCE_DIR=${SOURCE_DIR}" "-DVERSION=${VERSION}" -P "${CMAKE_CURRENT_LIST_FILE}" RESULT_VARIABLE rc)
  file(REMOVE_RECURSE "${WORK_DIR}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "install test failed (${rc})")
  endif()
  message(STATUS "install test passed")
  return()
endif()

# ---------------------------------------------------------------------------
# Phase 1: install and check the package, then run phase 2.
# ---------------------------------------------------------------------------
foreach(tree "${SOURCE_DIR}" "${BUILD_DIR}")
  string(FIND "${WORK_DIR}/" "${tree}/" at)
  if(at EQUAL 0)
    message(FATAL_ERROR "the temporary folder ${WORK_DIR} lies inside ${tree}; set TMPDIR elsewhere")
  endif()
endforeach()
set(prefix "${WORK_DIR}/prefix")
run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")

file(GLOB_RECURSE config "${prefix}/*/seedsimConfig.cmake")
file(GLOB_RECURSE config_version "${prefix}/*/seedsimConfigVersion.cmake")
file(GLOB_RECURSE pc "${prefix}/*/seedsim.pc")
if(NOT config OR NOT config_version OR NOT pc)
  message(FATAL_ERROR "missing seedsimConfig.cmake, seedsimConfigVersion.cmake or seedsim.pc under ${prefix}")
endif()
foreach(f bin/seedsim include/seedsim/version.h include/seedsim/circuit/chain.h include/seedsim/pipeline/pipeline.h
          include/seedsim/scene/scene.h include/seedsim/calibration/calibrate.h include/seedsim/dem/force_model.h
          include/seedsim/montecarlo/runner.h include/seedsim/progress/progress.h
          share/seedsim/netlists/chain_bench.cir share/seedsim/models/reduced/params.json
          share/seedsim/calibration/calibration.csv share/seedsim/calibration/default.toml)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
file(GLOB_RECURSE montecarlo_lib "${prefix}/*/libseedsim_montecarlo.a")
if(NOT montecarlo_lib)
  message(FATAL_ERROR "libseedsim_montecarlo.a not installed")
endif()
# Internals and test helpers stay private.
foreach(f dem/reduced_validation.h dem/dem_world.h dem/materials.h pipeline/content_cache.h pipeline/cache_limit.h
          spice/private_folder.h spice/netlist_reader.h analysis/fftw_lock.h)
  if(EXISTS "${prefix}/include/seedsim/${f}")
    message(FATAL_ERROR "internal header installed: include/seedsim/${f}")
  endif()
endforeach()
file(GLOB_RECURSE installed_includes RELATIVE "${prefix}/include" "${prefix}/include/*")
foreach(h IN LISTS installed_includes)
  if(NOT h MATCHES "^seedsim/[a-z_]+(/[a-z_]+)?\\.h$")
    message(FATAL_ERROR "installed outside include/seedsim/ or not a header: include/${h}")
  endif()
  file(STRINGS "${prefix}/include/${h}" quoted REGEX "^[ \t]*#[ \t]*include[ \t]*\"")
  if(quoted)
    message(FATAL_ERROR "include/${h} includes by a quoted path (not <seedsim/...>): ${quoted}")
  endif()
  file(STRINGS "${prefix}/include/${h}" gtest REGEX "gtest")
  if(gtest)
    message(FATAL_ERROR "include/${h} needs GoogleTest")
  endif()
endforeach()

# seedsim.pc: no forced language standard, no dependency's private flags, one include folder.
get_filename_component(pcdir "${pc}" DIRECTORY)
set(ENV{PKG_CONFIG_PATH} "${pcdir}")
find_program(PKG_CONFIG pkg-config REQUIRED)
run(${PKG_CONFIG} --modversion seedsim)
string(STRIP "${run_out}" pc_version)
if(NOT pc_version STREQUAL VERSION)
  message(FATAL_ERROR "seedsim.pc version ${pc_version} != ${VERSION}")
endif()
run(${PKG_CONFIG} --cflags seedsim)
if(run_out MATCHES "-std=|TOML_|include/seedsim")
  message(FATAL_ERROR "seedsim.pc leaks flags: ${run_out}")
endif()

# The installed program reports version, git commit and ngspice version, on
# --version and in its JSON.
unset(ENV{SEEDSIM_DATA_DIR})
run("${prefix}/bin/seedsim" --version)
if(NOT run_out MATCHES "seedsim ${VERSION} \\(git ([0-9a-f]+(-dirty)?|unknown), ngspice [^)]+\\)")
  message(FATAL_ERROR "seedsim --version: ${run_out}")
endif()
run("${prefix}/bin/seedsim" cache info --cache-dir "${WORK_DIR}/no-cache" --json)
foreach(k seedsim_version git_commit ngspice_version)
  if(NOT run_out MATCHES "\"${k}\":\"[^\"]+\"")
    message(FATAL_ERROR "seedsim cache info --json has no ${k}: ${run_out}")
  endif()
endforeach()

# Without its share/seedsim the installed program fails, listing what it tried
# and naming SEEDSIM_DATA_DIR; the source tree (still in place) is not used.
if(EXISTS "/usr/local/share/seedsim/netlists")
  message(STATUS "skipped the missing-data check: /usr/local/share/seedsim is installed on this machine")
else()
  file(RENAME "${prefix}/share/seedsim" "${prefix}/share/seedsim.aside")
  execute_process(COMMAND "${prefix}/bin/seedsim" measure --freq-hz 11 --amp-mm 4 --sma-g-cm2 1 --no-cache
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  file(RENAME "${prefix}/share/seedsim.aside" "${prefix}/share/seedsim")
  string(FIND "${err}" "${prefix}/share/seedsim" names_share)
  string(FIND "${err}" "${SOURCE_DIR}" names_source)
  if(NOT rc EQUAL 3 OR NOT err MATCHES "SEEDSIM_DATA_DIR" OR names_share EQUAL -1 OR NOT names_source EQUAL -1)
    message(FATAL_ERROR "seedsim without its data: exit ${rc} (want 3, a list of folders tried without the source "
                        "tree, and SEEDSIM_DATA_DIR):\n${out}\n${err}")
  endif()
endif()

# Phase 2 with the source and build trees hidden.
file(COPY "${SOURCE_DIR}/examples/consumer/" DESTINATION "${WORK_DIR}/consumer_src")
file(COPY "${CMAKE_CURRENT_LIST_FILE}" DESTINATION "${WORK_DIR}")
get_filename_component(script_name "${CMAKE_CURRENT_LIST_FILE}" NAME)
file(WRITE "${WORK_DIR}/hide.sh" [=[
# hide.sh DIR... -- COMMAND...: COMMAND with an empty tmpfs over each DIR (in this mount namespace).
set -e
while [ "$1" != "--" ]; do mount -t tmpfs -o size=1m,mode=0755 seedsim-hidden "$1"; shift; done
shift
exec "$@"
]=])
set(hide "${SOURCE_DIR}")
string(FIND "${BUILD_DIR}/" "${SOURCE_DIR}/" at)
if(NOT at EQUAL 0)
  list(APPEND hide "${BUILD_DIR}")
endif()
# As root a mount namespace; otherwise a user namespace that maps the caller to root.
find_program(UNSHARE unshare)
set(hidden 0)
if(UNSHARE)
  file(MAKE_DIRECTORY "${WORK_DIR}/probe")
  foreach(how "--mount" "--user;--map-root-user;--mount")
    execute_process(COMMAND ${UNSHARE} ${how} --propagation private sh "${WORK_DIR}/hide.sh" "${WORK_DIR}/probe" -- true
                    RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
    if(rc EQUAL 0)
      set(hidden 1)
      set(unshare_how ${how})
      break()
    endif()
  endforeach()
endif()
set(phase2 ${CMAKE_COMMAND} -DPHASE=hidden -DHIDDEN=${hidden} "-DWORK_DIR=${WORK_DIR}" "-DSOURCE_DIR=${SOURCE_DIR}"
    "-DVERSION=${VERSION}" -P "${WORK_DIR}/${script_name}")
if(hidden)
  message(STATUS "source tree hidden: ${hide}")
  run(${UNSHARE} ${unshare_how} --propagation private sh "${WORK_DIR}/hide.sh" ${hide} -- ${phase2})
else()
  message(WARNING "unshare --mount is not permitted here: the consumer is built with the source tree in place")
  run(${phase2})
endif()
message(STATUS "${run_out}")
