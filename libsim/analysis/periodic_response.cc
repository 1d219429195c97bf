#include "analysis/periodic_response.h"

#include <fftw3.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_spline.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "analysis/fftw_lock.h"

namespace seedsim::analysis {

namespace {

struct SplineDeleter {
  void operator()(gsl_spline* s) const { gsl_spline_free(s); }
};
struct AccelDeleter {
  void operator()(gsl_interp_accel* a) const { gsl_interp_accel_free(a); }
};

// Phase of each H, unwrapped along the list (steps of more than π taken as
// wraps): the sweep must be dense enough that the true phase moves less.
std::vector<double> UnwrappedPhase(const std::vector<std::complex<double>>& h) {
  std::vector<double> phase(h.size());
  double offset = 0.0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double p = std::arg(h[i]);
    if (i > 0) {
      const double prev = phase[i - 1] - offset;
      if (p - prev > std::numbers::pi) offset -= 2 * std::numbers::pi;
      if (p - prev < -std::numbers::pi) offset += 2 * std::numbers::pi;
    }
    phase[i] = p + offset;
  }
  return phase;
}

}  // namespace

std::vector<std::complex<double>> InterpolateResponse(const FrequencyResponse& r, const std::vector<double>& f_hz) {
  const std::size_t n = r.freq_hz.size();
  if (n < 3 || r.h.size() != n) throw std::invalid_argument("InterpolateResponse needs >= 3 matching nodes");
  std::vector<double> x(n), mag(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(r.freq_hz[i] > 0) || (i > 0 && !(r.freq_hz[i] > r.freq_hz[i - 1])))
      throw std::invalid_argument("InterpolateResponse needs ascending frequencies > 0");
    if (std::abs(r.h[i]) == 0.0) throw std::invalid_argument("InterpolateResponse: H = 0 at a node");
    x[i] = std::log(r.freq_hz[i]);
    mag[i] = std::log(std::abs(r.h[i]));
  }
  const std::vector<double> phase = UnwrappedPhase(r.h);
  std::unique_ptr<gsl_spline, SplineDeleter> s_mag(gsl_spline_alloc(gsl_interp_cspline, n));
  std::unique_ptr<gsl_spline, SplineDeleter> s_phase(gsl_spline_alloc(gsl_interp_cspline, n));
  std::unique_ptr<gsl_interp_accel, AccelDeleter> acc(gsl_interp_accel_alloc());
  gsl_spline_init(s_mag.get(), x.data(), mag.data(), n);
  gsl_spline_init(s_phase.get(), x.data(), phase.data(), n);
  std::vector<std::complex<double>> out(f_hz.size());
  const double lo = r.freq_hz.front() * (1 - 1e-12), hi = r.freq_hz.back() * (1 + 1e-12);
  for (std::size_t i = 0; i < f_hz.size(); ++i) {
    if (!(f_hz[i] >= lo && f_hz[i] <= hi))
      throw std::invalid_argument("InterpolateResponse: frequency outside the sweep");
    const double xi = std::clamp(std::log(f_hz[i]), x.front(), x.back());
    out[i] = std::polar(std::exp(gsl_spline_eval(s_mag.get(), xi, acc.get())),
                        gsl_spline_eval(s_phase.get(), xi, acc.get()));
  }
  return out;
}

PeriodicTransform::PeriodicTransform(int samples) : m_(samples) {
  if (samples < 4) throw std::invalid_argument("PeriodicTransform needs >= 4 samples per period");
  real_ = fftw_alloc_real(std::size_t(m_));
  auto* spectrum = fftw_alloc_complex(std::size_t(m_ / 2 + 1));
  spectrum_ = spectrum;
  std::lock_guard<std::mutex> lock(FftwPlannerLock());
  forward_ = fftw_plan_dft_r2c_1d(m_, real_, spectrum, FFTW_ESTIMATE);
  inverse_ = fftw_plan_dft_c2r_1d(m_, spectrum, real_, FFTW_ESTIMATE);
}

PeriodicTransform::~PeriodicTransform() {
  {
    std::lock_guard<std::mutex> lock(FftwPlannerLock());
    fftw_destroy_plan(static_cast<fftw_plan>(forward_));
    fftw_destroy_plan(static_cast<fftw_plan>(inverse_));
  }
  fftw_free(real_);
  fftw_free(spectrum_);
}

std::vector<std::complex<double>> PeriodicTransform::InputCoefficients(const std::vector<double>& u) {
  if (int(u.size()) != m_) throw std::invalid_argument("PeriodicTransform: input size differs from its period");
  std::copy(u.begin(), u.end(), real_);
  fftw_execute(static_cast<fftw_plan>(forward_));
  const auto* z = static_cast<const fftw_complex*>(spectrum_);
  std::vector<std::complex<double>> c(std::size_t(m_ / 2 + 1));
  for (std::size_t k = 0; k < c.size(); ++k) {
    const double x = std::numbers::pi * double(k) / m_;
    const double sinc = k == 0 ? 1.0 : std::sin(x) / x;
    c[k] = std::complex<double>(z[k][0], z[k][1]) * (sinc * sinc / m_);
  }
  return c;
}

std::vector<double> PeriodicTransform::Synthesize(const std::vector<std::complex<double>>& y_k) {
  auto* z = static_cast<fftw_complex*>(spectrum_);
  const std::size_t half = std::size_t(m_ / 2 + 1);
  for (std::size_t k = 0; k < half; ++k) {
    // The Nyquist harmonic (k = M/2) is left out, as promised.
    const bool kept = k < y_k.size() && 2 * k < std::size_t(m_);
    z[k][0] = kept ? y_k[k].real() : 0.0;
    z[k][1] = kept && k > 0 ? y_k[k].imag() : 0.0;
  }
  fftw_execute(static_cast<fftw_plan>(inverse_));
  return std::vector<double>(real_, real_ + m_);
}

}  // namespace seedsim::analysis
