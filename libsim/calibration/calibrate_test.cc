// The calibration job on the real pipeline: results independent of the
// worker count, and the committed tables reproduced by regenerating them.
#include "calibration/calibrate.h"

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <algorithm>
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
  const fs::path d = seedsim::testutil::PrivateTemp() / name;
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
  CalibrateOptions one;
  one.jobs = 1;
  one.cache_dir = (Fresh("w1") / "cache").string();
  CalibrateOptions two;
  two.jobs = 2;
  two.cache_dir = (Fresh("w2") / "cache").string();
  std::vector<progress::Update> updates;
  two.on_progress = [&](const progress::Update& u) { updates.push_back(u); };
  const CalibrationResult a = Calibrate(plan, one), b = Calibrate(plan, two);
  ASSERT_EQ(a.readings.size(), b.readings.size());
  // Progress: from 0 to every reading, the last update final, never going back.
  ASSERT_GE(updates.size(), 2u);
  EXPECT_EQ(updates.front().done, 0);
  EXPECT_TRUE(updates.back().finished);
  EXPECT_EQ(updates.back().done, double(b.readings.size()));
  EXPECT_EQ(updates.back().total, double(b.readings.size()));
  for (std::size_t i = 1; i < updates.size(); ++i) EXPECT_GE(updates[i].done, updates[i - 1].done);
  for (std::size_t i = 0; i < a.readings.size(); ++i) {
    EXPECT_EQ(a.readings[i].force_seed, b.readings[i].force_seed);
    EXPECT_EQ(a.readings[i].reading_v, b.readings[i].reading_v) << "reading " << i;  // bit-identical
  }
  EXPECT_EQ(a.max_error_pct, b.max_error_pct);
  // The report does not depend on the run's timing or worker count (so a
  // regeneration leaves the committed report unchanged); summary.json has them.
  ASSERT_NE(a.jobs, b.jobs);
  const fs::path ra = Fresh("report1"), rb = Fresh("report2");
  WriteCalibrationOutputs(plan, a, ra.string());
  CalibrationResult b_later = b;
  b_later.wall_s = 4321.5;
  WriteCalibrationOutputs(plan, b_later, rb.string());
  for (const char* f : {"report.md", "curve_seed1_f11.svg", "error_map_seed1.svg", "calibration.csv"})
    EXPECT_EQ(Slurp(ra / f), Slurp(rb / f)) << f;
  const std::string md = Slurp(ra / "report.md");
  EXPECT_EQ(md.find("workers"), std::string::npos);
  EXPECT_EQ(md.find(std::to_string(a.wall_s).substr(0, 4) + " s"), std::string::npos);
  const std::string summary = Slurp(rb / "summary.json");
  for (const char* key : {"\"wall_s\"", "\"jobs\"", "\"seedsim_version\"", "\"ngspice_version\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  EXPECT_NE(summary.find("\"wall_s\": 4321.5"), std::string::npos);
  // Each repeat draws its own seeds: the repeats differ.
  EXPECT_NE(a.readings[0].force_seed, a.readings[4].force_seed);
  EXPECT_NE(a.readings[0].reading_v, a.readings[4].reading_v);
}

// Auto averaging through the calibration: the cycles each reading chose, the
// readings and the averaging study are the same for 1 and 2 workers, and the
// report carries the averaging section.
TEST(Calibrate, AutoAveragingAndTheAveragingStudyWhateverTheWorkerCount) {
  CalibrationPlan plan = LoadCalibrationPlan(DataDir() + "/calibration/ci.toml");
  plan.seed_types = {1};
  plan.freqs_hz = {11, 13};
  plan.amps_mm = {5};
  plan.base.sma_g_cm2 = {0.2, 0.8, 1.4, 1.8};
  plan.base.averaging = "auto";
  plan.repeats = 2;
  plan.fit_repeats = 1;
  plan.offgrid_freqs_hz = {};
  plan.offgrid_amps_mm = {};
  plan.adversarial_settings = 0;
  CalibrateOptions one, two;
  one.jobs = 1;
  one.cache_dir = (Fresh("auto1") / "cache").string();
  two.jobs = 2;
  two.cache_dir = (Fresh("auto2") / "cache").string();
  const CalibrationResult a = Calibrate(plan, one), b = Calibrate(plan, two);
  ASSERT_EQ(a.readings.size(), b.readings.size());
  int longer = 0;
  for (std::size_t i = 0; i < a.readings.size(); ++i) {
    EXPECT_EQ(a.readings[i].average_cycles, b.readings[i].average_cycles) << "reading " << i;
    EXPECT_EQ(a.readings[i].reading_v, b.readings[i].reading_v) << "reading " << i;
    EXPECT_GE(a.readings[i].average_cycles, plan.base.average_cycles);
    longer += a.readings[i].average_cycles > plan.base.average_cycles;
  }
  EXPECT_GT(longer, 0);  // 13 Hz / 5 mm (Γ 3.4) needs more than the fixed 4 cycles
  ASSERT_EQ(a.averaging.size(), 2u);
  ASSERT_EQ(b.averaging.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const SettingAveraging &x = a.averaging[i], &y = b.averaging[i];
    EXPECT_EQ(x.cycle_scatter_rel, y.cycle_scatter_rel);
    EXPECT_EQ(x.cycles_for_budget, y.cycles_for_budget);
    EXPECT_EQ(x.pilot_records, 2);
    EXPECT_GE(x.pilot_cycles, 125);  // 128 less the trough series' first and last cycles (analysis/scatter.h)
    // The budget point: the fewest cycles within the budget, or the search's
    // cap of 4096 cycles when even that misses it (13 Hz / 5 mm, thick beds:
    // the fluctuation fitted to the full DEM, see models/reduced/README.md).
    if (x.cycles_for_budget < 4096) {
      EXPECT_LE(x.RelativeScatter(x.cycles_for_budget), plan.base.scatter_budget_rel);
    } else {
      EXPECT_GT(x.RelativeScatter(x.cycles_for_budget), plan.base.scatter_budget_rel);
    }
    if (x.cycles_for_budget > 1) {
      EXPECT_GT(x.RelativeScatter(x.cycles_for_budget - 1), plan.base.scatter_budget_rel);
    }
    EXPECT_NEAR(x.seconds_for_budget, x.cycles_for_budget / x.f_hz, 1e-12);
    EXPECT_LE(x.min_cycles_for_budget, x.cycles_for_budget);
    EXPECT_GE(x.readings_cycles_min, plan.base.average_cycles);
    EXPECT_LE(x.readings_cycles_min, x.readings_cycles_max);
  }
  EXPECT_EQ(a.averaging[1].f_hz, 13.0);
  EXPECT_GT(a.averaging[1].cycles_for_budget, a.averaging[0].cycles_for_budget);
  const fs::path ra = Fresh("auto_report1"), rb = Fresh("auto_report2");
  WriteCalibrationOutputs(plan, a, ra.string());
  WriteCalibrationOutputs(plan, b, rb.string());
  for (const char* f : {"report.md", "averaging.csv", "averaging_seed1.svg"}) EXPECT_EQ(Slurp(ra / f), Slurp(rb / f)) << f;
  const std::string md = Slurp(ra / "report.md");
  EXPECT_NE(md.find("## Averaging time"), std::string::npos);
  EXPECT_NE(md.find("![averaging_seed1.svg](averaging_seed1.svg)"), std::string::npos);
  const std::string csv = Slurp(ra / "averaging.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "seed_type,freq_hz,amp_mm,gamma,sma_g_cm2,pilot_records,pilot_cycles,cycle_scatter_rel,lag1_correlation,"
            "fixed_average_cycles,fixed_scatter_rel,scatter_budget_rel,cycles_for_budget,average_s_for_budget,"
            "min_cycles_for_budget,readings_average_cycles_min,readings_average_cycles_max");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);
}

// Regenerates the committed tables (the full default grid, ~5 minutes on 2
// cores) and compares them with calibration/*.csv byte for byte.
TEST(Calibrate, RegeneratingReproducesTheCommittedTables) {
  const std::string dir = DataDir() + "/calibration";
  CalibrationPlan plan = LoadCalibrationPlan(dir + "/default.toml");
  const fs::path out = Fresh("regen");
  CalibrateOptions o;
  o.jobs = 2;
  o.cache_dir = (out / "cache").string();
  const CalibrationResult r = Calibrate(plan, o);
  WriteCalibrationOutputs(plan, r, out.string());
  for (const char* f : {"calibration.csv", "global.csv", "interpolation.csv", "errors.csv", "readings.csv"})
    EXPECT_EQ(Slurp(out / f), Slurp(fs::path(dir) / f)) << f << " differs from the committed table; regenerate with "
                                                            "`seedsim calibrate calibration/default.toml --out "
                                                            "reports/calibration --tables calibration`";
}

TEST(CommittedCalibration, MalformedTableNamesFileLineAndColumn) {
  const fs::path d = Fresh("bad_table");
  fs::create_directories(d);
  fs::copy_file(fs::path(DataDir()) / "calibration" / "global.csv", d / "global.csv");
  const std::string header = "seed_type,freq_hz,amp_mm,model_degree,c0_v,c1_v_per_g_cm2,c2_v_per_g2_cm4\n";
  std::ofstream(d / "calibration.csv") << header << "1,9,3,1,3.0,0.3,0\n1,9,4,2,3.0x,0.3,0.002\n";
  try {
    LoadCommittedCalibration(d.string());
    FAIL() << "no error";
  } catch (const TableError& e) {
    EXPECT_EQ(e.file(), (d / "calibration.csv").string());
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.column(), "c0_v");
    EXPECT_NE(std::string(e.what()).find("calibration.csv:3: column 'c0_v': not a number: \"3.0x\""), std::string::npos)
        << e.what();
  }
  std::ofstream(d / "calibration.csv") << header << "1,9,3\n";  // short row
  EXPECT_THROW(LoadCommittedCalibration(d.string()), TableError);
  std::ofstream(d / "calibration.csv") << "seed,freq_hz\n";  // wrong header
  try {
    LoadCommittedCalibration(d.string());
    FAIL() << "no error";
  } catch (const TableError& e) {
    EXPECT_EQ(e.line(), 1);
    EXPECT_EQ(e.column(), "seed_type");
  }
  fs::remove(d / "calibration.csv");
  EXPECT_THROW(LoadCommittedCalibration(d.string()), TableError);
  // The committed tables load, the curve interpolation with them.
  const CommittedCalibration c = LoadCommittedCalibration(DataDir() + "/calibration");
  EXPECT_FALSE(c.curves.empty());
  EXPECT_EQ(c.global.size(), 2u);
  EXPECT_EQ(c.interp.size(), 2u);
  std::string model;
  c.Estimate(1, 10.5, 3.5, 3.3, &model);
  EXPECT_EQ(model, "interp");
  c.Estimate(1, 11, 4, 3.3, &model);
  EXPECT_EQ(model, "setting");
}

TEST(CommittedCalibration, MalformedInterpolationTableNamesFileLineAndColumn) {
  const fs::path d = Fresh("bad_interp");
  fs::create_directories(d);
  for (const char* f : {"calibration.csv", "global.csv"})
    fs::copy_file(fs::path(DataDir()) / "calibration" / f, d / f);
  const std::string header = "seed_type,kappa_node_g_cm2,kernel_nu,warp_delta,len_x,len_freq_hz,sd_scale\n";
  auto expect_error = [&](const std::string& body, int line, const std::string& column) {
    std::ofstream(d / "interpolation.csv") << header << body;
    try {
      LoadCommittedCalibration(d.string());
      ADD_FAILURE() << "no error for " << body;
    } catch (const TableError& e) {
      EXPECT_EQ(e.file(), (d / "interpolation.csv").string());
      EXPECT_EQ(e.line(), line) << e.what();
      EXPECT_EQ(e.column(), column) << e.what();
    }
  };
  expect_error("1,0.2,1.5,0.2,0.3,4,1\n1,1.0,1.5,0.2,0.3,4,1\n1,1.8,1.5,0.2,-0.3,4,1\n", 4, "len_x");
  expect_error("1,0.2,1.5,0.2,0.3,4,1\n1,1.0,1.5,0.2,0.3,4,1\n", 3, "seed_type");         // a κ node missing
  expect_error("1,0.2,2.0,0.2,0.3,4,1\n1,1.0,2.0,0.2,0.3,4,1\n1,1.8,2.0,0.2,0.3,4,1\n", 2, "kernel_nu");
  expect_error("1,0.2,1.5,0.2,0.3,4,1\n1,1.0,1.5,0.2,0.3,4,1\n1,1.8,1.5,0.2,0.3,4x,1\n", 4, "len_freq_hz");
  expect_error("1,0.2,1.5,0.2,0.3,4,1\n1,1.0,1.5,0.2,0.3,5,1\n1,1.8,1.5,0.2,0.3,4,1\n", 3, "len_freq_hz");
  // Without interpolation.csv the global model serves off grid, as before.
  fs::remove(d / "interpolation.csv");
  std::string model;
  LoadCommittedCalibration(d.string()).Estimate(1, 10.5, 3.5, 3.3, &model);
  EXPECT_EQ(model, "global");
}

// A small real grid: the adversarial settings are the interpolation's
// estimate maxima (off the grid, inside the rectangle, apart), read at the
// held-out repeats; the gate figure covers them.
TEST(Calibrate, AdversarialOffGridSettingsAreTheEstimateMaxima) {
  CalibrationPlan plan = LoadCalibrationPlan(DataDir() + "/calibration/ci.toml");
  plan.seed_types = {1};
  plan.freqs_hz = {9, 11, 13};
  plan.amps_mm = {3, 5};
  plan.base.sma_g_cm2 = {0.2, 0.6, 1.0, 1.4, 1.8};
  plan.repeats = 2;
  plan.fit_repeats = 1;
  plan.offgrid_freqs_hz = {};
  plan.offgrid_amps_mm = {};
  plan.adversarial_settings = 3;
  CalibrateOptions o;
  o.jobs = 2;
  o.cache_dir = (Fresh("adv") / "cache").string();
  const CalibrationResult r = Calibrate(plan, o);
  ASSERT_EQ(r.interp.size(), 1u);
  ASSERT_FALSE(r.interp[0].empty());
  ASSERT_EQ(r.adversarial.size(), 3u);
  int adversarial_readings = 0;
  for (const Reading& x : r.readings) adversarial_readings += x.adversarial;
  EXPECT_EQ(adversarial_readings, 3 * 5);
  double mesh_max = 0;
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) {
      const double f = 9 + 0.1 * i, a = 3 + 0.05 * j;
      mesh_max = std::max(mesh_max, r.interp[0].ErrorEstimatePct(f, a, plan.base.sma_g_cm2));
    }
  EXPECT_NEAR(r.adversarial[0].estimate_pct, mesh_max, 1e-9 * mesh_max);  // the first is the global maximum
  double worst = 0;
  for (std::size_t i = 0; i < r.adversarial.size(); ++i) {
    const AdversarialSetting& a = r.adversarial[i];
    EXPECT_GE(a.f_hz, 9);
    EXPECT_LE(a.f_hz, 13);
    EXPECT_GE(a.amp_mm, 3);
    EXPECT_LE(a.amp_mm, 5);
    EXPECT_FALSE((a.f_hz == 9 || a.f_hz == 11 || a.f_hz == 13) && (a.amp_mm == 3 || a.amp_mm == 5));
    if (i > 0) {
      EXPECT_LE(a.estimate_pct, r.adversarial[i - 1].estimate_pct);
    }
    EXPECT_GT(a.max_error_pct, 0.0);
    worst = std::max(worst, a.max_error_pct);
    std::printf("adversarial %g Hz %g mm (G %.3f): estimate %.3f %%, interp %.3f %%, global %.3f %%\n", a.f_hz, a.amp_mm,
                a.gamma, a.estimate_pct, a.max_error_pct, a.global_max_error_pct);
  }
  EXPECT_EQ(r.adversarial_max_error_pct, worst);
  EXPECT_EQ(r.offgrid_max_error_pct, worst);  // no fixed off-grid settings here
  EXPECT_EQ(r.gate_error_pct, std::max(r.max_error_pct, worst));
  // Each interp error row has its global twin (same reading).
  int interp_rows = 0, global_rows = 0;
  for (const PointError& e : r.errors) {
    interp_rows += e.model == "interp";
    global_rows += e.model == "global";
  }
  EXPECT_EQ(interp_rows, 15);
  EXPECT_EQ(global_rows, 15);
}

}  // namespace
}  // namespace seedsim::calibration
