# The uncertainty budget (JCGM 100) of the measured kappa: `seedsim budget`.
add_library(seedsim_budget budget.cc report.cc)
seedsim_component(seedsim_budget)
target_link_libraries(seedsim_budget PUBLIC seedsim_calibration seedsim_scene seedsim_progress
                      PRIVATE seedsim_montecarlo seedsim_pipeline seedsim_plot GSL::gsl nlohmann_json::nlohmann_json
                      tomlplusplus::tomlplusplus Threads::Threads)
seedsim_test(budget_test SOURCES budget_test.cc LIBS seedsim_budget seedsim_montecarlo LABELS budget)
target_compile_definitions(budget_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
