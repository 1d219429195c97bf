# The `seedsim` program: one source file per subcommand.
add_executable(seedsim seedsim/main.cc seedsim/cmd_chain.cc seedsim/cmd_force.cc seedsim/cmd_run.cc seedsim/output.cc seedsim/cmd_cache.cc
               seedsim/cmd_calibrate.cc seedsim/cmd_bench.cc seedsim/cmd_montecarlo.cc seedsim/cmd_merge.cc
               seedsim/fault_injection.cc seedsim/cmd_budget.cc)
target_include_directories(seedsim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(seedsim PRIVATE seedsim_spice seedsim_circuit seedsim_dem seedsim_pipeline seedsim_calibration
                      seedsim_analysis seedsim_progress CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS seedsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Monte Carlo (`seedsim montecarlo`, `seedsim merge`); the MPI driver when MPI is found.
target_link_libraries(seedsim PRIVATE seedsim_montecarlo seedsim_budget)
find_package(MPI QUIET COMPONENTS CXX)
option(SEEDSIM_MPI "seedsim montecarlo --mpi (OpenMPI: libopenmpi-dev)" ${MPI_CXX_FOUND})
if(SEEDSIM_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_link_libraries(seedsim PRIVATE MPI::MPI_CXX)
  target_compile_definitions(seedsim PRIVATE SEEDSIM_WITH_MPI=1)
endif()

seedsim_test(cmd_montecarlo_test SOURCES seedsim/cmd_montecarlo_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
add_dependencies(cmd_montecarlo_test seedsim)
target_compile_definitions(cmd_montecarlo_test PRIVATE SEEDSIM_BIN="$<TARGET_FILE:seedsim>"
                           SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
seedsim_test(cmd_montecarlo_worst_test SOURCES seedsim/cmd_montecarlo_worst_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
add_dependencies(cmd_montecarlo_worst_test seedsim)
target_compile_definitions(cmd_montecarlo_worst_test PRIVATE SEEDSIM_BIN="$<TARGET_FILE:seedsim>"
                           SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
if(SEEDSIM_MPI AND MPIEXEC_EXECUTABLE)
  target_compile_definitions(cmd_montecarlo_test PRIVATE SEEDSIM_MPIRUN="${MPIEXEC_EXECUTABLE}")
endif()
