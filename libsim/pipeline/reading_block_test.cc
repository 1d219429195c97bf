// ReadingBlock: the block starts in the flight phase, holds whole landings
// only, and keeps the tray's phase for the sensors.
#include "pipeline/reading_block.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/synthetic_landings.h"

namespace seedsim::pipeline {
namespace {

using dem::synthetic::kF;
using dem::synthetic::kRate;
using dem::synthetic::kWeight;

// Landings of impulse W T each at the tray's phase `landing_phase`
// (dem/synthetic_landings.h).
dem::ForceWaveform Landings(int cycles, double landing_phase, double jitter_s, double start_phase = 0.0) {
  return dem::synthetic::Landings(cycles, landing_phase, jitter_s, {}, start_phase);
}

TEST(ReadingBlock, StartsHalfACycleAfterTheLandingAndHoldsWholeLandings) {
  const dem::ForceWaveform record = Landings(9, 0.0, 1e-3);
  const ReadingBlockResult b = ReadingBlock(record, kF, 8);
  const double per_cycle = kRate / kF;  // 1600 samples
  ASSERT_EQ(b.force.force_n.size(), std::size_t(8 * per_cycle));
  // Half a cycle after the landing, within the fold's bin (1/64 cycle).
  EXPECT_NEAR(double(b.first_sample), 0.5 * per_cycle, per_cycle / 64 + 1);
  // No landing straddles the block's ends: the force there is zero.
  EXPECT_EQ(b.force.force_n.front(), 0.0);
  EXPECT_EQ(b.force.force_n.back(), 0.0);
  // Eight whole landings of W T each: the block carries exactly the weight.
  EXPECT_NEAR(b.force.mean_force_n / kWeight, 1.0, 1e-3);  // triangles sampled at 80 points
  // A cut at phase 0 carries two part landings whose shifts do not cancel.
  double phase0 = 0.0;
  for (std::size_t i = 0; i < b.force.force_n.size(); ++i) phase0 += record.force_n[i];
  phase0 /= double(b.force.force_n.size());
  EXPECT_GT(std::fabs(phase0 / kWeight - 1.0), 0.01);
  // The block's own time starts at half a sample; start_s carries the tray's phase.
  EXPECT_NEAR(b.force.t_s.front(), 0.5 / kRate, 1e-15);
  EXPECT_NEAR(b.start_s + b.force.t_s.front(), record.t_s[b.first_sample], 1e-12);
  EXPECT_EQ(b.force.floor_z_m.front(), record.floor_z_m[b.first_sample]);
  EXPECT_EQ(b.force.whole_cycles, 8);
}

TEST(ReadingBlock, ARecordWithoutASpareCycleIsUsedFromItsStart) {
  const dem::ForceWaveform record = Landings(8, 0.0, 0.0);
  const ReadingBlockResult b = ReadingBlock(record, kF, 8);
  EXPECT_EQ(b.first_sample, 0u);
  EXPECT_NEAR(b.start_s, 0.0, 1e-15);
  EXPECT_EQ(b.force.force_n, record.force_n);
}

TEST(ReadingBlock, ARecordThatStartsInFlightIsUsedFromItsStart) {
  // Already at the flight phase (within 2 % of a cycle): no cut.
  const dem::ForceWaveform record = Landings(9, 0.0, 0.0, 0.5);
  const ReadingBlockResult b = ReadingBlock(record, kF, 8);
  EXPECT_EQ(b.first_sample, 0u);
  EXPECT_NEAR(b.start_s, 0.5 / kF, 1e-12);
  EXPECT_EQ(b.force.force_n.front(), 0.0);
}

TEST(ReadingBlock, ABedThatDoesNotLandEveryCycleIsReadFromTheRecordsStart) {
  // One landing in cycle 0 only (a flight of several cycles, Γ far above the
  // calibrated range): a cut after it would leave the block empty.
  dem::ForceWaveform record = Landings(9, 0.3, 0.0);
  const double period = 1.0 / kF;
  for (std::size_t i = 0; i < record.force_n.size(); ++i)
    if (record.t_s[i] > period) record.force_n[i] = 0.0;
  const ReadingBlockResult b = ReadingBlock(record, kF, 8);
  EXPECT_EQ(b.first_sample, 0u);
  EXPECT_GT(b.force.mean_force_n, 0.0);
}

TEST(ReadingBlock, BelowTheFlightOnsetStartsOppositeTheForceMaximum) {
  // Γ < 1: the contact force W (1 − Γ sin ωt) peaks at phase 3/4; the block
  // starts at phase 1/4.
  dem::ForceWaveform w;
  w.sample_hz = kRate;
  w.weight_n = kWeight;
  for (int i = 0; i < int(9 * kRate / kF); ++i) {
    const double t = (i + 0.5) / kRate;
    w.t_s.push_back(t);
    w.force_n.push_back(kWeight * (1.0 - 0.9 * std::sin(2 * std::numbers::pi * kF * t)));
  }
  const ReadingBlockResult b = ReadingBlock(w, kF, 8);
  EXPECT_NEAR(double(b.first_sample) * kF / kRate, 0.25, 1.0 / 64);
}

}  // namespace
}  // namespace seedsim::pipeline
