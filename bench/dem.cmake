# DEM benchmark and reduced-model fit (included by bench/CMakeLists.txt).
add_executable(dem_bench ${CMAKE_CURRENT_LIST_DIR}/dem_bench.cc)
target_link_libraries(dem_bench PRIVATE seedsim_dem)
add_executable(seedsim_dem_fit ${CMAKE_CURRENT_LIST_DIR}/dem_fit.cc)
target_link_libraries(seedsim_dem_fit PRIVATE seedsim_dem CLI11::CLI11)
add_executable(seedsim_dem_stats ${CMAKE_CURRENT_LIST_DIR}/dem_stats.cc)
target_link_libraries(seedsim_dem_stats PRIVATE seedsim_dem CLI11::CLI11)
# Momentum transfer at the thick-bed nodes, fitted to full-DEM readings.
add_executable(seedsim_transfer_fit ${CMAKE_CURRENT_LIST_DIR}/transfer_fit.cc)
target_link_libraries(seedsim_transfer_fit PRIVATE seedsim_pipeline seedsim_calibration CLI11::CLI11)
# The same sphere bed in seedsim and (if installed) LIGGGHTS, 1 and 2 cores.
add_executable(dem_vs_liggghts ${CMAKE_CURRENT_LIST_DIR}/dem_vs_liggghts.cc)
target_link_libraries(dem_vs_liggghts PRIVATE seedsim_dem)
# Google Benchmark micro-benchmarks of the DEM step and neighbour search.
add_executable(dem_micro_bench ${CMAKE_CURRENT_LIST_DIR}/dem_micro_bench.cc)
target_link_libraries(dem_micro_bench PRIVATE seedsim_dem benchmark::benchmark)
