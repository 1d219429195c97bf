// End-to-end validation (issue 10, item 4): readings driven by the full DEM
// (not the reduced model the calibration was built from) at held-out
// settings across Γ, inverted through the committed tables
// (calibration/*.csv) exactly as `seedsim measure --force-model full` does.
//
// The instrument promises 3.5 % of reading; the aim is 1.5 %. The test
// asserts the aim and prints every figure (setting, Γ, seed, averaging,
// error, and whether it meets the aim).
//
// Built twice from this file: fidelity_test (label `fidelity`, in the default
// ctest set: three off-grid settings, one seed, the calibration's 8-cycle average) and
// fidelity_long_test (label `fidelity_long`, excluded from CI:
// seven settings over Γ 0.98..3.4, three seeds, 8- and 32-cycle averages).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"

namespace seedsim::calibration {
namespace {

constexpr double kPromisePct = 3.5;  // the instrument's promise, % of reading
constexpr double kAimPct = 1.5;      // issue 10's aim
#ifdef SEEDSIM_FIDELITY_LONG
#define kTestName "fidelity_long_test"
#else
#define kTestName "fidelity_test"
#endif

std::string DataDir() {
  const char* d = std::getenv("SEEDSIM_DATA_DIR");
  return d ? d : ".";
}

struct Case {
  int seed_type;
  double f_hz, amp_mm, kappa;
  std::uint64_t seed;
  int average_cycles;
  double patch_mm = 20;  // the DEM's periodic patch (bed.patch_mm)
};

struct Outcome {
  double reading_v = 0, kappa_hat = 0, error_pct = 0, wall_s = 0;
  double kappa_bed = 0;  // the bed's actual mass per area (whole seeds), the truth
  int average_cycles = 0;  // what the reading averaged (circuit.skipping_bed_average_cycles may raise it)
  std::string model;
  bool settled = false;
};

Outcome Measure(const CommittedCalibration& cal, const Case& c) {
  scene::Scene s = scene::LoadScene(DataDir() + "/calibration/default.toml");
  s.force_model = "full";
  s.average_cycles = c.average_cycles;
  s.patch_mm = c.patch_mm;
  // As `seedsim measure` draws them: force seed = --seed, noise seed = --seed + 1000003.
  const Reading r{c.seed_type, c.f_hz, c.amp_mm, c.kappa, 0, false, c.seed, c.seed + 1000003};
  pipeline::Pipeline::Options po;
  po.out_dir = "";
  po.cache_dir = "";  // every full-DEM run is made here, none reused
  pipeline::Pipeline pipe(po);
  const auto t0 = std::chrono::steady_clock::now();
  const pipeline::PointResult p = pipe.Run(ReadingScene(s, r)).points.at(0);
  Outcome o;
  o.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.reading_v = p.reading_v;
  o.settled = p.settled;
  o.average_cycles = p.average_cycles;
  o.kappa_hat = cal.Estimate(c.seed_type, c.f_hz, c.amp_mm, p.reading_v, &o.model);
  // Against the bed's actual mass per area (whole seeds), as the calibration is.
  EXPECT_GT(p.sma_bed_g_cm2, 0.0);
  const double truth = p.sma_bed_g_cm2 > 0 ? p.sma_bed_g_cm2 : c.kappa;
  o.kappa_bed = truth;
  o.error_pct = (o.kappa_hat - truth) / truth * 100.0;
  return o;
}

// Writes `text` to $SEEDSIM_FIDELITY_OUT/name when that folder is given
// (.ci/run and the committed reports/fidelity/ use it); else nothing.
void WriteOut(const std::string& name, const std::string& text) {
  const char* dir = std::getenv("SEEDSIM_FIDELITY_OUT");
  if (!dir || !*dir) return;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  std::ofstream f(std::filesystem::path(dir) / name);
  f << text;
  EXPECT_TRUE(f.good()) << "cannot write " << dir << "/" << name;
}

void RunCases(const std::vector<Case>& cases) {
  const CommittedCalibration cal = LoadCommittedCalibration(DataDir() + "/calibration");
  std::string md =
      "| seed | f (Hz) | A (mm) | Γ | κ asked (g/cm²) | κ bed (g/cm²) | patch (mm) | force seed | averaged cycles | model | "
      "reading (V) | κ̂ (g/cm²) | error, % of reading | ≤ 1.5 % | wall (s) |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|---:|\n";
  std::string csv =
      "seed_type,freq_hz,amp_mm,gamma,sma_g_cm2,sma_bed_g_cm2,force_seed,average_cycles,calibration_model,reading_v,"
      "sma_estimate_g_cm2,error_pct,wall_s,patch_mm\n";
  std::printf("%s", md.c_str());
  double worst = 0;
  for (const Case& c : cases) {
    const Outcome o = Measure(cal, c);
    char row[512];
    std::snprintf(row, sizeof row, "| #%d | %g | %g | %.3f | %g | %.4f | %g | %llu | %d | %s | %.6f | %.4f | %+.3f | %s | %.1f |\n",
                  c.seed_type, c.f_hz, c.amp_mm, PeakAcceleration(c.f_hz, c.amp_mm), c.kappa, o.kappa_bed, c.patch_mm,
                  static_cast<unsigned long long>(c.seed), o.average_cycles, o.model.c_str(), o.reading_v, o.kappa_hat,
                  o.error_pct, std::fabs(o.error_pct) <= kAimPct ? "yes" : "no", o.wall_s);
    std::printf("%s", row);
    md += row;
    std::snprintf(row, sizeof row, "%d,%g,%g,%.6g,%g,%.8g,%llu,%d,%s,%.9g,%.8g,%.6g,%.3f,%g\n", c.seed_type, c.f_hz,
                  c.amp_mm, PeakAcceleration(c.f_hz, c.amp_mm), c.kappa, o.kappa_bed, static_cast<unsigned long long>(c.seed),
                  o.average_cycles, o.model.c_str(), o.reading_v, o.kappa_hat, o.error_pct, o.wall_s, c.patch_mm);
    csv += row;
    std::fflush(stdout);
    EXPECT_TRUE(o.settled) << "reading did not settle";
    EXPECT_LE(std::fabs(o.error_pct), kAimPct)
        << "seed #" << c.seed_type << " " << c.f_hz << " Hz " << c.amp_mm << " mm seed " << c.seed << ": full-DEM reading "
        << o.reading_v << " V inverts to " << o.kappa_hat << " g/cm2 (true " << c.kappa << ")";
    worst = std::max(worst, std::fabs(o.error_pct));
  }
  char line[200];
  std::snprintf(line, sizeof line, "worst |error| %.3f %% of reading: %s the 3.5 %% promise, %s the 1.5 %% aim\n", worst,
                worst <= kPromisePct ? "meets" : "misses", worst <= kAimPct ? "meets" : "misses");
  std::printf("%s", line);
  WriteOut("fidelity.md",
           "# Full-DEM readings through the committed calibration tables\n\n"
           "Readings driven by the full DEM (not the reduced model the tables were built from), inverted exactly as "
           "`seedsim measure --force-model full` does; the error is against the bed's actual mass per area (whole "
           "seeds). Written by the ctest `" kTestName "` with SEEDSIM_FIDELITY_OUT set (wall times depend on the "
           "machine and its load).\n\n" +
               md + "\n" + line);
  WriteOut("fidelity.csv", csv);
}

#ifndef SEEDSIM_FIDELITY_LONG
// Short (CI): three held-out settings (off the calibration grid, so through
// the curve interpolation), Γ 1.55, 2.83 and 3.23, one force seed, 8 cycles.
// At Γ 3.23 the bed lands at the tray's phase 0: before the reading's block
// started in the flight phase (pipeline/reading_block.h) this reading erred
// by −5.9 %.
TEST(Fidelity, FullDemReadingsThroughTheCommittedTables) {
  RunCases({{1, 10.5, 3.5, 1.0, 7, 8}, {1, 12.5, 4.5, 1.0, 7, 8}, {1, 12.8, 4.9, 1.0, 7, 8}});
}
#else
// Long (local, label fidelity_long): settings across Γ 0.98..3.4 (off the
// calibration grid but for 9/3, 11/4 and 13/5, the grid's corners and
// centre), three seeds, the calibration's 8-cycle average and a 32-cycle
// one; then thick beds at high Γ on the 60 mm patch they need
// (dem::SmallPatchNote; about 25 min of one core each).
TEST(FidelityLong, FullDemReadingsAcrossGamma) {
  std::vector<Case> cases;
  const double settings[][2] = {{9, 3}, {9.6, 3.2}, {10.5, 3.5}, {11, 4}, {12.5, 4.5}, {12.8, 4.9}, {13, 5}};
  for (int cycles : {8, 32})
    for (const auto& st : settings)
      for (std::uint64_t seed : {1, 2, 3}) cases.push_back({1, st[0], st[1], 1.0, seed, cycles});
  for (const Case& thick : {Case{1, 12.5, 5, 1.6, 2, 32, 60}, Case{1, 13, 5, 1.8, 2, 32, 60}, Case{2, 12, 5, 1.8, 2, 32, 60},
                            Case{2, 13, 5, 1.8, 2, 32, 60}})
    cases.push_back(thick);
  RunCases(cases);
}
#endif

}  // namespace
}  // namespace seedsim::calibration
