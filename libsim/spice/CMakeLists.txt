# The ngspice engine: libngspice loaded with dlopen, behind spice/engine.h.
add_library(seedsim_spice engine.cc step_limiter.cc ngspice_version.cc netlist_reader.cc private_folder.cc)
seedsim_component(seedsim_spice)
# sharedspice.h stays private to engine.cc.
target_include_directories(seedsim_spice PRIVATE ${NGSPICE_INCLUDE_DIR})
target_compile_definitions(seedsim_spice PRIVATE SEEDSIM_NGSPICE_SHARED_OBJECT="${NGSPICE_SHARED_OBJECT}")
target_link_libraries(seedsim_spice PUBLIC seedsim_base ${CMAKE_DL_LIBS} Threads::Threads)

seedsim_test(engine_test SOURCES engine_test.cc LIBS seedsim_spice LABELS circuit)
seedsim_test(step_limiter_test SOURCES step_limiter_test.cc LIBS seedsim_spice LABELS "circuit;numerics")
seedsim_test(ngspice_version_test SOURCES ngspice_version_test.cc LIBS seedsim_spice LABELS circuit)
# Netlists read by seedsim, never by ngspice; engines that start where no init
# file can be found; library copies at unguessable paths (issue 25).
seedsim_test(netlist_reader_test SOURCES netlist_reader_test.cc LIBS seedsim_spice LABELS security)
target_compile_definitions(netlist_reader_test PRIVATE SEEDSIM_TEST_DATA_DIR="${SEEDSIM_DATA_DIR}")
