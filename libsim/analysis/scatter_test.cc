// Cycle scatter: per-cycle first harmonics and chain-filtered trough depths
// recovered from synthetic forces (against the filters' analytic response),
// and the n-cycle scatter against the statistics of the series.
#include "analysis/scatter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <complex>
#include <numbers>
#include <random>

namespace seedsim::analysis {
namespace {

const ScatterOptions kHarmonic{ScatterOptions::Series::kFirstHarmonic};

// A force whose cycle k is amps[k] (1 + sin(ωt)) (a positive, impact-like
// load with first harmonic amps[k]).
spice::Waveform Cycles(const std::vector<double>& amps, double f_hz, double dt_s) {
  spice::Waveform w{0.0, dt_s, {}};
  const double period = 1.0 / f_hz;
  const auto n = std::size_t(std::llround(double(amps.size()) * period / dt_s));
  for (std::size_t i = 0; i <= n; ++i) {
    const double t = double(i) * dt_s;
    const auto k = std::min(amps.size() - 1, std::size_t(t / period));
    w.values.push_back(amps[k] * (1.0 + std::sin(2 * std::numbers::pi * f_hz * t)));
  }
  return w;
}

TEST(CycleScatter, FirstHarmonicPerCycleIsExact) {
  const std::vector<double> amps = {1.0, 2.0, 0.5, 1.5};
  const auto a = CycleFirstHarmonic(Cycles(amps, 10.0, 1e-5), 10.0);
  ASSERT_EQ(a.size(), amps.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(a[k], amps[k], 1e-6 * amps[k]);
}

TEST(CycleScatter, PeriodicForceHasNoScatter) {
  const CycleScatter s = EstimateCycleScatter(Cycles(std::vector<double>(12, 2.0), 11.0, 2e-5), 11.0, kHarmonic);
  EXPECT_EQ(s.cycles, 12);
  EXPECT_NEAR(s.cycle_rel, 0.0, 1e-5);  // cycle bounds fall between samples: O(dt/T)² wobble
  EXPECT_EQ(s.CyclesForBudget(0.003), 1);
}

TEST(CycleScatter, IndependentCyclesAverageAsOneOverRootN) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(1.0, 0.1);
  std::vector<double> amps(400);
  for (double& x : amps) x = g(rng);
  const CycleScatter s = EstimateCycleScatter(Cycles(amps, 10.0, 1e-4), 10.0, kHarmonic);
  EXPECT_EQ(s.cycles, 400);
  EXPECT_NEAR(s.cycle_rel, 0.1, 0.01);            // σ/mean of the draws
  EXPECT_NEAR(s.lag1_correlation, 0.0, 0.15);     // independent draws: |ρ| ~ 1/√400
  // Against the series' own window means (non-overlapping windows of 16).
  double m = 0, v = 0;
  const int n = 16, windows = 400 / n;
  std::vector<double> means;
  for (int w = 0; w < windows; ++w) {
    double sum = 0;
    for (int k = 0; k < n; ++k) sum += amps[std::size_t(w * n + k)];
    means.push_back(sum / n);
    m += sum / n;
  }
  m /= windows;
  for (double x : means) v += (x - m) * (x - m);
  const double observed = std::sqrt(v / (windows - 1)) / m;
  EXPECT_NEAR(s.RelativeScatter(n), observed, 0.4 * observed);  // 25 windows: ±14 % sampling error (1 σ)
  EXPECT_NEAR(s.RelativeScatter(n), s.cycle_rel / 4.0, 0.2 * s.cycle_rel / 4.0);
  // The budget's cycle count is the first n that meets it.
  const int need = s.CyclesForBudget(0.003);
  EXPECT_LE(s.RelativeScatter(need), 0.003);
  EXPECT_GT(s.RelativeScatter(need - 1), 0.003);
}

TEST(CycleScatter, PeriodDoublingAveragesOutFasterThanIndependentCycles) {
  // Alternating high and low landings (period doubling): ρ ≈ −1, so pairs
  // of cycles cancel and a 2-cycle mean scatters far less than σ/√2.
  std::vector<double> amps;
  for (int k = 0; k < 16; ++k) amps.push_back(k % 2 ? 0.8 : 1.2);
  const CycleScatter s = EstimateCycleScatter(Cycles(amps, 12.0, 2e-5), 12.0, kHarmonic);
  EXPECT_LT(s.lag1_correlation, -0.85);
  EXPECT_LT(s.RelativeScatter(2), 0.5 * s.cycle_rel / std::sqrt(2.0));
  // And momentum stored over many cycles (slow drift, ρ > 0) averages out slower.
  std::vector<double> drift;
  for (int k = 0; k < 32; ++k) drift.push_back(1.0 + 0.2 * std::sin(2 * std::numbers::pi * k / 32.0));
  const CycleScatter d = EstimateCycleScatter(Cycles(drift, 12.0, 2e-5), 12.0, kHarmonic);
  EXPECT_GT(d.lag1_correlation, 0.85);
  EXPECT_GT(d.RelativeScatter(8), 2.0 * d.cycle_rel / std::sqrt(8.0));
}

// |H(f)| of the chain filter the trough series models: first-order pole
// times the second-order low-pass.
double ChainGain(double f_hz, const ScatterOptions& o = {}) {
  const std::complex<double> j(0.0, 1.0);
  const double x = f_hz / o.lowpass_hz;
  return std::abs(1.0 / (1.0 + j * f_hz / o.pole_hz)) * std::abs(1.0 / (1.0 - x * x + j * x / o.lowpass_q));
}

TEST(CycleTroughDepth, SineMatchesTheFiltersAnalyticGain) {
  // F = W (1 + sin ωt): the filtered trough lies W |H(f)| below the mean W.
  for (double f : {9.0, 11.0, 13.0}) {
    spice::Waveform w{0.0, 2e-5, {}};
    const double weight = 3.0;
    for (int i = 0; i <= int(std::lround(12 / f / 2e-5)); ++i)
      w.values.push_back(weight * (1.0 + std::sin(2 * std::numbers::pi * f * i * 2e-5)));
    const auto a = CycleTroughDepth(w, f);
    ASSERT_GE(a.size(), 9u) << f;
    // The filter starts at the mean, not in the sine's steady state: its
    // transient decays within a few cycles (the 15 Hz pole pair, Q 0.707).
    for (std::size_t k = 3; k < a.size(); ++k) EXPECT_NEAR(a[k], weight * ChainGain(f), 2e-3 * weight) << f << " " << k;
    const CycleScatter s = EstimateCycleScatter(w, f);
    EXPECT_LT(s.cycle_rel, 0.02) << f;
  }
}

// An impact train of equal impulses (area W T each, 1 ms triangles) landing
// at k T + jitter_k: the momentum the bed delivers is the same every cycle,
// only the landing time wanders. Landings sit at the cycle boundary, as at
// high Γ, where a jittered landing moves its impulse into the other cycle.
spice::Waveform JitteredImpacts(double f_hz, int cycles, double jitter_s, uint64_t seed) {
  const double dt = 2e-5, period = 1.0 / f_hz, weight = 2.0, width = 1e-3;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-jitter_s, jitter_s);
  spice::Waveform w{0.0, dt, std::vector<double>(std::size_t(std::lround(cycles * period / dt)) + 1, 0.0)};
  const double height = 2.0 * weight * period / width;  // triangle of area W T
  for (int k = 1; k < cycles; ++k) {
    const double t_land = k * period + u(rng);
    for (std::size_t i = 0; i < w.values.size(); ++i) {
      const double x = (double(i) * dt - t_land) / (0.5 * width);
      if (std::fabs(x) < 1.0) w.values[i] += height * (1.0 - std::fabs(x));
    }
  }
  return w;
}

TEST(CycleTroughDepth, LandingJitterLeavesTheReadingSeriesAlone) {
  const double f = 13.0;
  const spice::Waveform w = JitteredImpacts(f, 64, 2e-3, 5);
  const CycleScatter trough = EstimateCycleScatter(w, f);
  const CycleScatter harmonic = EstimateCycleScatter(w, f, kHarmonic);
  // ±2 ms of jitter on a 77 ms period shifts each cycle's filtered trough by
  // a few per cent at most; the per-cycle projection swings by whole impacts.
  EXPECT_LT(trough.cycle_rel, 0.05);
  EXPECT_GT(harmonic.cycle_rel, 0.3);
  EXPECT_GT(harmonic.RelativeScatter(8), 4 * trough.RelativeScatter(8));
}

TEST(CycleTroughDepth, AlternatingImpulsesShowAsPeriodDoubling) {
  // Impulses alternating 1.3 and 0.7 W T (irregular, period-doubled landings):
  // the trough depths alternate too, and pairs of cycles cancel. The depth
  // is the cycle's mean force (±30 % here, relative sd 0.3) less a trough
  // near zero force, which the filter's memory of the last impulse shifts a
  // little: so the depths scatter about as much as the impulses.
  const double f = 12.0, dt = 2e-5, period = 1.0 / f, width = 1e-3;
  spice::Waveform w{0.0, dt, std::vector<double>(std::size_t(std::lround(40 * period / dt)) + 1, 0.0)};
  for (int k = 0; k < 40; ++k) {
    const double area = (k % 2 ? 1.3 : 0.7) * period, t_land = (k + 0.5) * period;
    for (std::size_t i = 0; i < w.values.size(); ++i) {
      const double x = (double(i) * dt - t_land) / (0.5 * width);
      if (std::fabs(x) < 1.0) w.values[i] += 2.0 * area / width * (1.0 - std::fabs(x));
    }
  }
  const CycleScatter s = EstimateCycleScatter(w, f);
  EXPECT_GT(s.cycle_rel, 0.2);
  EXPECT_LT(s.cycle_rel, 0.4);
  EXPECT_LT(s.lag1_correlation, -0.85);
  EXPECT_LT(s.RelativeScatter(8), 0.5 * s.cycle_rel / std::sqrt(8.0));
}

TEST(CycleTroughDepth, TooShortARecordGivesNoEstimate) {
  spice::Waveform w{0.0, 1e-4, std::vector<double>(100, 1.0)};  // 10 ms at 11 Hz: no whole cycle
  EXPECT_TRUE(CycleTroughDepth(w, 11.0).empty());
  EXPECT_LT(EstimateCycleScatter(w, 11.0).cycles, 3);
}

}  // namespace
}  // namespace seedsim::analysis
