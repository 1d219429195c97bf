// Step limiter tests on synthetic waveforms: every step the limiter allows is
// checked against the exact chord deviation of the waveform itself.
#include "spice/step_limiter.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

namespace seedsim::spice {
namespace {

constexpr double kDt = 20e-6;  // the force generator's sample spacing

Waveform Sampled(std::size_t n, auto f) {
  Waveform w;
  w.dt_s = kDt;
  w.values.resize(n);
  for (std::size_t i = 0; i < n; ++i) w.values[i] = f(double(i) * kDt);
  return w;
}

// Walks the waveform as ngspice would: always asking for `proposal`, taking
// what the limiter allows. Checks every step against the exact deviation and
// the guarantee that a step reaches at least the next sample.
struct WalkStats {
  int steps = 0;
  double worst_ratio = 0.0;  // exact deviation / tolerance
};
WalkStats Walk(const StepLimiter& lim, double proposal_s, double t_end_s, double start_s = 0.0) {
  WalkStats st;
  double t = start_s;
  while (t < t_end_s - 1e-12) {
    const double d = lim.MaxStep(t, proposal_s);
    EXPECT_GT(d, 0.0);
    const double x = t / kDt;
    const double next_sample = (std::floor(x + 1e-7) + 1.0) * kDt - t;
    EXPECT_GE(d, std::min(proposal_s, next_sample) * (1 - 1e-9)) << "at t = " << t;
    const double dev = lim.ChordDeviation(t, d);
    EXPECT_LE(dev, lim.tolerance() * (1 + 1e-9)) << "at t = " << t << ", d = " << d;
    EXPECT_LE(dev, lim.DeviationBound(t, d) * (1 + 1e-9) + 1e-15);
    st.worst_ratio = std::max(st.worst_ratio, dev / lim.tolerance());
    t += d;
    ++st.steps;
  }
  return st;
}

TEST(StepLimiter, SingleKinkInsideOneStepIsCounted) {
  // A ramp that turns at t = 1 ms: 0 before, slope 1000 V/s after.
  const Waveform w = Sampled(101, [](double t) { return t > 1e-3 ? 1000.0 * (t - 1e-3) : 0.0; });
  const StepLimiter lim(w, 1e-3);  // tolerance 1e-3 * 1 V range = 1 mV
  // A step from 0.99 ms to 1.03 ms crosses only the kink at 1 ms: its chord
  // is 7.5 µV... computed exactly below; the limiter must see it.
  const double t = 0.99e-3;
  const double big = 1e-3;  // a step across the kink, far past the tolerance
  EXPECT_GT(lim.ChordDeviation(t, big), lim.tolerance());
  const double d = lim.MaxStep(t, big);
  EXPECT_LT(d, big);
  EXPECT_LE(lim.ChordDeviation(t, d), lim.tolerance() * (1 + 1e-12));
  // Landing exactly on the kink is always allowed.
  EXPECT_GE(d, 1e-3 - t - 1e-15);
  // Beyond the kink, a step in the straight part is not limited.
  EXPECT_DOUBLE_EQ(lim.MaxStep(1.2e-3, 0.5e-3), 0.5e-3);
  Walk(lim, 0.5e-3, 2e-3);
}

TEST(StepLimiter, StepBeforeTheNextSampleIsNeverShortened) {
  const Waveform w = Sampled(11, [](double t) { return std::sin(2e3 * t) * 1e3; });
  const StepLimiter lim(w, 1e-9);  // a tolerance no chord across a sample meets
  // From between samples, the step to the next sample is allowed in full;
  // proposals shorter than that pass unchanged.
  EXPECT_NEAR(lim.MaxStep(0.25 * kDt, 10 * kDt), 0.75 * kDt, 1e-18);
  EXPECT_DOUBLE_EQ(lim.MaxStep(0.25 * kDt, 0.5 * kDt), 0.5 * kDt);
  // From a sample (up to rounding), the next sample is one spacing away.
  EXPECT_NEAR(lim.MaxStep(3 * kDt * (1 - 1e-15), 10 * kDt), kDt, 1e-15);
  Walk(lim, 10 * kDt, 10 * kDt);
}

TEST(StepLimiter, HalfSinePulseIsResolvedAndFlatPartsAreNot) {
  // 0.5 ms half-sine impact of 100 V on a flat baseline, the shape of a seed
  // bed landing.
  const double t_on = 3e-3, width = 0.5e-3;
  const Waveform w = Sampled(401, [&](double t) {
    return (t > t_on && t < t_on + width) ? 100.0 * std::sin(std::numbers::pi * (t - t_on) / width) : 0.0;
  });
  for (double rel : {1e-2, 1e-3, 1e-4}) {
    const StepLimiter lim(w, rel);
    const WalkStats st = Walk(lim, 1e-3, w.end_s());
    // At a loose tolerance the bound is within a small factor of the exact
    // deviation: the limiter is not needlessly strict. (At tight ones every
    // step across the pulse lands on a sample, where the chord is exact.)
    if (rel >= 1e-2) {
      EXPECT_GT(st.worst_ratio, 0.05) << "rel " << rel;
    }
    // Flat before the pulse: full proposals.
    EXPECT_DOUBLE_EQ(lim.MaxStep(0.0, 1e-3), 1e-3);
  }
  // Tighter tolerance, more steps.
  const int coarse = Walk(StepLimiter(w, 1e-2), 1e-3, w.end_s()).steps;
  const int fine = Walk(StepLimiter(w, 1e-4), 1e-3, w.end_s()).steps;
  EXPECT_GT(fine, coarse);
}

TEST(StepLimiter, BandLimitedNoiseMeetsTheBoundEverywhere) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  // White noise smoothed by a 5-tap moving average, on a slow sine.
  std::vector<double> white(2005);
  for (double& x : white) x = g(rng);
  std::size_t i = 0;
  const Waveform w = Sampled(2000, [&](double t) {
    double s = 0;
    for (int k = 0; k < 5; ++k) s += white[i + std::size_t(k)];
    ++i;
    return 1e-3 * s / 5 + std::sin(2 * std::numbers::pi * 11 * t);
  });
  const StepLimiter lim(w, 1e-4);
  const WalkStats st = Walk(lim, 0.5e-3, w.end_s(), 0.3 * kDt);
  EXPECT_GT(st.steps, 10);
}

TEST(StepLimiter, ShorterStepsKeepTheBound) {
  // ngspice may shorten a step after the limiter (a rejected point): the
  // bound is monotone in the step length.
  const Waveform w = Sampled(200, [](double t) { return std::fabs(std::sin(5e3 * t)); });
  const StepLimiter lim(w, 1e-3);
  for (double t : {0.0, 1.3e-4, 7.7e-4}) {
    const double d = lim.MaxStep(t, 2e-3);
    for (double f : {0.9, 0.5, 0.125, 0.01}) EXPECT_LE(lim.DeviationBound(t, f * d), lim.tolerance() * (1 + 1e-12));
  }
}

}  // namespace
}  // namespace seedsim::spice
