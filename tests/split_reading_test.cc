// The split reading (circuit/split_reading.h) against a tight shooting
// reading of the same inputs over the operating range, its finite
// differences, and the linearity guard's fallback.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include "circuit/chain.h"
#include "circuit/data_dir.h"
#include "circuit/reading.h"
#include "circuit/split_reading.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"

namespace seedsim {
namespace {

namespace fs = std::filesystem;

struct Setting {
  int seed_type;
  double freq_hz, amp_mm, sma_g_cm2;
  std::uint64_t force_seed = 1, noise_seed = 1;
};

fs::path TempDir(const std::string& name) {
  fs::path d = seedsim::testutil::PrivateTemp() / name;
  fs::create_directories(d);
  return d;
}

scene::Scene SceneFor(const Setting& st) {
  scene::Scene s = scene::LoadScene(circuit::DataPath("calibration/default.toml"));
  s.name = "split";
  s.seed_type = st.seed_type;
  s.freq_hz = st.freq_hz;
  s.amp_mm = st.amp_mm;
  s.sma_g_cm2 = {st.sma_g_cm2};
  s.force_seed = st.force_seed;
  s.noise_seed = st.noise_seed;
  return s;
}

pipeline::Pipeline::ChainInputs InputsFor(const Setting& st) {
  const fs::path dir = TempDir("inputs");
  pipeline::Pipeline pipe({(dir / "out").string(), "", false});
  pipeline::Pipeline::ChainInputs in = pipe.ChainInputsFor(SceneFor(st), st.sma_g_cm2);
  fs::remove_all(dir);
  return in;
}

// A tight shooting reading: the reference.
double TightShooting(const pipeline::Pipeline::ChainInputs& in, double f) {
  circuit::Chain::Options co;
  co.reltol = 1e-6;
  co.external_step_rel_tol = 1e-6;
  co.max_step_s = 0.1e-3;
  circuit::Chain chain(co);
  chain.SetParams({{"rsens1", 1000.0}, {"rsens2", 1000.0}});
  circuit::ReadingOptions ro;
  ro.freq_hz = f;
  ro.block_cycles = ro.average_cycles = in.average_cycles;
  ro.settle_tol_v = 1e-7;
  ro.max_cycles = 40 * in.average_cycles;
  ro.coarse_factor = 1.0;
  return circuit::MeasureReading(chain, in.sensor1_v, in.sensor2_v, ro).reading_v;
}

TEST(SplitReading, AgreesWithATightShootingReadingOverTheOperatingRange) {
  const Setting settings[] = {
      {1, 9, 3, 0.2},  {2, 9, 3, 1.8},  {1, 9.5, 3, 1.4}, {2, 9.5, 3, 0.6}, {1, 10, 3.5, 1.0}, {2, 11, 4, 1.0},
      {1, 11, 4, 0.2}, {2, 12, 4, 1.6}, {1, 12, 5, 1.8},  {2, 12, 5, 1.8},  {1, 13, 5, 0.4},  {2, 13, 5, 1.2},
      {1, 13, 3, 0.8},
      // The skipping bed with another draw of its landings: with conduction
      // windows of 1 ms / 2 ms this one read 32 µV low.
      {2, 12, 5, 1.8, 107, 207}};
  circuit::SplitChain split({});
  split.SetParams({{"rsens1", 1000.0}, {"rsens2", 1000.0}});
  double worst = 0.0;
  for (const Setting& st : settings) {
    const auto in = InputsFor(st);
    circuit::SplitOptions so;
    so.freq_hz = st.freq_hz;
    so.block_cycles = in.average_cycles;
    const circuit::ReadingResult r = split.Measure(in.sensor1_v, in.sensor2_v, so);
    ASSERT_EQ(r.reading_path, "split") << r.path_note;
    const double ref = TightShooting(in, st.freq_hz);
    const double d = r.reading_v - ref;
    worst = std::max(worst, std::fabs(d));
    std::fprintf(stderr,
                 "type %d %5.2f Hz %.1f mm kappa %.1f (%2d cycles): split %.7f V, shooting %.7f V, %+6.2f uV; "
                 "%ld points, %d passes, est %.2g V, corr %.2g V, margin %.3f V, %.4f s\n",
                 st.seed_type, st.freq_hz, st.amp_mm, st.sma_g_cm2, in.average_cycles, r.reading_v, ref, d * 1e6,
                 r.time_points, r.passes, r.error_estimate_v, r.coupling_correction_v, r.guard_margin_v, r.wall_s);
    EXPECT_LE(std::fabs(d), 15e-6) << "type " << st.seed_type << " " << st.freq_hz << " Hz " << st.amp_mm << " mm";
  }
  std::fprintf(stderr, "worst |split - shooting| %.2f uV\n", worst * 1e6);
}

// Finite differences of the split reading under ±0.1 % steps of one part in
// each of stages 1, 3 and 4: the two one-sided differences agree within 1 %
// when the reading is a smooth function of the part. At GUM grade: the back
// end at reltol 1e-6 (the Monte Carlo's GUM runs read so). At the default
// reltol 1e-4 the adaptive steps leave ~0.5 µV of step-sequence jitter
// between readings of slightly different parts, 5-25 % of the stage-4
// part's 11 µV difference; at 1e-6 it is below 0.01 µV.
TEST(SplitReading, FiniteDifferencesOfThreeStagesAreSymmetric) {
  const Setting st{1, 11, 4, 1.0};
  const auto in = InputsFor(st);
  circuit::SplitChain split({});
  circuit::SplitOptions so;
  so.freq_hz = st.freq_hz;
  so.block_cycles = in.average_cycles;
  so.reltol = 1e-6;
  for (const char* part : {"r.xchain.xdiff.r1", "r.xchain.xbias.rf", "r.xchain.xenv.rd"}) {
    split.SetParams({{"rsens1", 1000.0}, {"rsens2", 1000.0}});
    // The part's value in whichever half has it (stage 3's parts are in both).
    double value = 0.0;
    try {
      value = split.frontend().DeviceParameter(part, "resistance");
    } catch (const spice::SpiceError&) {
      value = split.backend().DeviceParameter(part, "resistance");
    }
    double r[3];
    int i = 0;
    for (double k : {1 - 1e-3, 1.0, 1 + 1e-3}) {
      split.SetParams({{"rsens1", 1000.0}, {"rsens2", 1000.0}, {part, value * k}});
      const circuit::ReadingResult rr = split.Measure(in.sensor1_v, in.sensor2_v, so);
      ASSERT_EQ(rr.reading_path, "split") << rr.path_note;
      r[i++] = rr.reading_v;
    }
    const double down = r[1] - r[0], up = r[2] - r[1];
    std::fprintf(stderr, "%s: %.8f %.8f %.8f V, differences %+.3e %+.3e V (%.2f %% apart)\n", part, r[0], r[1], r[2],
                 down, up, 100 * std::fabs(up - down) / std::fabs(0.5 * (up + down)));
    EXPECT_GT(std::fabs(up + down), 1e-5) << part << ": the reading should depend on it";
    EXPECT_LE(std::fabs(up - down), 0.01 * std::fabs(0.5 * (up + down))) << part;
  }
}

// A stage driven into its rail: the guard sees it and the reading falls back
// to shooting by itself, saying so (SplitChain and the pipeline).
TEST(SplitReading, GuardFallsBackToShootingWhereAStageHitsItsRail) {
  const Setting st{2, 11, 4, 1.0};
  const auto in = InputsFor(st);
  // A 1.5 V offset on sensor 1's front-end bias puts the difference
  // amplifier's output ~3 V above mid-supply: into its upper rail.
  const std::map<std::string, double> params = {{"rsens1", 1000.0}, {"rsens2", 1000.0}, {"vbias1", 4.0}};
  circuit::SplitChain split({});
  split.SetParams(params);
  circuit::SplitOptions so;
  so.freq_hz = st.freq_hz;
  so.block_cycles = in.average_cycles;
  const circuit::ReadingResult r = split.Measure(in.sensor1_v, in.sensor2_v, so);
  EXPECT_EQ(r.reading_path, "shooting");
  EXPECT_NE(r.path_note.find("out_diff"), std::string::npos) << r.path_note;
  EXPECT_LT(r.guard_margin_v, so.rail_margin_v);
  // Nominal parts: no fallback, with a margin well above the guard's.
  split.SetParams({{"rsens1", 1000.0}, {"rsens2", 1000.0}});
  const circuit::ReadingResult nominal = split.Measure(in.sensor1_v, in.sensor2_v, so);
  EXPECT_EQ(nominal.reading_path, "split");
  EXPECT_GT(nominal.guard_margin_v, 1.0);
  // Through the pipeline: the point is read by shooting and says why.
  const fs::path dir = TempDir("guard");
  pipeline::Pipeline pipe({(dir / "out").string(), "", false});
  scene::Scene s = SceneFor(st);
  s.params["vbias1"] = 4.0;
  const pipeline::PointResult p = pipe.Run(s).points.at(0);
  EXPECT_EQ(p.reading_path, "shooting");
  EXPECT_NE(p.reading_path_note.find("linearity guard"), std::string::npos) << p.reading_path_note;
  EXPECT_TRUE(std::isfinite(p.reading_v));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace seedsim
