# Benchmarks: executables, never timed unit tests. Run them by hand (see README).
add_executable(engine_bench engine_bench.cc)
target_link_libraries(engine_bench PRIVATE seedsim_spice seedsim_circuit)
include(${CMAKE_CURRENT_SOURCE_DIR}/dem.cmake)
