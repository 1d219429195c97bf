# The circuit layer: the five-stage chain (netlists/) run through the engine.
add_library(seedsim_circuit chain.cc reading.cc test_signals.cc data_dir.cc netlist_check.cc)
target_include_directories(seedsim_circuit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_definitions(seedsim_circuit PRIVATE SEEDSIM_DEFAULT_DATA_DIR="${SEEDSIM_DATA_DIR}")
target_link_libraries(seedsim_circuit PUBLIC seedsim_spice)
seedsim_test(chain_test SOURCES chain_test.cc LIBS seedsim_circuit LABELS circuit)
seedsim_test(netlist_check_test SOURCES netlist_check_test.cc LIBS seedsim_circuit LABELS security)
