// The split reading (circuit/split_reading.h) against a tight shooting
// reading of the same inputs over the operating range, its finite
// differences, and the linearity guard's fallback.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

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
};

fs::path TempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("seedsim-split-" + name + "-" + std::to_string(::getpid()));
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
  s.force_seed = 1;
  s.noise_seed = 1;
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
      {1, 13, 3, 0.8}};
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

}  // namespace
}  // namespace seedsim
