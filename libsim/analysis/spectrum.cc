#include "analysis/spectrum.h"
#include "analysis/fftw_lock.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>

namespace seedsim::analysis {

std::mutex& FftwPlannerLock() {
  static std::mutex m;  // FFTW's planner is not thread-safe
  return m;
}

std::complex<double> Spectrum::At(double f_hz) const {
  if (freq_hz.empty() || df_hz <= 0) throw std::invalid_argument("empty spectrum");
  const long k = std::lround(f_hz / df_hz);
  if (k < 0 || std::size_t(k) >= amplitude.size()) throw std::out_of_range("frequency outside the spectrum");
  return amplitude[std::size_t(k)];
}

Spectrum AmplitudeSpectrum(const std::vector<double>& x, double dt_s) {
  if (x.size() < 2 || !(dt_s > 0)) throw std::invalid_argument("AmplitudeSpectrum needs >= 2 samples and dt > 0");
  const int n = int(x.size());
  std::vector<double> in(x);
  std::vector<fftw_complex> out(std::size_t(n / 2 + 1));
  fftw_plan plan;
  {
    std::lock_guard<std::mutex> lock(FftwPlannerLock());
    plan = fftw_plan_dft_r2c_1d(n, in.data(), out.data(), FFTW_ESTIMATE);
  }
  fftw_execute(plan);
  {
    std::lock_guard<std::mutex> lock(FftwPlannerLock());
    fftw_destroy_plan(plan);
  }
  Spectrum s;
  s.df_hz = 1.0 / (double(n) * dt_s);
  s.freq_hz.resize(out.size());
  s.amplitude.resize(out.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    s.freq_hz[k] = double(k) * s.df_hz;
    // FFTW: X_k = Σ x_j e^{-2πi jk/N}; a_k = 2 X_k / N except DC and Nyquist.
    const bool single = k == 0 || (n % 2 == 0 && k == std::size_t(n / 2));
    const double scale = (single ? 1.0 : 2.0) / double(n);
    s.amplitude[k] = std::complex<double>(out[k][0], out[k][1]) * scale;
  }
  return s;
}

std::vector<double> LastWholeCycles(const std::vector<double>& x, double dt_s, double freq_hz, int cycles) {
  const std::size_t count = std::size_t(std::llround(double(cycles) / freq_hz / dt_s));
  if (count == 0 || count > x.size()) throw std::invalid_argument("not enough samples for the requested cycles");
  return std::vector<double>(x.end() - std::ptrdiff_t(count), x.end());
}

std::vector<double> Resample(const std::vector<double>& t, const std::vector<double>& y, double t0_s, double dt_s,
                             std::size_t n) {
  if (t.size() != y.size() || t.empty()) throw std::invalid_argument("Resample: bad input");
  std::vector<double> out(n);
  std::size_t j = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double tq = t0_s + double(i) * dt_s;
    while (j + 1 < t.size() && t[j + 1] < tq) ++j;
    if (tq <= t.front()) out[i] = y.front();
    else if (j + 1 >= t.size()) out[i] = y.back();
    else {
      const double w = (tq - t[j]) / (t[j + 1] - t[j]);
      out[i] = y[j] + w * (y[j + 1] - y[j]);
    }
  }
  return out;
}

}  // namespace seedsim::analysis
