// Test helper (not part of the library): the reduced model against the full
// DEM at one held-out setting, for the ctests reduced_test.cc (short, CI) and
// reduced_long_test.cc (label dem_long). Real full-DEM runs, no stand-ins.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <thread>
#include <vector>

#include "dem/force_model.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"

namespace seedsim::dem::validation {

struct Setting {
  int type;
  double f_hz, a_mm, k_g_cm2;
};

inline ForceRequest Request(const Setting& s, int cycles, uint64_t seed) {
  ForceRequest r;
  r.seed_type = s.type;
  r.freq_hz = s.f_hz;
  r.amp_m = s.a_mm * 1e-3;
  r.sma_g_cm2 = s.k_g_cm2;
  r.duration_s = cycles / s.f_hz;
  r.seed = seed;
  r.patch_m = 0.02;
  return r;  // full model: warm-up until stationary (the default)
}

// Per-cycle mean force / W over the whole written cycles.
inline std::vector<double> CycleMeans(const ForceWaveform& w, double f) {
  std::vector<double> j(w.whole_cycles);
  for (int c = 0; c < w.whole_cycles; ++c) j[c] = std::real(Harmonic(w, f, 0, c, 1)) / w.weight_n;
  return j;
}

inline double Sd(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x / v.size();
  for (double x : v) s += (x - m) * (x - m);
  return v.size() > 1 ? std::sqrt(s / (v.size() - 1)) : 0;
}

// Full DEM at `seeds` (two threads) against the reduced model (fitted
// parameters, stored momentum on, each seed) at the same setting:
//   |F1| (first harmonic over the written cycles) within f1_tol relative,
//   arg F1 within arg_tol_deg, both against the DEM seeds' mean phasor;
//   the DEM's stationary mean force within mean_tol of the weight (the
//   reduced model's is the weight up to its stored momentum);
//   the spread of the per-cycle mean force (the momentum delivered per cycle)
//   within sd_tol relative of the DEM's, pooled over the seeds;
//   the cycle-to-cycle scatter of the 40 Hz low-passed peak (what the
//   envelope detector follows; Features().lp_peak_cv, mean over the seeds)
//   within a factor lp_cv_factor of the DEM's, or both below 0.02.
// The last three count cycles from the tray's phase 0, as the version-5
// scatter terms were fitted. At Γ ≈ 3.4 that cuts through the landing, and
// the DEM's figures carry the cut (its mean over 7 phase-0 cycles at
// 13 Hz / 5 mm is 0.966 W). The same figures counted from the flight phase
// (FlightPhaseCycles: what a reading block holds; the reduced model's from a
// window_in_flight record) are printed beside them and not yet asserted:
// there the version-5 model's per-cycle spread is 0 (its jitter stays inside
// the cycle) against the DEM's 0.2-8 % of W T; see models/reduced/README.md.
inline void ExpectAgreement(const Setting& s, const std::vector<uint64_t>& seeds, int cycles, double f1_tol,
                            double arg_tol_deg, double mean_tol, double sd_tol, double lp_cv_factor = 1.5) {
  const ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  std::vector<ForceWaveform> full(seeds.size());
  {
    std::vector<std::thread> pool;
    for (int t = 0; t < 2; ++t)
      pool.emplace_back([&, t] {
        for (size_t i = t; i < seeds.size(); i += 2) full[i] = RunFullDem(Request(s, cycles, seeds[i]));
      });
    for (auto& th : pool) th.join();
  }
  std::complex<double> dem_f1 = 0, red_f1 = 0;
  double dem_mean = 0, red_mean = 0, dem_cv = 0, red_cv = 0;
  std::vector<double> dem_cyc, red_cyc;
  const double gamma = Gamma(s.f_hz, s.a_mm * 1e-3);
  std::printf("type %d f %.2f Hz A %.2f mm kappa %.2f g/cm2 (Gamma %.3f):\n", s.type, s.f_hz, s.a_mm, s.k_g_cm2, gamma);
  for (size_t i = 0; i < seeds.size(); ++i) {
    ForceRequest r = Request(s, cycles, seeds[i]);
    r.stored_momentum = true;
    const ForceWaveform red = RunReducedModel(r, p);
    r.window_in_flight = true;
    const ForceWaveform red_in_flight = RunReducedModel(r, p);
    EXPECT_TRUE(red.in_validated_range) << red.range_note;
    EXPECT_EQ(red.seed_count, full[i].seed_count);
    const std::complex<double> a = Harmonic(full[i], s.f_hz, 1, 0, full[i].whole_cycles) / full[i].weight_n;
    const std::complex<double> b = Harmonic(red, s.f_hz, 1, 0, red.whole_cycles) / red.weight_n;
    std::printf("  seed %3d  DEM (warm-up %2d%s) |F1|/W %.4f arg %7.2f deg mean/W %.4f | reduced |F1|/W %.4f arg %7.2f deg mean/W %.4f\n",
                static_cast<int>(seeds[i]), full[i].warmup_cycles, full[i].warmup_stationary ? "" : " cap", std::abs(a),
                std::arg(a) * 180 / kPi, full[i].mean_force_n / full[i].weight_n, std::abs(b), std::arg(b) * 180 / kPi,
                red.mean_force_n / red.weight_n);
    const FlightCycles dc = FlightPhaseCycles(full[i], s.f_hz), rc = FlightPhaseCycles(red_in_flight, s.f_hz);
    std::printf("            flight-phase cycles: DEM %zu (from sample %zu) mean/W %.4f sd %.4f lp cv %.4f | reduced %zu mean/W %.4f sd %.4f lp cv %.4f\n",
                dc.impulse_w.size(), dc.first_sample, dc.mean_w(), dc.impulse_sd_w(), dc.lp_peak_cv(), rc.impulse_w.size(),
                rc.mean_w(), rc.impulse_sd_w(), rc.lp_peak_cv());
    dem_f1 += a / double(seeds.size());
    red_f1 += b / double(seeds.size());
    dem_mean += full[i].mean_force_n / full[i].weight_n / seeds.size();
    red_mean += red.mean_force_n / red.weight_n / seeds.size();
    dem_cv += Features(full[i], s.f_hz, 1).lp_peak_cv / seeds.size();
    red_cv += Features(red, s.f_hz, 1).lp_peak_cv / seeds.size();
    for (double x : CycleMeans(full[i], s.f_hz)) dem_cyc.push_back(x);
    for (double x : CycleMeans(red, s.f_hz)) red_cyc.push_back(x);
  }
  double darg = (std::arg(red_f1) - std::arg(dem_f1)) * 180 / kPi;
  darg -= 360 * std::round(darg / 360);
  const double sd_dem = Sd(dem_cyc), sd_red = Sd(red_cyc);
  std::printf("  mean of seeds: DEM |F1|/W %.4f arg %.2f deg mean/W %.4f cycle sd %.4f | reduced |F1|/W %.4f (%+.2f %%) arg %.2f deg (%+.2f deg) "
              "mean/W %.4f cycle sd %.4f\n",
              std::abs(dem_f1), std::arg(dem_f1) * 180 / kPi, dem_mean, sd_dem, std::abs(red_f1),
              100 * (std::abs(red_f1) / std::abs(dem_f1) - 1), std::arg(red_f1) * 180 / kPi, darg, red_mean, sd_red);
  std::printf("  low-passed peak cycle-to-cycle scatter: DEM %.4f reduced %.4f\n", dem_cv, red_cv);
  if (dem_cv > 0.02 || red_cv > 0.02) {
    EXPECT_LE(red_cv, lp_cv_factor * dem_cv) << "scatter of the low-passed peak";
    EXPECT_GE(red_cv, dem_cv / lp_cv_factor) << "scatter of the low-passed peak";
  }
  EXPECT_NEAR(std::abs(red_f1) / std::abs(dem_f1), 1.0, f1_tol) << "|F1|";
  EXPECT_LE(std::fabs(darg), arg_tol_deg) << "arg F1";
  EXPECT_NEAR(dem_mean, 1.0, mean_tol) << "full-DEM mean force after the stationary warm-up";
  EXPECT_NEAR(red_mean, 1.0, mean_tol) << "reduced-model mean force";
  if (sd_dem > 0.02) {
    EXPECT_NEAR(sd_red / sd_dem, 1.0, sd_tol) << "spread of the per-cycle mean force";
  } else {
    EXPECT_LT(sd_red, 0.02 + sd_tol * sd_dem) << "spread of the per-cycle mean force";
  }
}

}  // namespace seedsim::dem::validation
