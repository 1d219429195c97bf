# The `seedsim` program: one source file per subcommand.
add_executable(seedsim seedsim/main.cc seedsim/cmd_chain.cc seedsim/cmd_force.cc seedsim/cmd_run.cc seedsim/output.cc seedsim/cmd_cache.cc
               seedsim/cmd_calibrate.cc seedsim/cmd_bench.cc)
target_compile_definitions(seedsim PRIVATE SEEDSIM_DEFAULT_DATA_DIR="${SEEDSIM_DATA_DIR}")
target_include_directories(seedsim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(seedsim PRIVATE seedsim_spice seedsim_circuit seedsim_dem seedsim_pipeline seedsim_calibration
                      seedsim_analysis seedsim_progress CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS seedsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
