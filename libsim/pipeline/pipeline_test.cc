// The pipeline end to end on the real reduced force model, sensors and
// libngspice: what it runs, reuses and skips, and the physics of the reading.
#include "pipeline/pipeline.h"

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "circuit/chain.h"
#include "circuit/data_dir.h"
#include "circuit/reading.h"
#include "dem/clump.h"
#include "pipeline/content_cache.h"

namespace seedsim::pipeline {
namespace {

// Outputs in dir/out, caches in dir/cache.
seedsim::pipeline::Pipeline::Options DirOptions(const std::filesystem::path& dir) {
  seedsim::pipeline::Pipeline::Options o;
  o.out_dir = (dir / "out").string();
  o.cache_dir = (dir / "cache").string();
  return o;
}

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path d = seedsim::testutil::PrivateTemp() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

scene::Scene ReadingScene(double f, double a_mm, std::vector<double> sma) {
  scene::Scene s;
  s.name = "t";
  s.path = "(test)";
  s.freq_hz = f;
  s.amp_mm = a_mm;
  s.sma_g_cm2 = std::move(sma);
  return s;
}

std::map<std::string, std::string> Statuses(const PointResult& p) {
  std::map<std::string, std::string> m;
  for (const auto& st : p.stages) m[st.stage] = StageStatusName(st.status);
  return m;
}

TEST(Pipeline, ForceOnlySceneNeverStartsNgspice) {
  const fs::path dir = TempDir("force_only");
  scene::Scene s = ReadingScene(13.0, 5.0, {0.6});
  s.want_reading = false;
  s.want_force_csv = true;
  s.duration_s = 0.2;
  Pipeline pipe(DirOptions(dir));
  RunResult r = pipe.Run(s);
  ASSERT_EQ(r.points.size(), 1u);
  auto st = Statuses(r.points[0]);
  EXPECT_EQ(st["force"], "computed");
  EXPECT_EQ(st["sensors"], "skipped");
  EXPECT_EQ(st["circuit"], "skipped");
  EXPECT_EQ(st["measurement"], "skipped");
  EXPECT_FALSE(r.engine_started);
  ASSERT_EQ(r.points[0].files.size(), 1u);
  std::ifstream csv(r.points[0].files[0]);
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "t_s,floor_z_m,force_n,sensor_force_n");
}

// The bed holds whole seeds: its mass per area (the truth a reading is judged
// against) is the seed count times the seed mass over the patch, which is not
// the requested κ. A thin bed of the heavier-per-area seed #2 rounds to 30 seeds.
TEST(Pipeline, BedSmaIsWholeSeedsNotTheRequestedValue) {
  const fs::path dir = TempDir("bed_sma");
  scene::Scene s = ReadingScene(11.0, 4.0, {0.2, 1.0});
  s.seed_type = 2;
  s.want_reading = false;
  s.want_force_csv = true;
  s.duration_s = 0.2;
  RunResult r = Pipeline(DirOptions(dir)).Run(s);
  ASSERT_EQ(r.points.size(), 2u);
  const double patch_cm2 = s.patch_mm * s.patch_mm * 1e-2;
  for (const PointResult& p : r.points) {
    ASSERT_GT(p.seed_count, 0);
    const double expected = p.seed_count * dem::SeedType(2).Mass() * 1e3 / patch_cm2;  // g/cm²
    EXPECT_NEAR(p.sma_bed_g_cm2, expected, 1e-9 * expected) << "sma " << p.sma_g_cm2;
    // Whole seeds: within half a seed of the request.
    EXPECT_LE(std::fabs(p.sma_bed_g_cm2 - p.sma_g_cm2), 0.5 * dem::SeedType(2).Mass() * 1e3 / patch_cm2 + 1e-12);
  }
  // ... and at 0.2 g/cm² the rounding is more than 0.5 % of the request.
  EXPECT_GT(std::fabs(r.points[0].sma_bed_g_cm2 - 0.2) / 0.2, 0.005) << r.points[0].sma_bed_g_cm2;
}

TEST(Pipeline, ReusesWhatItComputedAndWritesOnlyWhatWasAsked) {
  const fs::path dir = TempDir("reuse");
  scene::Scene s = ReadingScene(11.0, 4.0, {1.0});
  Pipeline::Options o = DirOptions(dir);
  RunResult first = Pipeline(o).Run(s);
  auto st = Statuses(first.points[0]);
  EXPECT_EQ(st["force"], "computed");
  EXPECT_EQ(st["sensors"], "computed");
  EXPECT_EQ(st["circuit"], "computed");
  EXPECT_EQ(st["measurement"], "computed");
  EXPECT_EQ(st["outputs"], "skipped");          // a reading only: no waveform files
  EXPECT_TRUE(first.points[0].files.empty());
  ASSERT_TRUE(first.points[0].has_reading);
  EXPECT_TRUE(first.points[0].settled);

  // Same scene again: the circuit result is reused, so neither the force nor
  // the sensors are needed.
  RunResult second = Pipeline(o).Run(s);
  st = Statuses(second.points[0]);
  EXPECT_EQ(st["circuit"], "reused");
  EXPECT_EQ(st["force"], "skipped");
  EXPECT_EQ(st["sensors"], "skipped");
  EXPECT_FALSE(second.engine_started);
  EXPECT_EQ(second.points[0].reading_v, first.points[0].reading_v);  // bit-identical
  // The force figures come back with the reused circuit result (they were 0).
  EXPECT_GT(first.points[0].weight_n, 0.0);
  EXPECT_GT(first.points[0].seed_count, 0);
  EXPECT_EQ(second.points[0].weight_n, first.points[0].weight_n);
  EXPECT_EQ(second.points[0].mean_force_n, first.points[0].mean_force_n);
  EXPECT_EQ(second.points[0].seed_count, first.points[0].seed_count);

  // A sensor change: the force is reused from its cache, the circuit reruns.
  s.mismatch_sensitivity_rel = 0.01;
  RunResult third = Pipeline(o).Run(s);
  st = Statuses(third.points[0]);
  EXPECT_EQ(st["force"], "reused");
  EXPECT_EQ(st["sensors"], "computed");
  EXPECT_EQ(st["circuit"], "computed");
  EXPECT_NE(third.points[0].reading_v, first.points[0].reading_v);
}

TEST(Pipeline, CorruptCacheEntryIsRecomputedNotUsed) {
  const fs::path dir = TempDir("corrupt");
  scene::Scene s = ReadingScene(11.0, 4.0, {0.6});
  Pipeline::Options o = DirOptions(dir);
  RunResult first = Pipeline(o).Run(s);
  // Truncate every circuit entry.
  int truncated = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir / "cache" / "circuit")) {
    fs::resize_file(e.path(), fs::file_size(e.path()) / 2);
    ++truncated;
  }
  ASSERT_EQ(truncated, 1);
  RunResult second = Pipeline(o).Run(s);
  EXPECT_EQ(Statuses(second.points[0])["circuit"], "computed");
  EXPECT_NEAR(second.points[0].reading_v, first.points[0].reading_v, 1e-12);
}

TEST(Pipeline, ReadingRisesWithSmaAtEveryCornerAndZeroIsTheEmptyTray) {
  const fs::path dir = TempDir("corners");
  Pipeline pipe(DirOptions(dir));
  for (double f : {9.0, 13.0}) {
    for (double a : {3.0, 5.0}) {
      scene::Scene s = ReadingScene(f, a, {0.0, 0.2, 1.0, 1.8});
      RunResult r = pipe.Run(s);
      double previous = -1e9;
      for (const auto& p : r.points) {
        ASSERT_TRUE(p.has_reading);
        EXPECT_TRUE(p.settled) << "f=" << f << " A=" << a << " sma=" << p.sma_g_cm2;
        EXPECT_GT(p.reading_v, previous + 1e-3) << "f=" << f << " A=" << a << " sma=" << p.sma_g_cm2;
        previous = p.reading_v;
      }
      // κ = 0: matched sensors cancel the inertia force, so the reading is the
      // chain's output for no input at all.
      circuit::Chain chain;
      circuit::ReadingOptions ro;
      ro.freq_hz = f;
      spice::Waveform zero{0.0, 1.0 / s.sample_hz, std::vector<double>(std::size_t(7 * s.sample_hz / f), 0.0)};
      const double baseline = circuit::MeasureReading(chain, zero, zero, ro).reading_v;
      EXPECT_NEAR(r.points[0].reading_v, baseline, 2e-4) << "f=" << f << " A=" << a;
    }
  }
}

TEST(Pipeline, ResidualInertiaFollowsSensorMismatch) {
  const fs::path dir = TempDir("residual");
  Pipeline pipe(DirOptions(dir));
  const double f = 11.0, a_mm = 4.0;
  auto run = [&](double mismatch) {
    scene::Scene s = ReadingScene(f, a_mm, {1.0});
    s.want_spectra = true;
    s.mismatch_sensitivity_rel = mismatch;
    return pipe.Run(s).points.at(0);
  };
  const PointResult matched_point = run(0.0), one_point = run(0.01), two_point = run(0.02);
  ASSERT_TRUE(matched_point.spectra && one_point.spectra && two_point.spectra);
  const SpectraFigures &matched = *matched_point.spectra, &one = *one_point.spectra, &two = *two_point.spectra;
  // Matched: only the amplifier's own common-mode leakage remains.
  EXPECT_LT(matched.residual_inertia_rel, 0.01);
  // A sensitivity mismatch ε on sensor 2 leaves ε S m A ω² at the chain
  // input (the inertia force is far below the cantilever resonance), times the
  // difference amplifier's gain G (2, netlists/diffamp.cir: r2/r1).
  const double w = 2 * std::numbers::pi * f;
  const sensors::SensorParams p;
  const double expected = 2.0 * 0.01 * p.sensitivity_v_per_n * p.carried_mass_kg * a_mm * 1e-3 * w * w;
  EXPECT_NEAR(one.residual_inertia_v, expected, 0.1 * expected);
  EXPECT_NEAR(two.residual_inertia_v / one.residual_inertia_v, 2.0, 0.1);
  EXPECT_GT(one.residual_inertia_rel, 3 * matched.residual_inertia_rel);
  // The seed signal does not depend on the mismatch of the other sensor.
  EXPECT_NEAR(one.seed_signal_v, matched.seed_signal_v, 0.01 * matched.seed_signal_v);
  EXPECT_GT(matched.psi_deg, -180.0);
  EXPECT_LT(matched.psi_deg, 180.0);
}

TEST(Pipeline, EveryExampleSceneRuns) {
  const char* data = std::getenv("SEEDSIM_DATA_DIR");
  const fs::path scenes = fs::path(data ? data : ".") / "scenes";
  const fs::path dir = TempDir("examples");
  int n = 0;
  for (const auto& e : fs::directory_iterator(scenes)) {
    if (e.path().extension() != ".toml") continue;
    const scene::Scene s = scene::LoadScene(e.path().string());
    RunResult r = Pipeline(DirOptions(dir)).Run(s);
    ASSERT_EQ(r.points.size(), s.sma_g_cm2.size()) << e.path();
    for (const auto& p : r.points) {
      EXPECT_EQ(p.has_reading, s.want_reading) << e.path();
      if (p.has_reading) {
        EXPECT_TRUE(p.settled) << e.path() << " sma " << p.sma_g_cm2;
      }
      for (const auto& f : p.files) EXPECT_TRUE(fs::exists(f)) << f;
    }
    ++n;
  }
  EXPECT_GE(n, 4);
}

// Auto averaging on the real reduced model and ngspice: a thick bed at
// 11 Hz / 5 mm (Γ 2.43, κ 1.8) lands unevenly from cycle to cycle, a bed at
// 9 Hz / 3 mm (Γ 0.98) not at all (no flight). (At 13 Hz / 5 mm, κ 1.4, the
// fitted fluctuation needs more than the 256-cycle cap; the cap case below
// uses it.)
TEST(Pipeline, AutoAveragingPicksMoreCyclesForANoisierForceAndMeetsTheBudget) {
  const fs::path dir = TempDir("auto_avg");
  Pipeline pipe(DirOptions(dir));
  auto run = [&](double f, double a, double kappa, const std::string& averaging, int max_cycles = 256) {
    scene::Scene s = ReadingScene(f, a, {kappa});
    s.averaging = averaging;
    s.max_average_cycles = max_cycles;
    return pipe.Run(s).points.at(0);
  };
  const double noisy_f = 11.0, noisy_a = 5.0, noisy_k = 1.8;
  const PointResult calm = run(9.0, 3.0, 1.0, "auto"), noisy = run(noisy_f, noisy_a, noisy_k, "auto");
  for (const PointResult* p : {&calm, &noisy}) {
    EXPECT_EQ(p->averaging, "auto");
    // The pilot's cycles, not the record's: 128 less the first (the filter's
    // start) and the last (the trough windows start part-way into a cycle).
    EXPECT_GE(p->scatter_cycles, 125);
    EXPECT_TRUE(p->budget_met);
    EXPECT_LE(p->reading_scatter_rel, 0.003);
    EXPECT_GE(p->average_cycles, 4);  // never fewer than circuit.average_cycles
    EXPECT_NEAR(p->average_s, p->average_cycles / (p == &calm ? 9.0 : noisy_f), 1e-12);
    EXPECT_TRUE(p->settled);
    // The reading really averaged those cycles: the split reading runs the
    // block once after a warm-up cycle; shooting runs several blocks of them.
    if (p->reading_path == "split") {
      EXPECT_GE(p->cycles_simulated, p->average_cycles + 1);
    } else {
      EXPECT_GE(p->cycles_simulated, 3 * p->average_cycles);
    }
    EXPECT_EQ(p->reading_path, "split");  // the default, and the front end is linear here
  }
  EXPECT_GT(noisy.cycle_scatter_rel, 3 * calm.cycle_scatter_rel);
  EXPECT_GT(noisy.average_cycles, calm.average_cycles);
  // The fewest that meet the budget: one cycle fewer would not (above the minimum).
  ASSERT_GT(noisy.average_cycles, 4);
  analysis::CycleScatter sc;
  sc.cycles = noisy.scatter_cycles;
  sc.cycle_rel = noisy.cycle_scatter_rel;
  sc.lag1_correlation = noisy.scatter_lag1;
  EXPECT_GT(sc.RelativeScatter(noisy.average_cycles - 1), 0.003);
  EXPECT_NEAR(sc.RelativeScatter(noisy.average_cycles), noisy.reading_scatter_rel, 1e-15);
  // Fixed mode at the same setting averages its 4 cycles.
  const PointResult fixed = run(noisy_f, noisy_a, noisy_k, "fixed");
  EXPECT_EQ(fixed.averaging, "fixed");
  EXPECT_EQ(fixed.average_cycles, 4);
  EXPECT_NE(fixed.reading_v, noisy.reading_v);
  // A cap below what the budget needs: the cap, and the miss is reported.
  const PointResult capped = run(13.0, 5.0, 1.4, "auto", 6);
  EXPECT_EQ(capped.average_cycles, 6);
  EXPECT_FALSE(capped.budget_met);
  EXPECT_GT(capped.reading_scatter_rel, 0.003);
  ASSERT_FALSE(capped.warnings.empty());
  EXPECT_NE(capped.warnings.back().find("max_average_cycles"), std::string::npos);
}

TEST(Pipeline, AutoAveragingIsReproducibleAndReusedFromTheCache) {
  // 11 Hz / 5 mm (Γ 2.43), κ 1.8: the budget needs more than the minimum and
  // less than the cap, so a tighter budget must change the choice. (At 13 Hz /
  // 5 mm, κ 1.4, the fitted fluctuation needs the cap at either budget.)
  scene::Scene s = ReadingScene(11.0, 5.0, {0.6, 1.8});
  s.averaging = "auto";
  s.force_seed = 7;
  const fs::path d1 = TempDir("auto_rep1"), d2 = TempDir("auto_rep2");
  const RunResult a = Pipeline(DirOptions(d1)).Run(s);
  const RunResult b = Pipeline(DirOptions(d2)).Run(s);  // a cache of its own: computed again
  const RunResult c = Pipeline(DirOptions(d1)).Run(s);  // the first cache: reused
  ASSERT_EQ(a.points.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(Statuses(b.points[i])["circuit"], "computed");
    EXPECT_EQ(Statuses(c.points[i])["circuit"], "reused");
    for (const RunResult* r : {&b, &c}) {
      EXPECT_EQ(r->points[i].average_cycles, a.points[i].average_cycles);
      EXPECT_EQ(r->points[i].reading_v, a.points[i].reading_v);  // bit-identical
      EXPECT_EQ(r->points[i].cycle_scatter_rel, a.points[i].cycle_scatter_rel);
      EXPECT_EQ(r->points[i].reading_scatter_rel, a.points[i].reading_scatter_rel);
      EXPECT_EQ(r->points[i].budget_met, a.points[i].budget_met);
    }
  }
  // A budget change changes the choice, so it is part of the circuit key.
  s.scatter_budget_rel = 0.002;
  const RunResult tight = Pipeline(DirOptions(d1)).Run(s);
  EXPECT_EQ(Statuses(tight.points[1])["circuit"], "computed");
  std::printf("kappa 1.8: %d cycles at budget 0.3 %%, %d at 0.2 %% (cap %d)\n", a.points[1].average_cycles,
              tight.points[1].average_cycles, s.max_average_cycles);
  EXPECT_LT(tight.points[1].average_cycles, s.max_average_cycles);
  EXPECT_GT(tight.points[1].average_cycles, a.points[1].average_cycles);
  EXPECT_EQ(Pipeline::AutoAverageCycles(Pipeline(DirOptions(d1)).PilotScatter(s, 1.8), s),
            tight.points[1].average_cycles);
}

TEST(Pipeline, AutoAveragingRefusesAFixedForceDuration) {
  const fs::path dir = TempDir("auto_duration");
  const scene::Scene s = scene::ParseScene("[circuit]\naveraging = \"auto\"\n[force]\nduration_s = 2.0\n", "auto.toml");
  try {
    Pipeline(DirOptions(dir)).Run(s);
    ADD_FAILURE() << "no error";
  } catch (const scene::SceneError& e) {
    EXPECT_EQ(e.key(), "force.duration_s");
    EXPECT_EQ(e.line(), 4);
    EXPECT_NE(std::string(e.what()).find("auto.toml:4: key 'force.duration_s'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("circuit.averaging"), std::string::npos) << e.what();
  }
}

TEST(Pipeline, ASkippingBedReadingAveragesLongerAndReadsTheTransfer) {
  // 12 Hz / 5 mm, seed type 1: params_transfer.json has a momentum transfer
  // at κ 1.8 (fitted to 64-cycle full-DEM readings), none at κ 1.0. With
  // fixed averaging the κ 1.8 reading averages circuit.skipping_bed_average_cycles
  // and reads above the expected force's (by 20.5 mV in the fit, over four
  // seeds); κ 1.0 and the committed table keep the scene's cycles.
  const fs::path dir = TempDir("skipping_bed");
  scene::Scene s = ReadingScene(12.0, 5.0, {1.0, 1.8});
  Pipeline::Options with = DirOptions(dir), without = DirOptions(dir);
  with.reduced_params_path = circuit::DataPath("models/reduced/params_transfer.json");
  const RunResult t = Pipeline(with).Run(s), e = Pipeline(without).Run(s);
  EXPECT_EQ(t.points[0].average_cycles, s.average_cycles);
  EXPECT_EQ(t.points[1].average_cycles, 64);
  EXPECT_EQ(e.points[1].average_cycles, s.average_cycles);
  EXPECT_NEAR(t.points[0].reading_v, e.points[0].reading_v, 1e-9);  // no transfer at κ 1.0: the same record
  const double lift_v = t.points[1].reading_v - e.points[1].reading_v;
  std::printf("transfer lifts the kappa 1.8 reading by %.2f mV\n", lift_v * 1e3);
  EXPECT_GT(lift_v, 0.005);
  EXPECT_LT(lift_v, 0.05);
  s.skipping_bed_average_cycles = 0;  // rule off
  EXPECT_EQ(Pipeline(with).Run(s).points[1].average_cycles, s.average_cycles);
}

TEST(Pipeline, MissingNetlistIsASceneError) {
  scene::Scene s = ReadingScene(11.0, 4.0, {1.0});
  s.bench_netlist = "netlists/no_such_bench.cir";
  const fs::path dir = TempDir("missing");
  try {
    Pipeline(DirOptions(dir)).Run(s);
    ADD_FAILURE() << "no error";
  } catch (const scene::SceneError& e) {
    EXPECT_EQ(e.key(), "circuit.bench_netlist");
    EXPECT_NE(std::string(e.what()).find("no_such_bench.cir"), std::string::npos);
  }
}

}  // namespace
}  // namespace seedsim::pipeline
