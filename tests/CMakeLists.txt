# Tests of the netlists in netlists/ against circuit theory, on the real libngspice.
seedsim_test(stages_test SOURCES stages_test.cc LIBS seedsim_spice LABELS circuit)

# Numerics of a reading against the ngspice command-line program (an
# independent path: PWL inputs with every sample a breakpoint).
find_program(SEEDSIM_NGSPICE_PROGRAM ngspice)
seedsim_require(SEEDSIM_NGSPICE_PROGRAM "the ngspice program" "ngspice")
seedsim_test(numerics_test SOURCES numerics_test.cc
             LIBS seedsim_pipeline seedsim_circuit seedsim_scene LABELS numerics)
target_compile_definitions(numerics_test PRIVATE SEEDSIM_NGSPICE_PROGRAM="${SEEDSIM_NGSPICE_PROGRAM}")
