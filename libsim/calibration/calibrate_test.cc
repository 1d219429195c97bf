// The calibration job on the real pipeline: results independent of the
// worker count, and the committed tables reproduced by regenerating them.
#include "calibration/calibrate.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace seedsim::calibration {
namespace {

namespace fs = std::filesystem;

std::string DataDir() {
  const char* d = std::getenv("SEEDSIM_DATA_DIR");
  return d ? d : ".";
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

fs::path Fresh(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("seedsim_calibrate_test_" + name);
  fs::remove_all(d);
  return d;
}

TEST(Calibrate, SameNumbersWhateverTheWorkerCount) {
  CalibrationPlan plan = LoadCalibrationPlan(DataDir() + "/calibration/ci.toml");
  plan.seed_types = {1};
  plan.freqs_hz = {11};
  plan.amps_mm = {4};
  plan.base.sma_g_cm2 = {0.2, 0.8, 1.4, 1.8};
  plan.repeats = 2;
  plan.fit_repeats = 1;
  plan.offgrid_freqs_hz = {10.5};
  plan.offgrid_amps_mm = {3.5};
  CalibrateOptions one{1, (Fresh("w1") / "cache").string(), false};
  CalibrateOptions two{2, (Fresh("w2") / "cache").string(), false};
  const CalibrationResult a = Calibrate(plan, one), b = Calibrate(plan, two);
  ASSERT_EQ(a.readings.size(), b.readings.size());
  for (std::size_t i = 0; i < a.readings.size(); ++i) {
    EXPECT_EQ(a.readings[i].force_seed, b.readings[i].force_seed);
    EXPECT_EQ(a.readings[i].reading_v, b.readings[i].reading_v) << "reading " << i;  // bit-identical
  }
  EXPECT_EQ(a.max_error_pct, b.max_error_pct);
  // Each repeat draws its own seeds: the repeats differ.
  EXPECT_NE(a.readings[0].force_seed, a.readings[4].force_seed);
  EXPECT_NE(a.readings[0].reading_v, a.readings[4].reading_v);
}

// Regenerates the committed tables (the full default grid, ~5 minutes on 2
// cores) and compares them with calibration/*.csv byte for byte.
TEST(Calibrate, RegeneratingReproducesTheCommittedTables) {
  const std::string dir = DataDir() + "/calibration";
  CalibrationPlan plan = LoadCalibrationPlan(dir + "/default.toml");
  const fs::path out = Fresh("regen");
  CalibrateOptions o{2, (out / "cache").string(), false};
  const CalibrationResult r = Calibrate(plan, o);
  WriteCalibrationOutputs(plan, r, out.string());
  for (const char* f : {"calibration.csv", "global.csv", "errors.csv", "readings.csv"})
    EXPECT_EQ(Slurp(out / f), Slurp(fs::path(dir) / f)) << f << " differs from the committed table; regenerate with "
                                                            "`seedsim calibrate calibration/default.toml --out "
                                                            "reports/calibration --tables calibration`";
}

}  // namespace
}  // namespace seedsim::calibration
