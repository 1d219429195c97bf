// Full-DEM warm-up: the fixed number of cycles (kept for scenes that set it)
// and the warm-up until the bed is stationary, checked against one unwarmed run
// of the same bed (same insertion seed, so the same trajectory).
#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <unistd.h>

#include "dem/force_cache.h"
#include "dem/force_model.h"

namespace seedsim::dem {
namespace {

// 12.5 Hz at 20 kHz: 1600 samples per cycle, so cycle boundaries are sample
// boundaries and a warmed window is exactly a tail of the unwarmed one.
constexpr double kF = 12.5;
constexpr int kSamplesPerCycle = 1600;

ForceRequest Req(int warmup, double cycles) {
  ForceRequest r;
  r.seed_type = 2;
  r.freq_hz = kF;
  r.amp_m = 4.0e-3;  // Γ = 2.51: delayed landings
  r.sma_g_cm2 = 0.2;
  r.patch_m = 0.02;
  r.duration_s = cycles / kF;
  r.seed = 7;
  r.warmup_cycles = warmup;
  return r;
}

// The same stationarity test as RunFullDem's (force_model.h), on reported figures.
bool Stationary(const ForceRequest& r, const ForceWaveform& w) {
  const auto& z = w.warmup_com_m;
  const auto& j = w.warmup_impulse_rel;
  const size_t k = z.size();
  if (k < 4) return false;
  const double za = 0.5 * (z[k - 4] + z[k - 3]), zb = 0.5 * (z[k - 2] + z[k - 1]);
  const double ja = 0.5 * (j[k - 4] + j[k - 3]), jb = 0.5 * (j[k - 2] + j[k - 1]);
  return std::fabs(zb - za) <= r.warmup_com_tol_rel * std::fabs(zb) + 0.05e-3 &&
         std::fabs(jb - ja) <= r.warmup_impulse_tol_rel && std::fabs(0.5 * (ja + jb) - 1) <= 2 * r.warmup_impulse_tol_rel;
}

void ExpectTail(const ForceWaveform& w, const ForceWaveform& ref, int cycles, const char* what) {
  const size_t off = static_cast<size_t>(cycles) * kSamplesPerCycle;
  ASSERT_LE(off + w.force_n.size(), ref.force_n.size()) << what;
  double worst = 0;
  for (size_t i = 0; i < w.force_n.size(); ++i)
    worst = std::max(worst, std::fabs(w.force_n[i] - ref.force_n[off + i]) / w.weight_n);
  EXPECT_LT(worst, 1e-9) << what << ": written window differs from the unwarmed run's cycles " << cycles << "+";
  for (size_t i = 0; i < w.floor_z_m.size(); i += 97)
    EXPECT_NEAR(w.floor_z_m[i], ref.floor_z_m[off + i], 1e-12) << what;
}

TEST(Warmup, FixedAndStationaryWarmUpsAreTailsOfOneUnwarmedRun) {
  // One unwarmed run long enough for the cap (12) plus the 3 written cycles.
  const ForceRequest r0 = Req(0, 15), r2 = Req(2, 3), ra = Req(kWarmupUntilStationary, 3);
  ForceWaveform w0, w2, wa;
  {
    std::thread t([&] { w0 = RunFullDem(r0); });
    w2 = RunFullDem(r2);
    wa = RunFullDem(ra);
    t.join();
  }
  // Fixed: exactly the cycles asked for, nothing checked.
  EXPECT_EQ(w0.warmup_cycles, 0);
  EXPECT_EQ(w2.warmup_cycles, 2);
  EXPECT_TRUE(w2.warmup_stationary);
  EXPECT_EQ(w2.warmup_com_m.size(), 2u);
  ExpectTail(w2, w0, 2, "fixed warm-up of 2 cycles");
  // Stationary: at least 4 cycles, at most the cap; the per-cycle figures are
  // reported; the criterion holds at the cycle it stopped and at no earlier one.
  std::printf("stationary warm-up: %d cycles (%s)\n  z (mm):", wa.warmup_cycles,
              wa.warmup_stationary ? "criterion met" : "cap");
  for (double z : wa.warmup_com_m) std::printf(" %.3f", z * 1e3);
  std::printf("\n  j     :");
  for (double j : wa.warmup_impulse_rel) std::printf(" %.3f", j);
  std::printf("\n");
  EXPECT_GE(wa.warmup_cycles, 4);
  EXPECT_LE(wa.warmup_cycles, ra.warmup_max_cycles);
  ASSERT_EQ(wa.warmup_com_m.size(), static_cast<size_t>(wa.warmup_cycles));
  ASSERT_EQ(wa.warmup_impulse_rel.size(), static_cast<size_t>(wa.warmup_cycles));
  EXPECT_EQ(wa.warmup_stationary, Stationary(ra, wa));
  for (int k = 4; k < wa.warmup_cycles; ++k) {
    ForceWaveform head = wa;
    head.warmup_com_m.resize(k);
    head.warmup_impulse_rel.resize(k);
    EXPECT_FALSE(Stationary(ra, head)) << "criterion already met after " << k << " cycles";
  }
  ExpectTail(wa, w0, wa.warmup_cycles, "stationary warm-up");
  // The bed starts at rest on the tray: its centre of mass rises in flight and
  // the first cycle's impulse differs from the stationary ones; every per-cycle
  // impulse is a physical, positive fraction of weight × period.
  for (double j : wa.warmup_impulse_rel) {
    EXPECT_GE(j, 0.0);
    EXPECT_LT(j, 3.0);
  }
  for (double z : wa.warmup_com_m) EXPECT_GT(z, 0.5e-3);
}

TEST(Warmup, StopsAtTheCapAndSaysSo) {
  ForceRequest r = Req(kWarmupUntilStationary, 1);
  r.warmup_max_cycles = 4;
  r.warmup_com_tol_rel = 1e-9;  // cannot be met by a vibrated bed
  const ForceWaveform w = RunFullDem(r);
  EXPECT_EQ(w.warmup_cycles, 4);
  EXPECT_FALSE(w.warmup_stationary);
  // Bad criteria are refused.
  r.warmup_max_cycles = 3;
  EXPECT_THROW(RunFullDem(r), std::invalid_argument);
  r.warmup_max_cycles = 8;
  r.warmup_impulse_tol_rel = 0;
  EXPECT_THROW(RunFullDem(r), std::invalid_argument);
  r.warmup_cycles = -2;
  EXPECT_THROW(RunFullDem(r), std::invalid_argument);
}

TEST(Warmup, TheCacheKeepsTheWarmUpFiguresAndTellsTheModesApart) {
  const ForceRequest ra = Req(kWarmupUntilStationary, 1), r2 = Req(2, 1);
  EXPECT_NE(ForceCache::KeyFor(ra, "full", "x"), ForceCache::KeyFor(r2, "full", "x"));
  ForceRequest rb = ra;
  rb.warmup_max_cycles = 20;
  EXPECT_NE(ForceCache::KeyFor(ra, "full", "x"), ForceCache::KeyFor(rb, "full", "x"));
  rb = ra;
  rb.warmup_com_tol_rel = 0.01;
  EXPECT_NE(ForceCache::KeyFor(ra, "full", "x"), ForceCache::KeyFor(rb, "full", "x"));
  const std::string dir =
      (seedsim::testutil::PrivateTemp() / "warmup").string();
  ForceCache c(dir);
  ForceWaveform w;
  w.model = "full";
  w.sample_hz = 20000;
  w.force_n = w.t_s = w.floor_z_m = {1, 2, 3};
  w.warmup_cycles = 7;
  w.warmup_stationary = false;
  w.warmup_com_m = {1e-3, 2e-3};
  w.warmup_impulse_rel = {0.9, 1.1};
  c.Store("k", w);
  const auto back = c.Load("k");
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->warmup_cycles, 7);
  EXPECT_FALSE(back->warmup_stationary);
  EXPECT_EQ(back->warmup_com_m, w.warmup_com_m);
  EXPECT_EQ(back->warmup_impulse_rel, w.warmup_impulse_rel);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace seedsim::dem
