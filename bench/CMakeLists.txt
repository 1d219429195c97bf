# Benchmarks: executables, never timed unit tests. Run them by hand (see README).
add_executable(engine_bench engine_bench.cc)
target_link_libraries(engine_bench PRIVATE seedsim_spice seedsim_circuit)
include(${CMAKE_CURRENT_SOURCE_DIR}/dem.cmake)
# Google Benchmark micro-benchmarks of the hot loops (limiter, shooting, DEM
# contact kernel, reduced model).
add_executable(micro_bench micro_bench.cc)
target_link_libraries(micro_bench PRIVATE seedsim_spice seedsim_circuit seedsim_dem seedsim_sensors benchmark::benchmark)
# Margins of the sensor front-end and every stage to their rails over the
# operating range (the table in netlists/README.md).
add_executable(margins margins.cc)
target_link_libraries(margins PRIVATE seedsim_pipeline seedsim_calibration CLI11::CLI11)
# Time of the Monte Carlo surrogate draws (--method surrogate) at a scene's size.
add_executable(surrogate_bench surrogate_bench.cc)
target_link_libraries(surrogate_bench PRIVATE seedsim_montecarlo CLI11::CLI11)
