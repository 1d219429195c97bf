# Monte Carlo tolerance analysis: tolerances, counter-based sampling, samples
# on forked workers, the SQLite store, statistics and reports.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3 QUIET IMPORTED_TARGET sqlite3)
seedsim_require(SQLITE3_FOUND "SQLite 3" "libsqlite3-dev")

add_library(seedsim_montecarlo counter_rng.cc tolerance.cc sample.cc store.cc runner.cc results.cc sensitivity.cc
            decorrelated_lhs.cc gum_repeatability.cc surrogate.cc order_stats.cc result_stats.cc result_plots.cc
            input_names.cc worst_case.cc jcgm101.cc surrogate_method.cc surrogate_report.cc variants.cc)
seedsim_component(seedsim_montecarlo)
target_link_libraries(seedsim_montecarlo PUBLIC seedsim_scene seedsim_circuit seedsim_pipeline seedsim_calibration
                      nlohmann_json::nlohmann_json PRIVATE seedsim_plot PkgConfig::SQLITE3 GSL::gsl Eigen3::Eigen tomlplusplus::tomlplusplus)

seedsim_test(counter_rng_test SOURCES counter_rng_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
seedsim_test(tolerance_test SOURCES tolerance_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
target_compile_definitions(tolerance_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
seedsim_test(sensitivity_test SOURCES sensitivity_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
seedsim_test(decorrelated_lhs_test SOURCES decorrelated_lhs_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
seedsim_test(results_test SOURCES results_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
target_compile_definitions(results_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
seedsim_test(surrogate_test SOURCES surrogate_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
target_compile_definitions(surrogate_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
seedsim_test(variants_test SOURCES variants_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
target_compile_definitions(variants_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
seedsim_test(order_stats_test SOURCES order_stats_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
seedsim_test(worst_case_test SOURCES worst_case_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
target_compile_definitions(worst_case_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
seedsim_test(jcgm101_test SOURCES jcgm101_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
seedsim_test(surrogate_method_test SOURCES surrogate_method_test.cc LIBS seedsim_montecarlo LABELS montecarlo)
target_compile_definitions(surrogate_method_test PRIVATE SEEDSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
