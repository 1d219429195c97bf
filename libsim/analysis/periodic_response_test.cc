// PeriodicTransform and InterpolateResponse against exact references: the
// periodic state of first- and second-order systems driven by a
// piecewise-linear input, integrated exactly in the time domain.
#include "analysis/periodic_response.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <cstdio>
#include <random>

namespace seedsim::analysis {
namespace {

using cd = std::complex<double>;
constexpr double kPi = std::numbers::pi;

// x' = (u - x)/tau for u linear between the samples: exact per segment.
// Returns x at the sample times in the periodic state.
std::vector<double> ExactFirstOrderPeriodic(const std::vector<double>& u, double period_s, double tau_s) {
  const std::size_t m = u.size();
  const double h = period_s / double(m), e = std::exp(-h / tau_s);
  auto step = [&](double x, double u0, double u1) {
    const double slope_tau = (u1 - u0) / h * tau_s;
    return u1 - slope_tau + (x - u0 + slope_tau) * e;
  };
  double x = 0.0;  // the map over one period is affine: x -> lambda x + b
  for (std::size_t j = 0; j < m; ++j) x = step(x, u[j], u[(j + 1) % m]);
  const double b = x, lambda = std::exp(-period_s / tau_s);
  std::vector<double> out(m);
  x = b / (1 - lambda);
  for (std::size_t j = 0; j < m; ++j) {
    out[j] = x;
    x = step(x, u[j], u[(j + 1) % m]);
  }
  return out;
}

std::vector<double> Input(int m, unsigned seed, double noise_sd = 0.05) {
  // A smooth part, a sharp pulse and noise: what a sensor feeds the chain.
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_sd);
  std::vector<double> u(static_cast<std::size_t>(m));
  for (int j = 0; j < m; ++j) {
    const double ph = 2 * kPi * j / m;
    u[std::size_t(j)] = 0.3 + std::sin(4 * ph) + 0.2 * std::cos(12 * ph + 0.3) + n(rng);
    if (j % (m / 4) < 6) u[std::size_t(j)] += 3.0;  // four narrow pulses
  }
  return u;
}

struct Comparison {
  double worst = 0.0, worst_plain = 0.0, omitted = 0.0;
};

// The transform against exact time-domain integration for a first-order
// low-pass of time constant tau. worst_plain: the same without the sinc^2
// factor (the samples taken as band-limited). omitted: a bound on what the
// harmonics the transform leaves out (|k| >= M/2) can add, sum |H_k| |c_k|
// over the alias bands, from the input's DFT (c_{k+nM} = U_k sinc^2(pi (k+nM)/M)).
Comparison CompareFirstOrder(const std::vector<double>& u, double period, double tau) {
  const int m = int(u.size());
  PeriodicTransform tr(m);
  const auto c = tr.InputCoefficients(u);
  auto h = [&](double k) { return 1.0 / cd(1.0, 2 * kPi * k / period * tau); };
  std::vector<cd> y(c.size()), plain(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const double x = kPi * double(k) / m, sinc = k ? std::sin(x) / x : 1.0;
    y[k] = c[k] * h(double(k));
    plain[k] = y[k] / (sinc * sinc);
  }
  const std::vector<double> got = tr.Synthesize(y), rough = tr.Synthesize(plain);
  const std::vector<double> want = ExactFirstOrderPeriodic(u, period, tau);
  Comparison r;
  for (int j = 0; j < m; ++j) {
    r.worst = std::max(r.worst, std::fabs(got[std::size_t(j)] - want[std::size_t(j)]));
    r.worst_plain = std::max(r.worst_plain, std::fabs(rough[std::size_t(j)] - want[std::size_t(j)]));
  }
  for (int k = m / 2; k < 64 * m; ++k) {
    const double x = kPi * k / m, sinc = std::sin(x) / x;
    const std::size_t kk = std::size_t(k % m), kf = kk <= std::size_t(m / 2) ? kk : std::size_t(m) - kk;
    const double u_k = std::abs(c[kf]) / (kf ? std::pow(std::sin(kPi * kf / m) / (kPi * kf / m), 2) : 1.0);
    r.omitted += 2 * u_k * sinc * sinc * std::abs(h(double(k)));
  }
  std::printf("tau %.3g s: worst %.3g V, without sinc^2 %.3g V, omitted-harmonics bound %.3g V\n", tau, r.worst,
              r.worst_plain, r.omitted);
  return r;
}

TEST(PeriodicTransform, FirstOrderLowPassIsExactButForTheOmittedHarmonics) {
  const int m = 4096;
  const double period = 0.4;
  // Noisy input, corner 40 Hz (Nyquist 5 kHz): the omitted harmonics carry
  // the noise near Nyquist; the error stays within their bound.
  const Comparison noisy = CompareFirstOrder(Input(m, 1), period, 0.004);
  EXPECT_LT(noisy.worst, noisy.omitted);
  // Smooth part and pulses, corner 4 Hz: the omitted harmonics are small,
  // and the sinc^2 factor is what makes the response exact.
  const Comparison clean = CompareFirstOrder(Input(m, 1, 0.0), period, 0.04);
  EXPECT_LT(clean.worst, clean.omitted);
  EXPECT_GT(clean.worst_plain, clean.omitted);  // without the factor: outside the bound
}

TEST(PeriodicTransform, CoefficientsAreThoseOfThePiecewiseLinearInput) {
  // (1/T) * integral of the piecewise-linear periodic u times e^{-i w t},
  // segment by segment in closed form, against InputCoefficients.
  const int m = 600;
  const std::vector<double> u = Input(m, 3);
  PeriodicTransform tr(m);
  const auto c = tr.InputCoefficients(u);
  for (int k : {1, 7, 50, 123, 299}) {
    const double w = 2 * kPi * k;  // period 1
    cd sum = 0.0;
    for (int j = 0; j < m; ++j) {
      const double a = double(j) / m, b = double(j + 1) / m, ua = u[std::size_t(j)], ub = u[std::size_t((j + 1) % m)];
      const double slope = (ub - ua) / (b - a);
      // integral of (ua + slope (t - a)) e^{-iwt} over [a, b]
      const cd i(0.0, 1.0), ea = std::exp(-i * w * a), eb = std::exp(-i * w * b);
      sum += (ua * ea - ub * eb) / (i * w) + slope * (eb - ea) / (w * w);
    }
    EXPECT_NEAR(std::abs(c[std::size_t(k)] - sum), 0.0, 1e-12 * (1 + std::abs(sum))) << "k = " << k;
  }
}

TEST(PeriodicTransform, MeanIsTheDcGainTimesTheInputMean) {
  const int m = 1000;  // not a power of two
  const std::vector<double> u = Input(m, 2);
  PeriodicTransform tr(m);
  const auto c = tr.InputCoefficients(u);
  // Trapezoidal mean of the piecewise-linear input = sample mean (periodic).
  double mean = 0.0;
  for (double v : u) mean += v / m;
  EXPECT_NEAR(c[0].real(), mean, 1e-14);
  std::vector<cd> y = {2.5 * c[0]};
  const std::vector<double> out = tr.Synthesize(y);
  for (double v : out) EXPECT_NEAR(v, 2.5 * mean, 1e-13);
}

TEST(InterpolateResponse, SecondOrderSystemFromASparseLogSweep) {
  // Butterworth at 15 Hz times a 40 Hz pole times a 0.8 Hz high-pass, gain -9:
  // the shape of the chain's front end.
  auto h = [](double f) {
    const cd s(0.0, 2 * kPi * f);
    const double w0 = 2 * kPi * 15, wp = 2 * kPi * 40, wh = 2 * kPi * 0.8;
    return -9.0 * (s / (s + wh)) * (wp / (s + wp)) * (w0 * w0 / (s * s + std::sqrt(2.0) * w0 * s + w0 * w0));
  };
  FrequencyResponse r;
  for (double lf = std::log10(2.0); lf <= std::log10(5000.0) + 1e-9; lf += 1.0 / 40) {
    r.freq_hz.push_back(std::pow(10.0, lf));
    r.h.push_back(h(r.freq_hz.back()));
  }
  // Targets a few nodes inside each end: a natural spline's end condition
  // costs accuracy at the ends, so the split reading sweeps past them too.
  const double lo = r.freq_hz[3], hi = r.freq_hz[r.freq_hz.size() - 4];
  std::vector<double> f;
  for (int k = 0; k <= 4000; ++k) f.push_back(lo * std::pow(hi / lo, k / 4000.0));
  const auto got = InterpolateResponse(r, f);
  double worst = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) worst = std::max(worst, std::abs(got[i] - h(f[i])) / std::abs(h(f[i])));
  EXPECT_LT(worst, 1e-6);  // relative, 40 points per decade
  std::printf("interpolation error, 40 points per decade: %.3g (relative)\n", worst);
  EXPECT_THROW(InterpolateResponse(r, {1.0}), std::invalid_argument);
}

}  // namespace
}  // namespace seedsim::analysis
