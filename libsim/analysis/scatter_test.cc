// Cycle scatter: per-cycle first harmonics recovered exactly from synthetic
// forces, and the n-cycle scatter against the statistics of the series.
#include "analysis/scatter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace seedsim::analysis {
namespace {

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
  const CycleScatter s = EstimateCycleScatter(Cycles(std::vector<double>(12, 2.0), 11.0, 2e-5), 11.0);
  EXPECT_EQ(s.cycles, 12);
  EXPECT_NEAR(s.cycle_rel, 0.0, 1e-5);  // cycle bounds fall between samples: O(dt/T)² wobble
  EXPECT_EQ(s.CyclesForBudget(0.003), 1);
}

TEST(CycleScatter, IndependentCyclesAverageAsOneOverRootN) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(1.0, 0.1);
  std::vector<double> amps(400);
  for (double& x : amps) x = g(rng);
  const CycleScatter s = EstimateCycleScatter(Cycles(amps, 10.0, 1e-4), 10.0);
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
  const CycleScatter s = EstimateCycleScatter(Cycles(amps, 12.0, 2e-5), 12.0);
  EXPECT_LT(s.lag1_correlation, -0.85);
  EXPECT_LT(s.RelativeScatter(2), 0.5 * s.cycle_rel / std::sqrt(2.0));
  // And momentum stored over many cycles (slow drift, ρ > 0) averages out slower.
  std::vector<double> drift;
  for (int k = 0; k < 32; ++k) drift.push_back(1.0 + 0.2 * std::sin(2 * std::numbers::pi * k / 32.0));
  const CycleScatter d = EstimateCycleScatter(Cycles(drift, 12.0, 2e-5), 12.0);
  EXPECT_GT(d.lag1_correlation, 0.85);
  EXPECT_GT(d.RelativeScatter(8), 2.0 * d.cycle_rel / std::sqrt(8.0));
}

}  // namespace
}  // namespace seedsim::analysis
