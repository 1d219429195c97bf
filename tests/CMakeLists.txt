# Tests of the netlists in netlists/ against circuit theory, on the real libngspice.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/stages_test.cc)
  seedsim_test(stages_test SOURCES stages_test.cc LIBS seedsim_spice LABELS circuit)
endif()
