// Tests of the chain runner and its synthetic test signals.
#include "circuit/chain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "circuit/data_dir.h"
#include "circuit/reading.h"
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

namespace seedsim::circuit {
namespace {

struct Drive {
  spice::Waveform s1, s2;
};

// Sensor voltages (force-proportional parts; the bench adds the bias) for a
// synthetic impulse train of the given weight plus a common inertia force.
Drive MakeDrive(double weight_n, double freq_hz, double duration_s, double inertia_n = 1.5) {
  ImpulseTrainOptions o;
  o.weight_n = weight_n;
  o.freq_hz = freq_hz;
  o.duration_s = duration_s;
  o.sample_hz = 5000.0 * freq_hz;  // a whole number of samples per period: an exactly periodic input
  spice::Waveform f = ImpulseTrainForce(o);
  Drive d{f, f};
  for (std::size_t i = 0; i < f.values.size(); ++i) {
    const double t = double(i) * f.dt_s;
    const double inertia = inertia_n * std::sin(2 * M_PI * freq_hz * t + 0.6);
    d.s1.values[i] = 0.02 * (inertia + f.values[i]);
    d.s2.values[i] = 0.02 * inertia;
  }
  return d;
}

TEST(Reading, WarmStartAgreesWithLongRunFromRest) {
  const double f = 11.0;
  const double long_cycles = 40.0;
  Drive d = MakeDrive(1.0, f, long_cycles / f);
  Chain chain;
  ReadingOptions warm;
  warm.freq_hz = f;
  ReadingResult w = MeasureReading(chain, d.s1, d.s2, warm);
  ASSERT_TRUE(w.settled);
  // From rest: one long run of 40 cycles (RC time constant 0.22 s = 2.4 cycles:
  // 40 cycles leave e^-16 of the initial error).
  chain.SetInitialConditions({});
  Chain::Result rest = chain.Run(d.s1, d.s2, long_cycles / f, 4.0 / f);
  // The long run's own cycle means wander by about 1e-4 V (simulator noise at
  // reltol 1e-4); the settle tolerance is 1e-4 V.
  EXPECT_NEAR(w.reading_v, rest.reading_v, 1.5e-4) << "warm " << w.reading_v << " rest " << rest.reading_v;
  EXPECT_LT(w.cycles_simulated, 40);
  std::fprintf(stderr, "warm: %.6f V in %d cycles (%d runs, %.3f s); rest: %.6f V (%.3f s)\n", w.reading_v,
               w.cycles_simulated, w.runs, w.wall_s, rest.reading_v, rest.wall_s);
}

TEST(Reading, RisesMonotonicallyWithWeight) {
  const double f = 11.0;
  Chain chain;
  ReadingOptions o;
  o.freq_hz = f;
  double previous = -1e9;
  for (double w : {0.0, 0.2, 0.6, 1.0, 1.4, 1.8}) {
    Drive d = MakeDrive(w, f, 8.0 / f);
    ReadingResult r = MeasureReading(chain, d.s1, d.s2, o);
    EXPECT_TRUE(r.settled);
    EXPECT_GT(r.reading_v, previous) << "weight " << w;
    previous = r.reading_v;
  }
}

// coarse_blocks = 0 means no coarse accuracy at all: the warm-up and every
// block run at the chain's own accuracy, so coarse_factor changes nothing
// (it once left the chain at coarse accuracy for every block: +1.3 mV).
TEST(Reading, NoCoarseBlocksMeansNoCoarseAccuracy) {
  const double f = 11.0;
  Drive d = MakeDrive(1.0, f, 8.0 / f);
  Chain chain;
  ReadingOptions o;
  o.freq_hz = f;
  o.coarse_blocks = 0;
  o.coarse_factor = 1.0;
  const ReadingResult fine = MeasureReading(chain, d.s1, d.s2, o);
  o.coarse_factor = 10.0;
  const ReadingResult loose = MeasureReading(chain, d.s1, d.s2, o);
  ASSERT_TRUE(fine.settled);
  ASSERT_TRUE(loose.settled);
  EXPECT_NEAR(loose.reading_v, fine.reading_v, ReadingOptions{}.settle_tol_v)
      << "coarse_factor 10: " << loose.reading_v << " V, 1: " << fine.reading_v << " V";
  std::fprintf(stderr, "coarse_blocks 0: factor 1 %.7f V (%ld points), factor 10 %.7f V (%ld points)\n", fine.reading_v,
               fine.time_points, loose.reading_v, loose.time_points);
}

}  // namespace
}  // namespace seedsim::circuit

namespace seedsim::circuit {
namespace {

// The prefixed overrides used by the Monte Carlo targets opamp.gbw and diode.is.
TEST(Chain, ModelAndSubcircuitParameterOverrides) {
  const double f = 11.0;
  Drive d = MakeDrive(1.0, f, 8.0 / f);
  ReadingOptions o;
  o.freq_hz = f;
  Chain chain;
  const double plain = MeasureReading(chain, d.s1, d.s2, o).reading_v;
  // The nominal values (models/opamp.lib gbw = 1 MHz, models/diode.lib is = 10 nA) change nothing.
  chain.SetParams({{"param:opamp gbw", 1e6}, {"model:d1n4148:is", 1e-8}, {"r.xchain.xdiff.r1", 100e3}});
  const double nominal = MeasureReading(chain, d.s1, d.s2, o).reading_v;
  EXPECT_NEAR(nominal, plain, 2e-5);
  // A hundred times the diode's leakage discharges the hold capacitor: the reading drops.
  chain.SetParams({{"param:opamp gbw", 1e6}, {"model:d1n4148:is", 1e-6}, {"r.xchain.xdiff.r1", 100e3}});
  const double leaky = MeasureReading(chain, d.s1, d.s2, o).reading_v;
  EXPECT_LT(leaky, nominal - 1e-3);
  EXPECT_THROW(chain.SetParams({{"model:d1n4148", 1.0}}), spice::SpiceError);
}

}  // namespace
}  // namespace seedsim::circuit
