# Tests of the netlists in netlists/ against circuit theory, on the real libngspice.
seedsim_test(stages_test SOURCES stages_test.cc LIBS seedsim_spice LABELS circuit)
