// The budget reproduces terms that are known: the combination rules on given
// rows, the part-tolerance figure from a given Monte Carlo summary, and, on a
// real small scene (real pipeline, ngspice, committed calibration report), a
// budget with no sensor noise (its noise row is exactly zero), with noise (the
// row is the sample sd of the readings), and one toleranced input, the supply,
// whose sensitivity is the bias stage's design equation (reading follows
// vref = VDD·rb2/(rb1 + rb2) = 0.6 VDD). Bad inputs name file, line and key.
#include "budget/budget.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include <gsl/gsl_cdf.h>

#include "budget/report.h"
#include "calibration/calibrate.h"
#include "testing/private_temp.h"

namespace seedsim::budget {
namespace {

const double kInf = std::numeric_limits<double>::infinity();

Row Contribution(const std::string& key, double pct, double dof) {
  Row r;
  r.key = key;
  r.u = pct;
  r.c = 1;
  r.contribution_pct = pct;
  r.dof = dof;
  return r;
}

TEST(BudgetCombine, RootSumOfSquaresAndCoverage) {
  // 3 and 4 with infinite ν: u_c = 5, k = 2 (JCGM 100 G.6.6), U = 10.
  const Combined c = Combine({Contribution("a", 3, kInf), Contribution("b", 4, kInf)});
  EXPECT_DOUBLE_EQ(c.u_c_pct, 5.0);
  EXPECT_TRUE(std::isinf(c.nu_eff));
  EXPECT_NEAR(c.k, 2.0, 1e-4);
  EXPECT_NEAR(c.U_pct, 10.0, 1e-3);
  EXPECT_EQ(c.dominant, "b");
  // A not-evaluated row adds nothing, whatever its figure.
  Row off = Contribution("c", 100, 1);
  off.evaluated = false;
  EXPECT_DOUBLE_EQ(Combine({Contribution("a", 3, kInf), Contribution("b", 4, kInf), off}).u_c_pct, 5.0);
}

TEST(BudgetCombine, WelchSatterthwaite) {
  // u1 = 3 (ν = 4), u2 = 4 (ν = ∞): ν_eff = 5⁴ / (3⁴ / 4) = 30.86; JCGM 100
  // Table G.2 gives k(95.45 %) = 2.09 at ν = 30 and 2.07 at ν = 35.
  const Combined c = Combine({Contribution("a", 3, 4), Contribution("b", 4, kInf)});
  EXPECT_NEAR(c.nu_eff, 625.0 / 20.25, 1e-9);
  EXPECT_GT(c.k, 2.07);
  EXPECT_LT(c.k, 2.09);
  // One component alone with ν = 4: ν_eff = 4, k(95.45 %) = 2.87 (Table G.2).
  EXPECT_NEAR(Combine({Contribution("a", 1, 4)}).k, 2.87, 0.005);
}

TEST(BudgetTolerance, FromMonteCarloSummary) {
  const std::string j = R"({"gum": {"factory": {"mc_sd_pct": 0.5, "type_a": {"u_pct": 0.3},
                              "budget": [{"u_y_pct": 0.3}, {"u_y_pct": 0.4}]}},
                            "modes": {"factory": {"evaluated": 101}}})";
  // Monte Carlo: √(0.5² − 0.3²) = 0.4 (the noise repeatability out), ν = 100.
  const ToleranceFigure mc = ToleranceFromSummary(j, "s.json", "factory", "monte_carlo");
  ASSERT_TRUE(mc.evaluated);
  EXPECT_NEAR(mc.u_pct, 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(mc.dof, 100);
  // GUM: √(0.3² + 0.4²) = 0.5, ν = ∞.
  const ToleranceFigure gum = ToleranceFromSummary(j, "s.json", "factory", "gum");
  EXPECT_NEAR(gum.u_pct, 0.5, 1e-12);
  EXPECT_TRUE(std::isinf(gum.dof));
  // An input with a row of its own in the budget (the supply) is not counted twice:
  // left out of the GUM rows, its GUM row taken out of the Monte Carlo sd.
  const std::string with_supply = R"({"gum": {"factory": {"mc_sd_pct": 0.5, "type_a": {"u_pct": 0.3},
                              "budget": [{"input": "r1", "u_y_pct": 0.3}, {"input": "vdd", "u_y_pct": 0.4}]}},
                            "modes": {"factory": {"evaluated": 101}}})";
  EXPECT_NEAR(ToleranceFromSummary(with_supply, "s.json", "factory", "gum", {"vdd"}).u_pct, 0.3, 1e-12);
  EXPECT_NEAR(ToleranceFromSummary(with_supply, "s.json", "factory", "monte_carlo", {"vdd"}).u_pct, 0.0, 1e-12);
  EXPECT_NE(ToleranceFromSummary(with_supply, "s.json", "factory", "gum", {"vdd"}).note.find("vdd"), std::string::npos);
  // No figures for the mode: not evaluated, said so.
  EXPECT_FALSE(ToleranceFromSummary(j, "s.json", "nominal", "monte_carlo").evaluated);
  // A missing figure names the file and the key.
  try {
    ToleranceFromSummary(R"({"gum": {"factory": {"type_a": {"u_pct": 0.3}}}})", "s.json", "factory", "monte_carlo");
    FAIL() << "no error";
  } catch (const calibration::TableError& e) {
    EXPECT_EQ(e.file(), "s.json");
    EXPECT_EQ(e.column(), "gum.factory.mc_sd_pct");
  }
}

std::string WriteScene(const std::string& name, const std::string& text) {
  const std::string path = (testutil::PrivateTemp() / name).string();
  std::ofstream(path) << text;
  return path;
}

const std::string kSource = SEEDSIM_SOURCE_DIR;

std::string SmallScene(double noise_v_per_sqrt_hz) {
  return "[scene]\nname = \"b\"\n[force]\nmodel = \"reduced\"\n[sensors]\nnoise_v_per_sqrt_hz = " +
         std::to_string(noise_v_per_sqrt_hz) +
         "\nnoise_bandwidth_hz = 500\n[circuit]\naverage_cycles = 8\n"
         "[budget]\ncalibration = \"" + kSource + "/reports/calibration\"\n"
         "seed_types = [1]\nfreqs_hz = [11]\namps_mm = [4]\nkappas = [1.0]\nnoise_repeats = 3\n"
         "averaging_time_s = 1.0\nmodes = [\"nominal\"]\n"
         "[budget.supply]\nelement = \"vdd\"\nnominal_v = 5.0\ntolerance_rel = 0.01\nsource = \"test\"\n";
}

TEST(BudgetRun, KnownTermsOnASmallScene) {
  BudgetOptions o;
  o.jobs = 2;
  o.cache_dir = "";
  // No sensor noise: readings differing only in their noise seed are equal.
  const BudgetPlan quiet = LoadBudgetPlan(WriteScene("quiet.toml", SmallScene(0.0)));
  const BudgetResult rq = ComputeBudget(quiet, o);
  ASSERT_EQ(rq.settings.size(), 1u);
  ASSERT_EQ(rq.settings[0].points.size(), 1u);
  const PointBudget& q = rq.settings[0].points[0];
  EXPECT_EQ(rq.readings, 3 + 2);
  EXPECT_EQ(q.inputs.cycles, 11);  // ⌈1 s × 11 Hz⌉
  const auto row = [](const PointBudget& p, const std::string& key) -> const Row& {
    for (const Row& r : p.rows)
      if (r.key == key) return r;
    throw std::runtime_error("no row " + key);
  };
  // Equal readings: their sd is zero up to the rounding of their mean (1e-16 V
  // here; sensor noise at the default density gives about 1e-5 V).
  EXPECT_LT(row(q, "noise").u, 1e-12);
  // The one toleranced input: u = 1 % of 5 V / √3 (uniform), and the reading
  // follows the bias reference 0.6 VDD (netlists/bias.cir).
  EXPECT_NEAR(row(q, "supply").u, 0.05 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(q.inputs.supply_c_v_per_v, 0.6, 0.006);
  // Its contribution in % of κ: c u through the curve's slope.
  const calibration::ModelChoice m =
      calibration::FitSetting(calibration::ParseReadingsCsv(calibration::ReadTableFile(kSource + "/reports/calibration/readings.csv")),
                              1, 11, 4, 2);
  const double slope = m.chosen().Slope(q.inputs.kappa_bed);
  EXPECT_NEAR(row(q, "supply").contribution_pct,
              0.6 * 0.05 / std::sqrt(3.0) / (slope * q.inputs.kappa_bed) * 100, 0.01 * row(q, "supply").contribution_pct);
  // The curve row is the calibration's prediction band (1 sd), ν = n − p.
  const double dof = m.chosen().n - m.chosen().degree - 1;
  EXPECT_NEAR(row(q, "curve").u, m.chosen().PredictionHalfWidth(q.inputs.kappa_bed) / gsl_cdf_tdist_Pinv(0.975, dof), 1e-15);
  EXPECT_EQ(row(q, "curve").dof, dof);
  // Not evaluated: no Monte Carlo summary, no temperature range.
  EXPECT_FALSE(row(q, "tolerance").evaluated);
  EXPECT_FALSE(row(q, "temperature").evaluated);
  // u_c² is the sum of the evaluated contributions².
  double ss = 0;
  for (const Row& r : q.rows)
    if (r.evaluated) ss += r.contribution_pct * r.contribution_pct;
  EXPECT_NEAR(q.combined.u_c_pct, std::sqrt(ss), 1e-12);

  // With sensor noise, the noise row is the sample sd of readings that differ
  // only in their noise seed (same force seed): > 0, ν = 2.
  const BudgetResult rn = ComputeBudget(LoadBudgetPlan(WriteScene("noisy.toml", SmallScene(20e-6))), o);
  const PointBudget& n = rn.settings[0].points[0];
  EXPECT_GT(row(n, "noise").u, 0.0);
  EXPECT_EQ(row(n, "noise").dof, 2);
  // The bed's term does not depend on the noise: the same averaging-study row.
  EXPECT_DOUBLE_EQ(row(n, "bed").u, row(q, "bed").u);

  // The report folder's files.
  const auto dir = testutil::PrivateTemp() / "out";
  std::filesystem::create_directories(dir);
  WriteBudgetOutputs(quiet, rq, dir.string());
  for (const char* f : {"budget.csv", "summary.json", "report.md", "contrib_seed1_nominal.svg", "expanded_seed1_nominal.svg"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir / f)) << f;
}

void ExpectSceneError(const std::string& text, int line, const std::string& key) {
  const std::string path = WriteScene("bad.toml", text);
  try {
    LoadBudgetPlan(path);
    FAIL() << "no error for " << key;
  } catch (const scene::SceneError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
  }
}

TEST(BudgetPlanErrors, NameFileLineAndKey) {
  const std::string head = "[scene]\nname = \"b\"\n[budget]\ncalibration = \"" + kSource + "/reports/calibration\"\n";
  ExpectSceneError(head + "kappas = \"one\"\n", 5, "budget.kappas");
  ExpectSceneError(head + "kappas = [1.0, -2]\n", 5, "budget.kappas");
  ExpectSceneError(head + "averaging_time = 2\n", 5, "budget.averaging_time");
  ExpectSceneError(head + "modes = [\"cheap\"]\n", 5, "budget.modes");
  ExpectSceneError("[scene]\nname = \"b\"\n[budget]\ncalibration = \"/nonexistent\"\n", 4, "budget.calibration");
  ExpectSceneError(head + "[budget.supply]\nelement = \"vdd\"\ntolerance_rel = 0.01\n", 5, "budget.supply.source");
  ExpectSceneError(head + "[budget.supply]\nelement = \"vdd; shell\"\ntolerance_rel = 0.01\nsource = \"x\"\n", 6,
                   "budget.supply.element");
  ExpectSceneError(head + "[budget.temperature]\nmin_c = 40\nmax_c = 0\n", 7, "budget.temperature.max_c");
  ExpectSceneError("[scene]\nname = \"b\"\n", 0, "budget");
}

TEST(BudgetPlanErrors, TablesNameFileLineAndColumn) {
  const std::string header =
      "seed_type,freq_hz,amp_mm,gamma,sma_g_cm2,pilot_records,pilot_cycles,cycle_scatter_rel,lag1_correlation,"
      "fixed_average_cycles,fixed_scatter_rel,scatter_budget_rel,cycles_for_budget,average_s_for_budget,"
      "min_cycles_for_budget\n";
  const std::string good = "1,11,4,1.9,1,3,126,0.01,0.1,8,0.003,0.003,1,0.1,1\n";
  EXPECT_EQ(calibration::ParseAveragingCsv(header + good, "a.csv").size(), 1u);
  try {
    calibration::ParseAveragingCsv(header + good + "1,11,4,1.9,1,3,126,abc,0.1,8,0.003,0.003,1,0.1,1\n", "a.csv");
    FAIL() << "no error";
  } catch (const calibration::TableError& e) {
    EXPECT_EQ(e.file(), "a.csv");
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.column(), "cycle_scatter_rel");
  }
  try {
    calibration::ParseReadingsCsv("seed_type,freq_hz\n1,11\n", "r.csv");
    FAIL() << "no error";
  } catch (const calibration::TableError& e) {
    EXPECT_EQ(e.file(), "r.csv");
    EXPECT_EQ(e.line(), 1);
    EXPECT_EQ(e.column(), "amp_mm");
  }
}

}  // namespace
}  // namespace seedsim::budget
