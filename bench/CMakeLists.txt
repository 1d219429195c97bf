# Benchmarks: executables, never timed unit tests. Run them by hand (see README).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/engine_bench.cc)
add_executable(engine_bench engine_bench.cc)
target_link_libraries(engine_bench PRIVATE seedsim_spice seedsim_circuit)
target_compile_definitions(engine_bench PRIVATE SEEDSIM_DEFAULT_DATA_DIR="${SEEDSIM_DATA_DIR}")
endif()
include(${CMAKE_CURRENT_SOURCE_DIR}/dem.cmake OPTIONAL)
