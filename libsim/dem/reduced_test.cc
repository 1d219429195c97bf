// Reduced-order model: exact momentum balance, range reporting, the Γ < 1
// limit, and agreement with the full DEM on held-out (f, A, κ) points.
#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "circuit/data_dir.h"
#include "dem/force_model.h"
#include "dem/reduced_model.h"
#include "dem/reduced_validation.h"

namespace seedsim::dem {
namespace {

ForceRequest Req(int type, double f, double a_mm, double k, double cycles, uint64_t seed = 1) {
  ForceRequest r;
  r.seed_type = type;
  r.freq_hz = f;
  r.amp_m = a_mm * 1e-3;
  r.sma_g_cm2 = k;
  r.duration_s = cycles / f;
  r.seed = seed;
  r.patch_m = 0.02;
  return r;
}

// calibration/default.toml's grid: both seed types × f × A × κ (Hz, mm, g/cm²).
template <class F>
void ForEachCalibrationGridPoint(F visit) {
  for (int type : {1, 2})
    for (double f : {9.0, 9.5, 10.0, 11.0, 12.0, 13.0})
      for (double a : {3.0, 3.5, 4.0, 5.0})
        for (double k : {0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8}) visit(type, f, a, k);
}

std::string TransferParamsPath() { return circuit::DataPath("models/reduced/params_transfer.json"); }

TEST(Reduced, AWindowInFlightStartsHalfACycleAfterALandingAndBalancesEveryCycle) {
  // 13 Hz / 5 mm (Γ 3.4): landings near the tray's phase 0, as fitted.
  ReducedShape s;
  s.delay_s = -6e-3;
  s.width_s = 6e-3;
  ForceRequest r = Req(1, 13.0, 5.0, 1.0, 9);
  r.sample_hz = 26000;  // 2000 samples per cycle
  r.window_in_flight = true;
  const ForceWaveform w = RunReducedShape(r, s);
  const double period = 1.0 / 13.0, omega = 2 * kPi * 13.0;
  const double start_phase = w.t_s.front() / period;
  EXPECT_GT(start_phase, 0.05);
  EXPECT_LT(start_phase, 0.95);
  // The tray's position still follows z = A sin(ω t_s).
  for (std::size_t i : {std::size_t(0), w.t_s.size() / 2, w.t_s.size() - 1})
    EXPECT_NEAR(w.floor_z_m[i], 5e-3 * std::sin(omega * w.t_s[i]), 1e-9);
  // The window's ends lie in flight: no contact, no pulse.
  EXPECT_LT(std::fabs(w.force_n.front()), 1e-9 * w.weight_n);
  EXPECT_LT(std::fabs(w.force_n.back()), 1e-9 * w.weight_n);
  // Whole balance, and each whole cycle of the window holds one whole landing.
  EXPECT_NEAR(w.mean_force_n / w.weight_n, 1.0, 1e-12);
  for (int c = 0; c < 9; ++c) {
    double sum = 0.0;
    for (int i = c * 2000; i < (c + 1) * 2000; ++i) sum += w.force_n[std::size_t(i)];
    EXPECT_NEAR(sum / 2000 / w.weight_n, 1.0, 2e-3) << "cycle " << c;
  }
  // Off (the default), the window starts at phase 0.
  r.window_in_flight = false;
  EXPECT_NEAR(RunReducedShape(r, s).t_s.front(), 0.5 / r.sample_hz, 1e-15);
}

TEST(Reduced, MeanForceIsExactlyTheWeight) {
  // Period 1 and period 2 (Γ = 3.4 at 12.5 Hz / 5.4 mm; Γ = 4.4 at 7 mm), with
  // and without scatter, whole and fractional cycle counts. 12.5 Hz puts cycle
  // boundaries on 20 kHz sample edges, so the mean recomputed from the samples
  // is exact too.
  for (double a : {3.0, 4.0, 5.4, 7.0}) {
    for (double sc : {0.0, 0.3}) {
      for (double cycles : {2.0, 5.0, 7.5}) {
        ReducedShape s;
        s.delay_s = 0.4e-3;
        s.width_s = 0.9e-3;
        s.scatter = sc;
        s.dip = sc > 0 ? 0.8 : 0.0;  // the two-stage arrival path too
        s.recover_s = 12e-3;
        const ForceRequest r = Req(1, 12.5, a, 1.0, cycles, 17);
        const ForceWaveform w = RunReducedShape(r, s);
        const double m = std::real(Harmonic(w, 12.5, 0, 0, w.whole_cycles));
        EXPECT_NEAR(m / w.weight_n, 1.0, 1e-12) << "A=" << a << " scatter=" << sc << " cycles=" << cycles;
        EXPECT_NEAR(w.mean_force_n / w.weight_n, 1.0, 1e-12);
        std::printf("A %.1f mm (G %.2f) scatter %.1f cycles %.1f: balance factor %.4f\n", a, Gamma(12.5, a * 1e-3), sc,
                    cycles, w.balance_factor);
        if (Gamma(12.5, a * 1e-3) < 3.3 && s.dip == 0) {  // the dip moves momentum into the impulse on purpose
          EXPECT_NEAR(w.balance_factor, 1.0, 0.05);
        }
      }
    }
  }
}

TEST(Reduced, BelowTakeOffIsAPureSinusoid) {
  // Γ = 0.98 (9 Hz, 3 mm): F = W (1 − Γ sin ωt), between 0.02 W and 1.98 W.
  const ForceWaveform w = RunReducedShape(Req(1, 9, 3, 1.0, 3), ReducedShape{});
  double lo = 1e9, hi = -1e9;
  for (double f : w.force_n) {
    lo = std::min(lo, f / w.weight_n);
    hi = std::max(hi, f / w.weight_n);
  }
  EXPECT_NEAR(lo, 1 - Gamma(9, 3e-3), 1e-3);
  EXPECT_NEAR(hi, 1 + Gamma(9, 3e-3), 1e-3);
  EXPECT_NEAR(std::abs(Harmonic(w, 9, 1)) / w.weight_n, Gamma(9, 3e-3), 1e-4);
}

TEST(Reduced, HighGammaPeriodDoubles) {
  // Γ ≈ 3.9 > 3.3: successive impulses alternate.
  ReducedShape s;
  const ForceWaveform w = RunReducedShape(Req(1, 13, 5.7, 1.0, 8), s);
  const ForceFeatures F = Features(w, 13, 0);
  // A period-2 signal has a sub-harmonic at f/2: check via the 2-cycle structure.
  const std::complex<double> half = Harmonic(w, 6.5, 1, 0, 4);
  EXPECT_GT(std::abs(half) / w.weight_n, 0.05);
  EXPECT_GT(F.h[1], 0.5);
}

TEST(Reduced, ReportsRequestsOutsideTheValidatedRange) {
  const ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  const ForceWaveform in = RunReducedModel(Req(1, 11, 4, 1.0, 2), p);
  EXPECT_TRUE(in.in_validated_range) << in.range_note;
  const ForceWaveform f_out = RunReducedModel(Req(1, 20, 4, 1.0, 2), p);
  EXPECT_FALSE(f_out.in_validated_range);
  EXPECT_NE(f_out.range_note.find("f = 20"), std::string::npos) << f_out.range_note;
  const ForceWaveform k_out = RunReducedModel(Req(2, 11, 4, 2.5, 2), p);
  EXPECT_FALSE(k_out.in_validated_range);
  EXPECT_NE(k_out.range_note.find("SMA"), std::string::npos);
  const ForceWaveform a_out = RunReducedModel(Req(2, 11, 2, 1.0, 2), p);
  EXPECT_FALSE(a_out.in_validated_range);
  EXPECT_NEAR(a_out.mean_force_n / a_out.weight_n, 1.0, 1e-12);  // still balanced
  const ForceWaveform g_out = RunReducedModel(Req(1, 13, 5.5, 1.0, 2), p);  // Γ = 3.74
  EXPECT_FALSE(g_out.in_validated_range);
  EXPECT_NE(g_out.range_note.find("Gamma"), std::string::npos) << g_out.range_note;
}

TEST(Reduced, TheWholeCalibrationGridIsValidated) {
  // calibration/default.toml: f 9, 9.5, 10..13 Hz × A 3, 3.5, 4, 5 mm × κ 0.2..1.8 g/cm², both seed types.
  // Every grid point is inside the validated range. The thick beds at high Γ
  // (κ 1.8 at 12 and 13 Hz / 5 mm), which the shape fit marks because 20 mm
  // full-DEM readings read 2-6 % above the expected force's, were validated
  // on a 60 mm patch (bench/transfer_fit.cc --patch-mm 60,
  // models/reduced/thick_bed_validation.csv): three of them land every cycle
  // there and read as the expected force does (no transfer); seed type 2 at
  // 12 Hz / 5 mm still skips part of its landings and reads 2 % higher, so
  // it carries the transfer fitted to those readings.
  const ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  int flagged = 0;
  ForEachCalibrationGridPoint([&](int type, double f, double a, double k) {
    const ForceWaveform w = RunReducedModel(Req(type, f, a, k, 4), p);
    EXPECT_TRUE(w.in_validated_range) << "type " << type << " " << f << " Hz " << a << " mm kappa " << k << ": "
                                      << w.range_note;
    flagged += !w.in_validated_range;
  });
  EXPECT_EQ(flagged, 0);
  for (int type : {1, 2})
    for (double g : p.gamma_nodes)
      for (double k : p.kappa_nodes) {
        EXPECT_EQ(p.UnvalidatedWeight(type, g, k), 0.0) << "type " << type << " Gamma " << g << " kappa " << k;
        const double sd = p.Shape(type, g, k).momentum_sd;
        if (type == 2 && std::abs(g - Gamma(12, 5e-3)) < 1e-6 && k >= 1.8) {
          EXPECT_GT(sd, 0.05);
          EXPECT_LT(sd, 0.3);
        } else {
          EXPECT_EQ(sd, 0.0) << "type " << type << " Gamma " << g << " kappa " << k;
        }
      }
}

TEST(Reduced, MarkedNodesFlagTheRequestsNearThem) {
  // As the shape fit marks them (bench/dem_fit.cc: κ 1.8 at Γ >= 2.85, both
  // seed types): the requests whose interpolation weight on marked nodes
  // exceeds kUnvalidatedWeightFlag are flagged, which on the calibration grid
  // are κ 1.6 and 1.8 at 12 Hz / 5 mm and 13 Hz / 5 mm (Γ 2.90, 3.40).
  ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  for (int s = 0; s < 2; ++s)
    for (size_t gi = 0; gi < p.gamma_nodes.size(); ++gi)
      for (size_t ki = 0; ki < p.kappa_nodes.size(); ++ki)
        p.unvalidated[s][gi][ki] = p.gamma_nodes[gi] >= 2.85 && p.kappa_nodes[ki] >= 1.8 ? 1 : 0;
  int flagged = 0;
  ForEachCalibrationGridPoint([&](int type, double f, double a, double k) {
    const ForceWaveform w = RunReducedModel(Req(type, f, a, k, 4), p);
    const bool thick_high_gamma = k >= 1.6 && a == 5.0 && f >= 12.0;
    EXPECT_EQ(w.in_validated_range, !thick_high_gamma)
        << "type " << type << " " << f << " Hz " << a << " mm kappa " << k << ": " << w.range_note;
    if (thick_high_gamma) {
      EXPECT_NE(w.range_note.find("thick bed at high Gamma"), std::string::npos) << w.range_note;
    }
    flagged += !w.in_validated_range;
  });
  EXPECT_EQ(flagged, 8);
  // The weight is bilinear between the nodes: 1 at a marked node, 0 at a
  // regular one, and κ 1.4 (log scale between 1.0 and 1.8) takes 0.57 of it.
  const double g12 = Gamma(12, 5e-3);
  EXPECT_DOUBLE_EQ(p.UnvalidatedWeight(1, g12, 1.8), 1.0);
  EXPECT_DOUBLE_EQ(p.UnvalidatedWeight(1, g12, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(p.UnvalidatedWeight(2, g12, 1.8), 1.0);
  EXPECT_DOUBLE_EQ(p.UnvalidatedWeight(1, Gamma(13, 4e-3), 1.8), 0.0);  // Γ 2.72
  EXPECT_NEAR(p.UnvalidatedWeight(1, g12, 1.4), std::log(1.4) / std::log(1.8), 1e-12);
}

TEST(Reduced, ATableWithoutUnvalidatedNodesFlagsNone) {
  // Files written before the unvalidated_node table (the version-6 trials) load
  // with no unvalidated node; a malformed table is an error naming it.
  const std::string dir = seedsim::testutil::PrivateTemp().string();
  ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  ReducedParams bare = p;
  bare.unvalidated[0].clear();
  bare.unvalidated[1].clear();
  SaveReducedParams(bare, dir + "/bare_params.json");
  const ReducedParams q = LoadReducedParams(dir + "/bare_params.json");
  EXPECT_DOUBLE_EQ(q.UnvalidatedWeight(1, Gamma(12, 5e-3), 1.8), 0.0);
  EXPECT_TRUE(RunReducedModel(Req(1, 12, 5, 1.8, 2), q).in_validated_range);
  ReducedParams bad = p;
  bad.unvalidated[1][0][0] = 0.5;
  SaveReducedParams(bad, dir + "/bad_params.json");
  try {
    LoadReducedParams(dir + "/bad_params.json");
    ADD_FAILURE() << "a 0.5 in unvalidated_node was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("unvalidated_node"), std::string::npos) << e.what();
  }
}

TEST(Reduced, WithTheFittedTransferTheCalibrationGridIsValidated) {
  // calibration/default.toml: f 9, 9.5, 10..13 Hz × A 3, 3.5, 4, 5 mm × κ 0.2..1.8 g/cm², both seed types.
  // With params_transfer.json (the momentum transfer fitted at the thick-bed
  // nodes at high Γ to 64-cycle full-DEM readings, bench/transfer_fit.cc) every
  // grid point is inside the validated range: the fit clears the nodes it fits.
  const ReducedParams p = LoadReducedParams(TransferParamsPath());
  int flagged = 0;
  ForEachCalibrationGridPoint([&](int type, double f, double a, double k) {
    const ForceWaveform w = RunReducedModel(Req(type, f, a, k, 4), p);
    EXPECT_TRUE(w.in_validated_range)
        << "type " << type << " " << f << " Hz " << a << " mm kappa " << k << ": " << w.range_note;
    flagged += !w.in_validated_range;
  });
  EXPECT_EQ(flagged, 0);
  // The transfer sits at the κ 1.8 nodes from Γ 2.90 only (the DEM's readings
  // at Γ 2.72 and below agree with the expected force's within 1.2 %).
  for (int type : {1, 2})
    for (double g : p.gamma_nodes)
      for (double k : p.kappa_nodes) {
        const double sd = p.Shape(type, g, k).momentum_sd;
        if (k >= 1.8 && g > 2.85) {
          EXPECT_GT(sd, 0.1) << "type " << type << " Gamma " << g << " kappa " << k;
          EXPECT_LT(sd, 0.3) << "type " << type << " Gamma " << g << " kappa " << k;
        } else {
          EXPECT_EQ(sd, 0.0) << "type " << type << " Gamma " << g << " kappa " << k;
        }
      }
  // Its shapes are the committed table's: only the transfer and the flags differ.
  const ReducedParams v5 = LoadReducedParams(DefaultReducedParamsPath());
  for (int type : {1, 2})
    for (double g : {1.5, 2.2, 2.9, 3.3})
      for (double k : {0.3, 1.0, 1.8}) {
        const ReducedShape a = p.Shape(type, g, k), b = v5.Shape(type, g, k);
        EXPECT_EQ(a.delay_s, b.delay_s);
        EXPECT_EQ(a.width_s, b.width_s);
        EXPECT_EQ(a.dip, b.dip);
        EXPECT_EQ(a.recover_s, b.recover_s);
        EXPECT_EQ(a.landing_jitter_s, b.landing_jitter_s);
        if (type == 1) EXPECT_EQ(v5.Shape(type, g, k).momentum_sd, 0.0);  // transfer only at seed type 2, Γ 2.90
      }
}

TEST(Reduced, MomentumTransferSpreadsThickBedLandingsAndKeepsTheBalance) {
  // 12 Hz / 5 mm, κ 1.8: the fitted transfer passes momentum from landing to
  // landing (the bed skips part of one and lands the harder next cycle), so
  // the flight-phase cycles carry unequal impulses; off, every cycle carries
  // W T. The q terms telescope: over the whole cycles the mean force is W up
  // to the momentum stored at the two ends.
  const ReducedParams p = LoadReducedParams(TransferParamsPath());
  ForceRequest r = Req(1, 12, 5, 1.8, 256, 7);
  r.sample_hz = 24000;  // whole cycles are whole samples: the samples' mean is exact
  r.width_scatter = false;
  const ForceWaveform off = RunReducedModel(r, p);
  r.momentum_transfer = true;
  const ForceWaveform on = RunReducedModel(r, p), again = RunReducedModel(r, p);
  EXPECT_EQ(on.force_n, again.force_n);  // same seed, same numbers
  const double sd = p.Shape(1, Gamma(12, 5e-3), 1.8).momentum_sd;
  const FlightCycles c_on = FlightPhaseCycles(on, 12), c_off = FlightPhaseCycles(off, 12);
  std::printf("transfer %.3f: flight-phase impulse sd %.4f (off %.5f), mean %.4f W\n", sd, c_on.impulse_sd_w(),
              c_off.impulse_sd_w(), on.mean_force_n / on.weight_n);
  EXPECT_LT(c_off.impulse_sd_w(), 0.01);
  // (q_{k-1} - q_k) has sd sqrt(2) sd (the bound at 45 % of the neighbouring
  // impulses trims it a little); 256 cycles estimate it within about 5 %.
  EXPECT_GT(c_on.impulse_sd_w(), 1.2 * sd);
  EXPECT_LT(c_on.impulse_sd_w(), 1.6 * sd);
  for (double x : on.force_n) ASSERT_GE(x, -1e-9 * on.weight_n);
  EXPECT_NEAR(on.mean_force_n / on.weight_n, 1.0, 4 * sd / on.whole_cycles);
  EXPECT_NEAR(on.mean_force_n, std::real(Harmonic(on, 12, 0, 0, on.whole_cycles)), 1e-9 * on.weight_n);
  // Where the table has no transfer (κ 1.0), the flag changes nothing.
  ForceRequest r1 = Req(1, 12, 5, 1.0, 16, 7);
  r1.width_scatter = false;
  const ForceWaveform plain = RunReducedModel(r1, p);
  r1.momentum_transfer = true;
  EXPECT_EQ(RunReducedModel(r1, p).force_n, plain.force_n);
}

TEST(Reduced, StoredMomentumScattersShortWindowsAndTelescopes) {
  // 12.5 Hz: whole cycles are whole samples, so window means from the samples are exact.
  ReducedShape s;
  s.delay_s = 0.4e-3;
  s.width_s = 0.9e-3;
  s.momentum_sd = 0.15;
  ForceRequest r = Req(1, 12.5, 4.0, 1.0, 400, 5);
  const ForceWaveform off = RunReducedShape(r, s);
  EXPECT_NEAR(off.mean_force_n / off.weight_n, 1.0, 1e-12);  // off by default: exact balance
  r.stored_momentum = true;
  const ForceWaveform on = RunReducedShape(r, s), again = RunReducedShape(r, s);
  EXPECT_EQ(on.force_n, again.force_n);  // same seed, same numbers
  r.seed = 6;
  EXPECT_NE(RunReducedShape(r, s).force_n, on.force_n);
  for (double x : on.force_n) ASSERT_GE(x, -1e-9 * on.weight_n);  // impulses stay positive
  // The reported mean is the samples' mean over the whole cycles.
  EXPECT_NEAR(on.mean_force_n, std::real(Harmonic(on, 12.5, 0, 0, on.whole_cycles)), 1e-9 * on.weight_n);
  // Per-cycle impulse scatters by about sqrt(2) sd; windows of n cycles by about sqrt(2) sd / n.
  auto window_sd = [&](int n) {
    std::vector<double> m;
    for (int a = 0; a + n <= on.whole_cycles; a += n) m.push_back(std::real(Harmonic(on, 12.5, 0, a, n)) / on.weight_n);
    return validation::Sd(m);
  };
  const double sd1 = window_sd(1), sd4 = window_sd(4), sd16 = window_sd(16);
  std::printf("stored momentum 0.15: window sd n=1 %.4f n=4 %.4f n=16 %.4f\n", sd1, sd4, sd16);
  EXPECT_NEAR(sd1, std::sqrt(2.0) * 0.15, 0.2 * std::sqrt(2.0) * 0.15);
  EXPECT_NEAR(sd4 * 4 / sd1, 1.0, 0.3);
  EXPECT_NEAR(sd16 * 16 / sd1, 1.0, 0.4);
  EXPECT_NEAR(on.mean_force_n / on.weight_n, 1.0, 4 * 0.15 / on.whole_cycles);
}

TEST(ReducedVsFullHighGamma, IrregularLandingsAtGamma3p1) {
  // Held out: 12.5 Hz / 5 mm (Γ = 3.14) lies between the training settings
  // 12 Hz / 5 mm (2.90) and 13 Hz / 5 mm (3.40); κ = 0.3 is not a training κ;
  // insertion seeds 31–33 are not the fit's (2024). Longer: reduced_long_test.cc.
  validation::ExpectAgreement({2, 12.5, 5.0, 0.3}, {31, 32, 33}, 8, 0.03, 5.0, 0.03, 0.35);
}

// Held-out points: NOT on the fitting grid (f ∈ {9,11,13}, A ∈ {3,5}, κ ∈ {0.2,1,1.8})
// and a different insertion seed than the fit (2024).
struct HeldOut {
  int type;
  double f, a_mm, k;
};

class ReducedVsFull : public ::testing::TestWithParam<HeldOut> {};

TEST_P(ReducedVsFull, HarmonicsAndLowPassPeakWithinTwoPercent) {
  // The reduced model stands for the ensemble of beds: compare it with the
  // average features of three DEM beds (insertion seeds 99, 100, 101; 8 cycles
  // each after 2 warm-up cycles). One 8-cycle DEM run scatters by ~1–2 % from
  // seed to seed, which is as large as the tolerance.
  const HeldOut h = GetParam();
  const ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  const uint64_t seeds[3] = {99, 100, 101};
  ForceWaveform full[3];
  {
    std::vector<std::thread> pool;
    for (int k = 0; k < 3; ++k)
      pool.emplace_back([&, k] {
        ForceRequest r = Req(h.type, h.f, h.a_mm, h.k, 8, seeds[k]);
        r.warmup_cycles = 2;
        full[k] = RunFullDem(r);
      });
    for (auto& t : pool) t.join();
  }
  const ForceWaveform red = RunReducedModel(Req(h.type, h.f, h.a_mm, h.k, 8, 99), p);
  ASSERT_TRUE(red.in_validated_range) << red.range_note;
  EXPECT_NEAR(red.mean_force_n / red.weight_n, 1.0, 1e-12);  // exact by construction
  ForceFeatures a;
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(red.seed_count, full[k].seed_count);
    EXPECT_NEAR(full[k].mean_force_n / full[k].weight_n, 1.0, 0.02);
    const ForceFeatures f = Features(full[k], h.f, 1);
    std::printf("  DEM seed %d: |H1..3|/W %.4f %.4f %.4f  LP40 peak/W %.4f\n", static_cast<int>(seeds[k]), f.h[1], f.h[2],
                f.h[3], f.lp_peak);
    for (int j = 1; j <= 3; ++j) a.h[j] += f.h[j] / 3;
    a.lp_peak += f.lp_peak / 3;
  }
  const ForceFeatures b = Features(red, h.f, 1);
  std::printf("held-out type %d f %.1f A %.1f k %.2f (G %.2f):\n", h.type, h.f, h.a_mm, h.k, Gamma(h.f, h.a_mm * 1e-3));
  for (int k = 1; k <= 3; ++k) {
    std::printf("  |H%d|/W DEM mean %.4f reduced %.4f  err %+.2f %%\n", k, a.h[k], b.h[k], 100 * (b.h[k] / a.h[k] - 1));
    EXPECT_NEAR(b.h[k] / a.h[k], 1.0, 0.02) << "harmonic " << k;
  }
  std::printf("  LP40 peak/W DEM mean %.4f reduced %.4f  err %+.2f %%\n", a.lp_peak, b.lp_peak,
              100 * (b.lp_peak / a.lp_peak - 1));
  EXPECT_NEAR(b.lp_peak / a.lp_peak, 1.0, 0.02);
}

INSTANTIATE_TEST_SUITE_P(HeldOutPoints, ReducedVsFull,
                         ::testing::Values(HeldOut{1, 10.0, 4.0, 0.6}, HeldOut{2, 12.0, 3.5, 1.4}));

}  // namespace
}  // namespace seedsim::dem
