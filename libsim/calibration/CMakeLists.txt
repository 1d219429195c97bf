# Calibration: fitted curves, inversion, errors, sweeps and reports.
add_library(seedsim_calfit fit.cc interp.cc)
seedsim_component(seedsim_calfit)
target_link_libraries(seedsim_calfit PUBLIC GSL::gsl)
seedsim_test(fit_test SOURCES fit_test.cc LIBS seedsim_calfit LABELS calibration)
seedsim_test(interp_test SOURCES interp_test.cc LIBS seedsim_calfit LABELS calibration)

add_library(seedsim_calibration calibrate.cc report.cc tables.cc)
seedsim_component(seedsim_calibration)
target_link_libraries(seedsim_calibration PUBLIC seedsim_calfit seedsim_pipeline seedsim_progress PRIVATE seedsim_plot nlohmann_json::nlohmann_json Threads::Threads)
seedsim_test(calibrate_test SOURCES calibrate_test.cc LIBS seedsim_calibration LABELS calibration)
# End-to-end validation: full-DEM readings inverted through the committed tables
# (short: label `fidelity`, in the default set; long: label `fidelity_long`, which
# apps/test.sh excludes; `ctest -L fidelity` matches both, `-L fidelity_long` the long one).
seedsim_test(fidelity_test SOURCES fidelity_test.cc LIBS seedsim_calibration LABELS fidelity)
seedsim_test(fidelity_long_test SOURCES fidelity_test.cc LIBS seedsim_calibration LABELS fidelity_long)
target_compile_definitions(fidelity_long_test PRIVATE SEEDSIM_FIDELITY_LONG=1)
