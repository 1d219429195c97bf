# Calibration: fitted curves, inversion, errors, sweeps and reports.
add_library(seedsim_calfit fit.cc)
seedsim_component(seedsim_calfit)
target_link_libraries(seedsim_calfit PUBLIC GSL::gsl)
seedsim_test(fit_test SOURCES fit_test.cc LIBS seedsim_calfit LABELS calibration)

add_library(seedsim_calibration calibrate.cc report.cc tables.cc)
seedsim_component(seedsim_calibration)
target_link_libraries(seedsim_calibration PUBLIC seedsim_calfit seedsim_pipeline seedsim_progress PRIVATE seedsim_plot nlohmann_json::nlohmann_json Threads::Threads)
seedsim_test(calibrate_test SOURCES calibrate_test.cc LIBS seedsim_calibration LABELS calibration)
