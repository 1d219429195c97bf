# Analysis: spectra (FFTW), resampling of simulated waveforms, Pareto fronts.
add_library(seedsim_analysis spectrum.cc pareto.cc scatter.cc periodic_response.cc)
seedsim_component(seedsim_analysis)
target_link_libraries(seedsim_analysis PRIVATE PkgConfig::FFTW3 GSL::gsl seedsim_sensors)
seedsim_test(spectrum_test SOURCES spectrum_test.cc LIBS seedsim_analysis LABELS analysis)
seedsim_test(pareto_test SOURCES pareto_test.cc LIBS seedsim_analysis LABELS analysis)
seedsim_test(scatter_test SOURCES scatter_test.cc LIBS seedsim_analysis LABELS analysis)
seedsim_test(periodic_response_test SOURCES periodic_response_test.cc LIBS seedsim_analysis LABELS analysis)
