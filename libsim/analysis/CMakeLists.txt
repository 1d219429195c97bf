# Analysis: spectra (FFTW) and resampling of simulated waveforms.
add_library(seedsim_analysis spectrum.cc)
seedsim_component(seedsim_analysis)
target_link_libraries(seedsim_analysis PRIVATE PkgConfig::FFTW3)
seedsim_test(spectrum_test SOURCES spectrum_test.cc LIBS seedsim_analysis LABELS analysis)
