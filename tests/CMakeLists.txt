# Tests of the netlists in netlists/ against circuit theory, on the real libngspice.
seedsim_test(stages_test SOURCES stages_test.cc LIBS seedsim_spice LABELS circuit)

# Numerics of a reading against the ngspice command-line program (an
# independent path: PWL inputs with every sample a breakpoint).
find_program(SEEDSIM_NGSPICE_PROGRAM ngspice)
seedsim_require(SEEDSIM_NGSPICE_PROGRAM "the ngspice program" "ngspice")
seedsim_test(numerics_test SOURCES numerics_test.cc
             LIBS seedsim_pipeline seedsim_circuit seedsim_scene LABELS numerics)
target_compile_definitions(numerics_test PRIVATE SEEDSIM_NGSPICE_PROGRAM="${SEEDSIM_NGSPICE_PROGRAM}")

# Install into a private temporary prefix; with the source tree hidden, build
# examples/consumer with find_package(seedsim) and check it uses the installed data.
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                 -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install_consumer PROPERTIES LABELS install TIMEOUT 900)

# The seedsim program: exit codes and messages (tests/cli_test.cmake).
foreach(case bad_calibration_csv measure_outside_range measure_thick_bed_note run_progress_versions_no_cache cache_commands did_you_mean
             results_on_stdout)
  add_test(NAME cli_${case}
           COMMAND ${CMAKE_COMMAND} -DSEEDSIM=$<TARGET_FILE:seedsim> -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                   -DWORK_DIR=${CMAKE_BINARY_DIR}/cli_test_${case} -DCASE=${case} -DVERSION=${PROJECT_VERSION}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)
  set_tests_properties(cli_${case} PROPERTIES LABELS cli TIMEOUT 300)
endforeach()

# The seedsim program on crafted, untrusted scenes: exit codes and messages
# of every case in issue 11 (command injection, path traversal, gate bypass,
# lying caches, exit codes).
add_test(NAME untrusted_input_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/untrusted_input_test.sh $<TARGET_FILE:seedsim> ${SEEDSIM_DATA_DIR})
set_tests_properties(untrusted_input_cli PROPERTIES LABELS security TIMEOUT 600)

# ngspice reads only what seedsim vetted (issue 25): the holes found on 92b31b1,
# one ctest per case (tests/cli/netlist_security_test.sh).
foreach(case spiceinit starhash_bench starhash_include incx libx tilde filesource vsens_param recursive_func
             external_value)
  add_test(NAME security_netlist_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/netlist_security_test.sh ${case} $<TARGET_FILE:seedsim>
                   ${SEEDSIM_DATA_DIR})
  set_tests_properties(security_netlist_${case} PROPERTIES LABELS security TIMEOUT 300)
endforeach()

# Monte Carlo stores that cannot mix (issue 25, item 4): one ctest per case
# (tests/cli/store_security_test.sh; needs the sqlite3 program to craft stores).
foreach(case refused_merge_store samples_negative jobs_huge seed_negative replay_negative other_seed_store
             shard_index_out_of_range readonly_shard locked_folder nonphysical_draw unknown_target inf_record
             recursive_view short_arrays incomplete_shard)
  add_test(NAME security_store_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/store_security_test.sh ${case} $<TARGET_FILE:seedsim>
                   ${SEEDSIM_DATA_DIR})
  set_tests_properties(security_store_${case} PROPERTIES LABELS security TIMEOUT 600)
endforeach()

# Output folders seedsim replaces only when its manifest lists every entry,
# and user/environment errors on their documented exit code (issue 25, items
# 2 and 7), one ctest per case (tests/cli/output_security_test.sh).
foreach(case user_folder_run user_folder_calibrate user_file_added_later bad_manifest planted_staging
             montecarlo_user_folder tables_user_file bench_user_folder committed_manifests
             nyquist_scene cache_dir_file out_disk_full out_read_only cache_read_only
             montecarlo_read_only)
  add_test(NAME security_output_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/output_security_test.sh ${case} $<TARGET_FILE:seedsim>
                   ${SEEDSIM_DATA_DIR})
  set_tests_properties(security_output_${case} PROPERTIES LABELS security TIMEOUT 600 SKIP_RETURN_CODE 77)
endforeach()

# `seedsim calibrate` killed with SIGKILL several times, then rerun: same tables, finished readings reused.
add_test(NAME calibrate_resume_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/resume_test.sh $<TARGET_FILE:seedsim> ${SEEDSIM_DATA_DIR})
set_tests_properties(calibrate_resume_cli PROPERTIES LABELS security TIMEOUT 600)

# Extreme but legal inputs against physical expectations; illegal inputs refused (label `stress`).
seedsim_test(stress_test SOURCES stress_test.cc LIBS seedsim_pipeline seedsim_dem LABELS stress)

# libFuzzer targets: only with clang and -DSEEDSIM_FUZZ=ON (tests/fuzz/run_fuzzers.sh).
option(SEEDSIM_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(SEEDSIM_FUZZ)
  add_subdirectory(fuzz)
endif()
# The split reading against tight shooting readings (label numerics).
seedsim_test(split_reading_test SOURCES split_reading_test.cc
             LIBS seedsim_pipeline seedsim_circuit seedsim_scene LABELS numerics)

# The library never prints, reads the environment (but for documented
# settings), handles signals or sets the locale (tests/library_quiet_test.cmake);
# the second test proves every rule catches a planted offence.
add_test(NAME library_quiet
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/library_quiet_test.cmake)
add_test(NAME library_quiet_rules
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DPLANT=1
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/library_quiet_test.cmake)
set_tests_properties(library_quiet library_quiet_rules PROPERTIES LABELS lint TIMEOUT 60)
