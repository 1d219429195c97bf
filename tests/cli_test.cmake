# ctest `cli_*`: the seedsim program's exit codes and messages for bad input,
# refused arguments, progress on a non-terminal and --no-cache.
# Arguments: -DSEEDSIM= -DSOURCE_DIR= -DWORK_DIR= -DCASE=
cmake_minimum_required(VERSION 3.25)

function(seedsim expected_rc)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env SEEDSIM_DATA_DIR=${SOURCE_DIR} TMPDIR=${WORK_DIR}/tmp
                          SEEDSIM_CACHE_KEY=${WORK_DIR}/key/cache.key
                          ${SEEDSIM} ${ARGN}
                  WORKING_DIRECTORY ${WORK_DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc STREQUAL "${expected_rc}")
    message(FATAL_ERROR "seedsim ${ARGN}: exit ${rc}, expected ${expected_rc}\nstdout: ${out}\nstderr: ${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
  set(err "${err}" PARENT_SCOPE)
endfunction()

function(expect text haystack what)
  string(FIND "${haystack}" "${text}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "${what}: expected to contain \"${text}\", got:\n${haystack}")
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR}/tmp)

if(CASE STREQUAL "bad_calibration_csv")
  # A malformed calibration table is a bad input file: exit 3, naming file, line and column.
  file(MAKE_DIRECTORY ${WORK_DIR}/cal)
  file(COPY ${SOURCE_DIR}/calibration/global.csv ${SOURCE_DIR}/calibration/default.toml DESTINATION ${WORK_DIR}/cal)
  # Header and two rows of the committed table; the second row (line 3) gets a bad freq_hz.
  # (String operations only: the rows hold ';', which CMake lists would split.)
  file(READ ${SOURCE_DIR}/calibration/calibration.csv text)
  string(REGEX MATCH "^([^\n]*\n)([^\n]*\n)([^\n]*)\n" m "${text}")
  set(l1 "${CMAKE_MATCH_1}")
  set(l2 "${CMAKE_MATCH_2}")
  string(REGEX REPLACE "^([^,]*),([^,]*)," "\\1,eleven," l3 "${CMAKE_MATCH_3}")
  file(WRITE ${WORK_DIR}/cal/calibration.csv "${l1}${l2}${l3}\n")
  seedsim(3 measure --freq-hz 11 --amp-mm 4 --sma-g-cm2 1 --calibration ${WORK_DIR}/cal --no-cache)
  expect("cal/calibration.csv:3: column 'freq_hz': not a number: \"eleven\"" "${err}" "stderr")
elseif(CASE STREQUAL "measure_outside_range")
  # kappa outside the calibrated 0.2-1.8 g/cm2 is refused (exit 2) before anything is simulated.
  seedsim(2 measure --freq-hz 11 --amp-mm 4 --sma-g-cm2 5 --no-cache)
  expect("outside the calibrated range 0.2-1.8 g/cm2" "${err}" "stderr")
  seedsim(2 measure --freq-hz 11 --amp-mm 4 --sma-g-cm2 2.5 --no-cache)
  expect("--extrapolate" "${err}" "stderr")
  seedsim(2 measure --freq-hz 11 --amp-mm 4 --sma-g-cm2 5 --extrapolate --no-cache)
  expect("force model's limit of 3 g/cm2" "${err}" "stderr")
elseif(CASE STREQUAL "measure_thick_bed_note")
  # Thick beds at high Gamma are validated (on a 60 mm DEM patch, models/reduced/README.md,
  # "Thick beds at high Γ"): the committed parameters flag none, so no note.
  seedsim(0 measure --seed-type 2 --freq-hz 12 --amp-mm 5 --sma-g-cm2 1.8 --no-cache --json)
  expect("\"notes\":[]" "${out}" "stdout")
  expect("\"sma_estimate_g_cm2\":" "${out}" "stdout")
  # A parameter file that marks the node (as the shape fit does before the
  # validation) still gets the reading, with a note saying so.
  file(READ ${SOURCE_DIR}/models/reduced/params.json params)
  string(JSON params SET "${params}" seed_types 2 unvalidated_node 5 "[0, 0, 1]")
  file(WRITE ${WORK_DIR}/marked_params.json "${params}")
  seedsim(0 measure --seed-type 2 --freq-hz 12 --amp-mm 5 --sma-g-cm2 1.8 --no-cache --json
          --reduced-params ${WORK_DIR}/marked_params.json)
  expect("thick bed at high Gamma" "${out}" "stdout")
  expect("\"sma_estimate_g_cm2\":" "${out}" "stdout")
  seedsim(0 measure --seed-type 2 --freq-hz 11 --amp-mm 5 --sma-g-cm2 1.8 --no-cache --json
          --reduced-params ${WORK_DIR}/marked_params.json)
  expect("\"notes\":[]" "${out}" "stdout")
elseif(CASE STREQUAL "run_progress_versions_no_cache")
  # Progress lines on a non-terminal, version keys in the JSON, nothing left in TMPDIR or a cache folder.
  seedsim(0 run ${SOURCE_DIR}/scenes/force_only.toml --out ${WORK_DIR}/out --no-cache --json)
  expect("seedsim: run force_only: 100.0% (1/1 points)" "${err}" "stderr")
  expect("\"seedsim_version\":\"" "${out}" "stdout")
  expect("\"ngspice_version\":\"" "${out}" "stdout")
  file(GLOB left ${WORK_DIR}/tmp/* ${WORK_DIR}/.seedsim-cache)
  if(left)
    message(FATAL_ERROR "--no-cache left files behind: ${left}")
  endif()
  seedsim(0 run ${SOURCE_DIR}/scenes/force_only.toml --out ${WORK_DIR}/out --no-cache --quiet)
  string(FIND "${err}" "100.0%" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "--quiet still shows progress:\n${err}")
  endif()
elseif(CASE STREQUAL "cache_commands")
  # One option spelling for every command; cache info / clear.
  seedsim(0 run ${SOURCE_DIR}/scenes/force_only.toml --out ${WORK_DIR}/out --cache-dir ${WORK_DIR}/c)
  seedsim(0 cache info --cache-dir ${WORK_DIR}/c --json)
  expect("\"entries\":1" "${out}" "cache info")
  expect("\"force\":{\"entries\":1" "${out}" "cache info")
  expect("\"max_mb\":4096.0,\"max_mb_source\":\"last run's default\"" "${out}" "cache info: the default cap")
  # The cap in force is the one the last run used, not the default.
  seedsim(0 run ${SOURCE_DIR}/scenes/force_only.toml --out ${WORK_DIR}/out --cache-dir ${WORK_DIR}/c --cache-max-mb 500)
  seedsim(0 cache info --cache-dir ${WORK_DIR}/c --json)
  expect("\"max_mb\":500.0,\"max_mb_source\":\"last run's --cache-max-mb\"" "${out}" "cache info: the cap in force")
  seedsim(0 force --seed-type 1 --freq-hz 11 --amp-mm 4 --sma-g-cm2 1 --model reduced --duration-s 0.2 --seed 3
          --out ${WORK_DIR}/f.csv --cache ${WORK_DIR}/c)
  seedsim(0 cache info --cache ${WORK_DIR}/c --json)
  expect("\"entries\":2" "${out}" "cache info after force (old spelling --cache)")
  seedsim(0 cache clear --cache-dir ${WORK_DIR}/c --json)
  expect("\"removed_entries\":2" "${out}" "cache clear")
  if(EXISTS ${WORK_DIR}/c)
    message(FATAL_ERROR "cache clear left ${WORK_DIR}/c")
  endif()
  # A cache key file others can read is refused with exit 3, naming the file.
  file(CHMOD ${WORK_DIR}/key/cache.key PERMISSIONS OWNER_READ OWNER_WRITE WORLD_READ)
  seedsim(3 run ${SOURCE_DIR}/scenes/force_only.toml --out ${WORK_DIR}/out --cache-dir ${WORK_DIR}/c)
  expect("cache key file ${WORK_DIR}/key/cache.key: is accessible by group or others" "${err}" "unsafe key file")
  seedsim(0 --version)
  expect("seedsim ${VERSION} (ngspice " "${out}" "--version")
else()
  message(FATAL_ERROR "unknown CASE ${CASE}")
endif()
file(REMOVE_RECURSE ${WORK_DIR})
