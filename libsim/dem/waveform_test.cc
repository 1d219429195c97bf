// FlightPhase / FlightPhaseCycles: per-cycle figures over cycles that each
// hold one whole landing, against synthetic landings whose impulses are known.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dem/force_model.h"
#include "dem/synthetic_landings.h"

namespace seedsim::dem {
namespace {

using synthetic::kF;
using synthetic::kRate;
using synthetic::kWeight;
using synthetic::Landings;

TEST(FlightPhase, IsHalfACycleAfterTheLanding) {
  for (double landing : {0.0, 0.2, 0.65}) {
    const ForceWaveform w = Landings(8, landing, 0.0, {});
    double expect = landing + 0.5;
    expect -= std::floor(expect);
    double d = FlightPhase(w, kF) - expect;
    d -= std::round(d);
    EXPECT_LE(std::fabs(d), 1.0 / 64) << "landing at phase " << landing;
  }
}

TEST(FlightPhaseCycles, WholeLandingsCarryTheirOwnImpulseWhereAPhaseZeroCutDoesNot) {
  // Landings at phase 0 with 1 ms jitter: phase-0 cycles split them.
  const ForceWaveform w = Landings(8, 0.0, 1e-3, {});
  const FlightCycles c = FlightPhaseCycles(w, kF);
  const double per_cycle = kRate / kF;
  EXPECT_NEAR(double(c.first_sample), 0.5 * per_cycle, per_cycle / 64 + 1);
  ASSERT_EQ(c.impulse_w.size(), 7u);
  for (double j : c.impulse_w) EXPECT_NEAR(j, 1.0, 1e-3);
  EXPECT_LT(c.impulse_sd_w(), 1e-3);
  // The same record cut at phase 0: the split landings spread the impulse.
  std::vector<double> phase0;
  for (int k = 0; k < 8; ++k) phase0.push_back(std::real(Harmonic(w, kF, 0, k, 1)) / kWeight);
  double m = 0, ss = 0;
  for (double x : phase0) m += x / 8;
  for (double x : phase0) ss += (x - m) * (x - m) / 7;
  EXPECT_GT(std::sqrt(ss), 0.1);
  // Equal landings: the low-passed peaks do not scatter. The first cycle
  // starts half a cycle into the record, so the filter has settled and it counts.
  EXPECT_EQ(c.lp_first, 0u);
  EXPECT_EQ(c.lp_peak_w.size(), 7u);
  EXPECT_LT(c.lp_peak_cv(), 1e-3);
}

TEST(FlightPhaseCycles, MeasuresStoredMomentumPassedFromLandingToLanding) {
  // q_k alternating ±0.02: cycle k (landing k) carries 1 + q_{k-1} - q_k.
  std::vector<double> q;
  for (int k = 0; k < 12; ++k) q.push_back(k % 2 ? 0.02 : -0.02);
  const ForceWaveform w = Landings(10, 0.3, 0.0, q);
  const FlightCycles c = FlightPhaseCycles(w, kF);
  ASSERT_EQ(c.impulse_w.size(), 9u);
  // The first flight-phase cycle starts at phase 0.8 and holds landing 1.
  for (std::size_t i = 0; i < c.impulse_w.size(); ++i) {
    const int k = int(i) + 1;
    EXPECT_NEAR(c.impulse_w[i], 1.0 + q[std::size_t(k - 1)] - q[std::size_t(k)], 1e-3) << "cycle " << i;
  }
  EXPECT_NEAR(c.impulse_sd_w(), 0.04 * std::sqrt(9.0 / 8.0), 2e-3);  // ±0.04 alternating, n − 1 = 8
  // Larger landings, larger low-passed peaks: their scatter follows the areas.
  EXPECT_NEAR(c.lp_peak_cv(), 0.04 * std::sqrt(double(c.lp_peak_w.size()) / double(c.lp_peak_w.size() - 1)), 0.01);
}

TEST(FlightPhaseCycles, AWindowAlreadyStartingInFlightIsUsedFromItsStart) {
  // A record written from phase 0.5 (the reduced model's window_in_flight)
  // with landings at phase 0: its first sample is already in flight.
  const ForceWaveform w = Landings(8, 0.0, 0.0, {}, 0.5);
  const FlightCycles c = FlightPhaseCycles(w, kF);
  EXPECT_EQ(c.first_sample, 0u);
  EXPECT_EQ(c.impulse_w.size(), 8u);
  EXPECT_EQ(c.lp_first, 1u);  // the low-pass starts at the record: its first cycle is its settling
  EXPECT_EQ(c.lp_peak_w.size(), 7u);
  EXPECT_NEAR(c.mean_w(), 1.0, 1e-3);
}

}  // namespace
}  // namespace seedsim::dem
