# Calibration: fitted curves, inversion, errors, sweeps and reports.
add_library(seedsim_calfit fit.cc)
target_include_directories(seedsim_calfit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(seedsim_calfit PUBLIC GSL::gsl)
seedsim_test(fit_test SOURCES fit_test.cc LIBS seedsim_calfit LABELS calibration)
