// Tests of the chain runner and its synthetic test signals.
#include "circuit/chain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "circuit/data_dir.h"
#include "circuit/test_signals.h"

namespace seedsim::circuit {
namespace {

double SampleMean(const spice::Waveform& w, double t0, double t1) {
  double sum = 0.0;
  std::size_t i0 = std::size_t(std::llround((t0 - w.t0_s) / w.dt_s));
  std::size_t i1 = std::size_t(std::llround((t1 - w.t0_s) / w.dt_s));
  for (std::size_t i = i0; i < i1; ++i) sum += 0.5 * (w.values[i] + w.values[i + 1]) * w.dt_s;
  return sum / (t1 - t0);
}

TEST(TestSignals, ImpulseTrainMeanEqualsWeight) {
  for (double f : {9.0, 11.0, 13.0}) {
    ImpulseTrainOptions o;
    o.freq_hz = f;
    o.weight_n = 0.75;
    o.duration_s = 2.0;
    o.sample_hz = 200'000.0;
    o.scatter_rel = 0.2;
    spice::Waveform w = ImpulseTrainForce(o);
    const double period = 1.0 / f;
    // Whole pairs of cycles: the scatter cancels exactly.
    const double mean = SampleMean(w, 0.0, 2.0 * period * std::floor(o.duration_s / (2 * period)));
    EXPECT_NEAR(mean, o.weight_n, 2e-4 * o.weight_n) << "f=" << f;
  }
}

TEST(TestSignals, ImpulseTrainHasNarrowPeaks) {
  ImpulseTrainOptions o;
  o.weight_n = 1.0;
  spice::Waveform w = ImpulseTrainForce(o);
  double peak = 0.0;
  for (double v : w.values) peak = std::max(peak, v);
  // peak of a half-sine carrying 0.8 W per cycle over 0.5 ms at 11 Hz
  const double expected = 0.8 / 11.0 * M_PI / (2 * 0.5e-3) + 0.2 * 2.0;
  EXPECT_GT(peak, 0.9 * (expected - 0.4));
  EXPECT_LT(peak, expected);
}

}  // namespace
}  // namespace seedsim::circuit
