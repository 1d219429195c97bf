# Tests of the netlists in netlists/ against circuit theory, on the real libngspice.
seedsim_test(stages_test SOURCES stages_test.cc LIBS seedsim_spice LABELS circuit)

# The seedsim program on crafted, untrusted scenes: exit codes and messages
# of every case in issue 11 (command injection, path traversal, gate bypass,
# lying caches, exit codes).
add_test(NAME untrusted_input_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/untrusted_input_test.sh $<TARGET_FILE:seedsim> ${SEEDSIM_DATA_DIR})
set_tests_properties(untrusted_input_cli PROPERTIES LABELS security TIMEOUT 600)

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
