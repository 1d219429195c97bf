// seedsim::analysis — spectra of sampled signals (FFTW) and cycle statistics.
//
// Thread-safety: all functions may be called concurrently (FFTW planning is
// serialised internally).
#pragma once

#include <complex>
#include <vector>

namespace seedsim::analysis {

// One-sided amplitude spectrum: with N samples at interval dt_s, bin k is at
// k / (N dt_s) and x(t) = Σ_k |a_k| cos(2π f_k t + arg a_k) (a_0 is the mean).
// Use a whole number of periods of the frequencies of interest (no window).
struct Spectrum {
  double df_hz = 0.0;
  std::vector<double> freq_hz;
  std::vector<std::complex<double>> amplitude;  // units of x
  // Complex amplitude of the bin nearest to f_hz.
  std::complex<double> At(double f_hz) const;
};

Spectrum AmplitudeSpectrum(const std::vector<double>& x, double dt_s);

// Samples [first, first + count) of x: the last `cycles` whole periods of
// freq_hz in a signal of interval dt_s (count rounded to whole samples).
std::vector<double> LastWholeCycles(const std::vector<double>& x, double dt_s, double freq_hz, int cycles);

// Resamples y(t) given on a non-uniform grid t onto a uniform grid of
// interval dt_s over [t0_s, t0_s + n dt_s) (linear interpolation).
std::vector<double> Resample(const std::vector<double>& t, const std::vector<double>& y, double t0_s,
                             double dt_s, std::size_t n);

}  // namespace seedsim::analysis
