# The circuit layer: the five-stage chain (netlists/) run through the engine.
# Where the data files are (data_dir.h): its own small library, shared with dem/.
add_library(seedsim_datadir data_dir.cc)
seedsim_component(seedsim_datadir)
# The source tree is used only by programs inside this build tree.
target_compile_definitions(seedsim_datadir PRIVATE SEEDSIM_SOURCE_DATA_DIR="${SEEDSIM_DATA_DIR}"
                           SEEDSIM_BUILD_DIR="${CMAKE_BINARY_DIR}"
                           SEEDSIM_INSTALLED_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/seedsim"
                           SEEDSIM_INSTALL_DATA_SUBDIR="${CMAKE_INSTALL_DATADIR}/seedsim")
seedsim_test(data_dir_test SOURCES data_dir_test.cc LIBS seedsim_datadir LABELS circuit)
target_compile_definitions(data_dir_test PRIVATE SEEDSIM_TEST_SOURCE_DIR="${SEEDSIM_DATA_DIR}")

add_library(seedsim_circuit chain.cc reading.cc split_reading.cc test_signals.cc netlist_check.cc temperature.cc)
seedsim_component(seedsim_circuit)
target_link_libraries(seedsim_circuit PUBLIC seedsim_spice seedsim_datadir PRIVATE seedsim_analysis)
seedsim_test(chain_test SOURCES chain_test.cc LIBS seedsim_circuit LABELS circuit)
seedsim_test(temperature_test SOURCES temperature_test.cc LIBS seedsim_circuit LABELS circuit)
seedsim_test(netlist_check_test SOURCES netlist_check_test.cc LIBS seedsim_circuit LABELS security)
