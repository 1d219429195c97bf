// Whole-bed physics of the full DEM: static and vibrated momentum balance,
// energy conservation in the elastic frictionless limit, reproducibility.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "dem/clump.h"
#include "dem/dem_world.h"
#include "dem/force_model.h"
#include "dem/rng.h"

namespace seedsim::dem {
namespace {

TEST(Bed, StaticBedCarriesItsWeight) {
  ForceRequest r;
  r.seed_type = 1;
  r.sma_g_cm2 = 1.0;
  r.patch_m = 0.012;
  r.amp_m = 0;          // still tray
  r.freq_hz = 50;       // only sets the averaging window: 1 "cycle" of 20 ms
  r.duration_s = 0.02;
  r.warmup_cycles = 1;
  r.seed = 11;
  const ForceWaveform w = RunFullDem(r);
  ASSERT_GE(w.seed_count, 40);
  std::printf("static bed: %d seeds, mean/weight = %.5f, bed height %.1f mm\n", w.seed_count,
              w.mean_force_n / w.weight_n, w.bed_height_m * 1e3);
  EXPECT_NEAR(w.mean_force_n / w.weight_n, 1.0, 0.005);
}

TEST(Bed, VibratedBedMeanForceEqualsWeight) {
  ForceRequest r;
  r.seed_type = 1;
  r.freq_hz = 11;
  r.amp_m = 0.004;
  r.sma_g_cm2 = 1.0;
  r.patch_m = 0.012;
  r.duration_s = 4 / 11.0;
  r.warmup_cycles = 2;
  r.seed = 5;
  const ForceWaveform w = RunFullDem(r);
  ASSERT_EQ(w.whole_cycles, 4);
  double peak = 0, mn = 1e9;
  for (double f : w.force_n) {
    peak = std::max(peak, f);
    mn = std::min(mn, f);
  }
  std::printf("vibrated bed (11 Hz, 4 mm): mean/W = %.4f, peak/W = %.1f, min/W = %.3f\n",
              w.mean_force_n / w.weight_n, peak / w.weight_n, mn / w.weight_n);
  EXPECT_NEAR(w.mean_force_n / w.weight_n, 1.0, 0.02);
  // Γ = 1.95: the bed takes off, so the force drops to ~0 and impacts exceed the weight by far.
  EXPECT_LT(mn / w.weight_n, 0.1);
  EXPECT_GT(peak / w.weight_n, 10);
}

// Elastic (e = 1), frictionless bodies bouncing on a still tray under gravity.
double EnergyDrift(int spheres_per_seed, double seconds, double* worst_overlap, long* samples) {
  *samples = 0;
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = 0.016;
  cfg.seed_seed = MakePairLaw(SeedMaterial(), SeedMaterial(), 0.0, 1.0);
  cfg.seed_tray = MakePairLaw(SeedMaterial(), TrayMaterial(), 0.0, 1.0);
  cfg.dt_fraction = 0.1;
  World w(cfg);
  const ClumpTemplate t = MakeClump(SeedType(2), spheres_per_seed);
  Rng rng(42);
  // A loose lattice 2 × 2 × 3 with random orientation and velocities.
  for (int k = 0; k < 12; ++k) {
    const double p[3] = {0.004 + 0.008 * (k % 2), 0.004 + 0.008 * ((k / 2) % 2), 0.004 + 0.0065 * (k / 4)};
    double q[4];
    rng.Quaternion(q);
    const double v[3] = {0.2 * (rng.Uniform() - 0.5), 0.2 * (rng.Uniform() - 0.5), -0.3 * rng.Uniform()};
    const double om[3] = {50 * (rng.Uniform() - 0.5), 50 * (rng.Uniform() - 0.5), 50 * (rng.Uniform() - 0.5)};
    w.AddBody(t, p, q, v, om);
  }
  w.dt();  // fixes the step and builds the contact list
  auto energy = [&] { return w.KineticEnergy(true) + w.GravityEnergy() + w.ElasticEnergy(); };
  const double e0 = w.KineticEnergy(false) + w.GravityEnergy() + w.ElasticEnergy();  // initial v is a full-step value
  const long n = static_cast<long>(seconds / w.dt());
  double worst = 0;
  *worst_overlap = 0;
  for (long k = 0; k < n; ++k) {
    w.Step();
    *worst_overlap = std::max(*worst_overlap, w.MaxOverlapRatio());
    // Leapfrog velocities live at half steps; in a contact-free instant the
    // full-step velocity is exactly v(n+½) − g dt/2, so compare energies there.
    if (w.ElasticEnergy() == 0) {
      worst = std::max(worst, std::fabs(energy() - e0) / e0);
      ++*samples;
    }
  }
  return worst;
}

TEST(Bed, ElasticFrictionlessEnergyConserved) {
  // Stated tolerances (relative to the total energy, tray at z = 0, over 0.15 s
  // with thousands of contacts): 2e-4 for single spheres, 5e-4 for 5-sphere
  // clumps (explicit Euler equations for the rotation of the anisotropic clumps).
  double ov = 0;
  long n = 0;
  const double d1 = EnergyDrift(1, 0.15, &ov, &n);
  std::printf("energy drift, spheres: %.2e (max overlap/r %.3f, %ld contact-free samples)\n", d1, ov, n);
  EXPECT_GT(n, 100);
  EXPECT_LT(d1, 2e-4);
  const double d5 = EnergyDrift(5, 0.15, &ov, &n);
  std::printf("energy drift, 5-sphere clumps: %.2e (max overlap/r %.3f, %ld contact-free samples)\n", d5, ov, n);
  EXPECT_GT(n, 100);
  EXPECT_LT(d5, 5e-4);
}

ForceRequest SmallVibrated(uint64_t seed, int threads) {
  ForceRequest r;
  r.seed_type = 2;
  r.freq_hz = 11;
  r.amp_m = 0.003;
  r.sma_g_cm2 = 0.5;
  r.patch_m = 0.012;
  r.duration_s = 1 / 11.0;
  r.warmup_cycles = 0;
  r.seed = seed;
  r.threads = threads;
  return r;
}

TEST(Bed, SameSeedSameNumbers) {
  const ForceWaveform a = RunFullDem(SmallVibrated(3, 1));
  // The same run reporting progress: same numbers, and both phases reported
  // in simulated time up to their end.
  std::vector<progress::Update> updates;
  const ForceWaveform b = RunFullDem(SmallVibrated(3, 1), [&](const progress::Update& u) { updates.push_back(u); });
  ASSERT_GE(updates.size(), 4u);
  EXPECT_EQ(updates.front().task, "DEM settling");
  EXPECT_EQ(updates.back().task, "DEM vibration");
  EXPECT_TRUE(updates.back().finished);
  EXPECT_NEAR(updates.back().done, updates.back().total, 1e-9);
  EXPECT_NEAR(updates.back().total, (1 / 11.0) * 1e3, 0.1);  // no warm-up: the written window, ms
  const ForceWaveform d = RunFullDem(SmallVibrated(4, 1));
  ASSERT_EQ(a.force_n.size(), b.force_n.size());
  size_t diff_ab = 0, diff_ad = 0, loaded = 0;
  for (size_t k = 0; k < a.force_n.size(); ++k) {
    diff_ab += a.force_n[k] != b.force_n[k];
    if (k < d.force_n.size() && (a.force_n[k] != 0 || d.force_n[k] != 0)) {
      ++loaded;  // samples with the bed on the tray in either run (in flight both are exactly 0)
      diff_ad += a.force_n[k] != d.force_n[k];
    }
  }
  EXPECT_EQ(diff_ab, 0u);
  ASSERT_GT(loaded, 100u);
  EXPECT_GT(diff_ad, loaded * 9 / 10) << "a different seed should give a different bed";
}

// A dense, vibrated clump bed stepped with 1 and with 2 threads: every body's
// state and every step's tray force must be bit-identical.
TEST(Bed, OneAndTwoThreadsBitIdentical) {
  auto run = [](int threads, std::vector<double>* forces, std::vector<double>* state) {
    WorldConfig cfg;
    cfg.patch_x = cfg.patch_y = 0.016;
    cfg.threads = threads;
    World w(cfg);
    const ClumpTemplate t = MakeClump(SeedType(1), 5);
    Rng rng(9);
    for (int k = 0; k < 32; ++k) {  // 2 × 4 × 4 lattice of nearly flat-lying clumps, small random yaw
      const double p[3] = {0.004 + 0.008 * (k % 2), 0.002 + 0.004 * ((k / 2) % 4), 0.0015 + 0.003 * (k / 8)};
      const double yaw = 0.3 * (rng.Uniform() - 0.5);
      const double q[4] = {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
      const double v[3] = {0.1 * (rng.Uniform() - 0.5), 0.1 * (rng.Uniform() - 0.5), -0.1};
      const double om[3] = {20 * (rng.Uniform() - 0.5), 20 * (rng.Uniform() - 0.5), 20 * (rng.Uniform() - 0.5)};
      w.AddBody(t, p, q, v, om);
    }
    FloorMotion fm;
    fm.amplitude = 0.004;
    fm.freq = 13;
    w.SetFloorMotion(fm);
    for (int s = 0; s < 20000; ++s) {
      w.Step();
      forces->push_back(w.last_floor_force());
    }
    for (int b = 0; b < w.body_count(); ++b) {
      double x[3], v[3], o[3], q[4];
      w.BodyPosition(b, x);
      w.BodyVelocity(b, v);
      w.BodyOmega(b, o);
      w.BodyQuaternion(b, q);
      state->insert(state->end(), {x[0], x[1], x[2], v[0], v[1], v[2], o[0], o[1], o[2], q[0], q[1], q[2], q[3]});
    }
    return w.rebuilds();
  };
  std::vector<double> f1, f2, s1, s2;
  const long r1 = run(1, &f1, &s1), r2 = run(2, &f2, &s2);
  EXPECT_EQ(r1, r2);
  EXPECT_EQ(f1, f2);
  EXPECT_EQ(s1, s2);
  // The scene is not trivial: many contacts, the bed moved.
  double fmax = 0;
  for (double f : f1) fmax = std::max(fmax, f);
  EXPECT_GT(fmax, 32 * MakeClump(SeedType(1), 5).mass * 9.81);
  EXPECT_GT(r1, 1);
}

// The sphere fast path (no quaternion / Euler integration for single centred
// spheres) integrates the same equations as the rigid-body path, with
// different rounding: a vibrated, spinning sphere bed stepped both ways must
// agree to rounding growth (chaotic, so over a short stretch of 3,000 steps,
// a few hundred contacts).
TEST(Bed, SphereFastPathFollowsTheRigidBodyPath) {
  auto run = [](bool fast, std::vector<double>* forces, std::vector<double>* state) {
    WorldConfig cfg;
    cfg.patch_x = cfg.patch_y = 0.016;
    cfg.sphere_fast_path = fast;
    World w(cfg);
    const ClumpTemplate t = MakeClump(SeedType(1), 1);
    Rng rng(21);
    for (int k = 0; k < 27; ++k) {  // 3 × 3 × 3 lattice, slightly jittered, spinning, falling
      const double p[3] = {0.0027 + 0.0053 * (k % 3) + 2e-4 * rng.Uniform(),
                           0.0027 + 0.0053 * ((k / 3) % 3) + 2e-4 * rng.Uniform(), 0.00186 + 0.0038 * (k / 9)};
      double q[4];
      rng.Quaternion(q);
      const double v[3] = {0.1 * (rng.Uniform() - 0.5), 0.1 * (rng.Uniform() - 0.5), -0.2};
      const double om[3] = {40 * (rng.Uniform() - 0.5), 40 * (rng.Uniform() - 0.5), 40 * (rng.Uniform() - 0.5)};
      w.AddBody(t, p, q, v, om);
    }
    FloorMotion fm;
    fm.amplitude = 0.004;
    fm.freq = 13;
    w.SetFloorMotion(fm);
    for (int s = 0; s < 3000; ++s) {
      w.Step();
      forces->push_back(w.last_floor_force());
    }
    for (int b = 0; b < w.body_count(); ++b) {
      double x[3], v[3], o[3];
      w.BodyPosition(b, x);
      w.BodyVelocity(b, v);
      w.BodyOmega(b, o);
      state->insert(state->end(), {x[0], x[1], x[2], v[0], v[1], v[2], o[0], o[1], o[2]});
    }
  };
  std::vector<double> f1, f2, s1, s2;
  run(true, &f1, &s1);
  run(false, &f2, &s2);
  ASSERT_EQ(f1.size(), f2.size());
  double fmax = 0, fdiff = 0;
  for (size_t k = 0; k < f1.size(); ++k) {
    fmax = std::max(fmax, std::fabs(f2[k]));
    fdiff = std::max(fdiff, std::fabs(f1[k] - f2[k]));
  }
  // Scales: position 16 mm, speed 1 m/s, spin 100 rad/s.
  double sdiff = 0;
  for (size_t k = 0; k < s1.size(); ++k) {
    const int c = static_cast<int>(k % 9);
    const double scale = c < 3 ? 0.016 : c < 6 ? 1.0 : 100.0;
    sdiff = std::max(sdiff, std::fabs(s1[k] - s2[k]) / scale);
  }
  // The figures, as test properties (ctest's XML), not printed.
  char figures[2][32];
  std::snprintf(figures[0], sizeof figures[0], "%.2e", fdiff / fmax);
  std::snprintf(figures[1], sizeof figures[1], "%.2e", sdiff);
  RecordProperty("force_difference_of_peak", figures[0]);
  RecordProperty("state_difference", figures[1]);
  EXPECT_GT(fmax, 27 * MakeClump(SeedType(1), 1).mass * 9.81);  // the bed landed
  EXPECT_LT(fdiff / fmax, 1e-9);
  EXPECT_LT(sdiff, 1e-9);
}

TEST(Bed, ASmallPatchUnderAThickBedAtHighGammaGetsANote) {
  // models/reduced/README.md, "Thick beds at high Γ": 20 and 40 mm patches
  // skip landings there (κ >= 1.55 g/cm², Γ >= 2.85); 60 mm ones do not.
  ForceRequest r;
  r.seed_type = 1;
  r.freq_hz = 13;
  r.amp_m = 5e-3;  // Γ 3.40
  r.sma_g_cm2 = 1.8;
  r.patch_m = 0.02;
  const std::string note = SmallPatchNote(r);
  EXPECT_NE(note.find("20 mm periodic patch"), std::string::npos) << note;
  EXPECT_NE(note.find("60 mm"), std::string::npos) << note;
  r.patch_m = 0.04;
  EXPECT_NE(SmallPatchNote(r).find("40 mm"), std::string::npos);
  r.patch_m = 0.06;
  EXPECT_EQ(SmallPatchNote(r), "");
  r.patch_m = 0.02;
  r.sma_g_cm2 = 1.4;  // reads within 1.5 % on 20 mm
  EXPECT_EQ(SmallPatchNote(r), "");
  r.sma_g_cm2 = 1.6;
  r.amp_m = 4e-3;  // Γ 2.72: within 1.1 % on 20 mm
  EXPECT_EQ(SmallPatchNote(r), "");
  r.freq_hz = 12;
  r.amp_m = 5e-3;  // Γ 2.90
  EXPECT_NE(SmallPatchNote(r), "");
  // RunFullDem sets it on its result (a short run on a 12 mm patch).
  r.patch_m = 0.012;
  r.duration_s = 1.0 / 12;
  r.warmup_cycles = 1;
  const ForceWaveform w = RunFullDem(r);
  EXPECT_FALSE(w.in_validated_range);
  EXPECT_EQ(w.range_note, SmallPatchNote(r));
  r.amp_m = 3e-3;  // Γ 1.74
  EXPECT_TRUE(RunFullDem(r).in_validated_range);
}

}  // namespace
}  // namespace seedsim::dem
