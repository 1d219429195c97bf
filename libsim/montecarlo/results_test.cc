// The statistics of a Monte Carlo result on records whose errors are known
// functions of the drawn inputs (no simulation): Wilson interval,
// percentiles, contribution ranking, GUM budget and its JCGM 101 check.
#include "montecarlo/results.h"

#include "montecarlo/gum_repeatability.h"
#include "montecarlo/testdata/golden_records.h"

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>

#include <stdlib.h>

namespace seedsim::montecarlo {

namespace {
using seedsim::testutil::PrivateTemp;

const std::string kScene = std::string(SEEDSIM_SOURCE_DIR) + "/libsim/montecarlo/testdata/small.toml";

// A run where the error at the (only) validation point is y = f(inputs).
nlohmann::json Synthetic(const MonteCarloPlan& plan, int n, double (*f)(const MonteCarloPlan&, const std::vector<double>&),
                         const std::string& dir) {
  std::vector<SampleRecord> mc, gum;
  for (int i = 0; i < n; ++i) {
    SampleRecord r;
    r.index = i;
    r.values = DrawSample(plan, 3, std::uint64_t(i), std::uint64_t(n));
    r.readings_v.assign(plan.points.size(), 3.0);
    const double y = f(plan, r.values);
    r.err_nominal_pct = {y};
    r.err_factory_pct = {0.5 * y};
    r.worst_nominal_pct = std::fabs(y);
    r.worst_factory_pct = std::fabs(0.5 * y);
    mc.push_back(r);
  }
  for (int t = 0; t < GumTaskCount(plan); ++t) {
    SampleRecord r;
    r.index = t;
    r.values = GumTaskValues(plan, t);
    const double y = f(plan, r.values);
    r.err_nominal_pct = {y};
    r.err_factory_pct = {0.5 * y};
    gum.push_back(r);
  }
  return WriteResults(plan, {3, std::uint64_t(n), "lhs", 0.0}, mc, gum, dir);
}

MonteCarloPlan PlanWithGum() {
  std::string text;
  {
    std::ifstream in(kScene);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  text.replace(text.find("gum = false"), 11, "gum = true");
  const auto path = PrivateTemp() / "scene.toml";
  std::ofstream(path) << text;
  return LoadMonteCarloPlan(path.string());
}
}  // namespace

TEST(Results, WilsonAndPercentiles) {
  const WilsonInterval w = Wilson(10, 10);
  EXPECT_NEAR(w.lo, 0.7225, 1e-4);  // 10/10: the interval still admits 72 %
  EXPECT_DOUBLE_EQ(w.hi, 1.0);
  const WilsonInterval h = Wilson(50, 100);
  EXPECT_NEAR(h.lo, 0.4038, 1e-4);
  EXPECT_NEAR(h.hi, 0.5962, 1e-4);
  EXPECT_DOUBLE_EQ(Percentile({3, 1, 2}, 50), 2.0);
  EXPECT_DOUBLE_EQ(Percentile({0, 10}, 95), 9.5);
}

TEST(Results, NormalDominatedBudgetIsValidatedAndRanked) {
  const MonteCarloPlan plan = PlanWithGum();
  const auto dir = PrivateTemp() / "normal";
  // The op-amp offset (index 2, V) dominates: 1 mV -> 1 %; the rf resistor adds a little.
  auto f = [](const MonteCarloPlan& p, const std::vector<double>& v) {
    return 1000.0 * v[2] + 2.0 * (v[1] / p.tolerances[1].nominal - 1.0) * 100.0 * 0.1;
  };
  const nlohmann::json s = Synthetic(plan, 40000, f, dir.string());
  const auto& g = s["gum"]["nominal"];
  const double u_vos = plan.tolerances[2].StandardUncertaintySi(plan.lots) * 1000.0;
  const double u_rf = plan.tolerances[1].StandardUncertaintySi(plan.lots) / plan.tolerances[1].nominal * 20.0;
  EXPECT_NEAR(g["u_c_pct"].get<double>(), std::hypot(u_vos, u_rf), 1e-9);
  EXPECT_NEAR(g["mc_sd_pct"].get<double>(), g["u_c_pct"].get<double>(), 0.03 * g["u_c_pct"].get<double>());
  EXPECT_TRUE(g["validated"].get<bool>()) << g.dump();
  EXPECT_EQ(g["jcgm101"], "validated");
  EXPECT_EQ(s["modes"]["nominal"]["contributions"][0]["input"], "v.xchain.xdiff.xu1.vos");
  EXPECT_EQ(s["samples"], 40000);
  EXPECT_TRUE(std::filesystem::exists(dir / "report.md"));
  EXPECT_TRUE(std::filesystem::exists(dir / "tornado_factory.svg"));
  std::filesystem::remove_all(dir);
}

TEST(Results, ShortRunIsInconclusive) {
  const MonteCarloPlan plan = PlanWithGum();
  const auto dir = PrivateTemp() / "short";
  auto f = [](const MonteCarloPlan&, const std::vector<double>& v) { return 1000.0 * v[2]; };
  const nlohmann::json s = Synthetic(plan, 40, f, dir.string());
  EXPECT_EQ(s["gum"]["nominal"]["jcgm101"], "inconclusive");
  std::filesystem::remove_all(dir);
}

TEST(Results, UniformDominatedBudgetIsFlagged) {
  const MonteCarloPlan plan = PlanWithGum();
  const auto dir = PrivateTemp() / "uniform";
  // Only the sensor mismatch (uniform +-1 %) matters: the MC 95 % interval is
  // +-0.95 tol, the GUM one +-1.96 tol/sqrt(3) = +-1.13 tol: JCGM 101 rejects it.
  auto f = [](const MonteCarloPlan&, const std::vector<double>& v) { return 300.0 * v[3]; };
  const nlohmann::json s = Synthetic(plan, 4000, f, dir.string());
  EXPECT_FALSE(s["gum"]["nominal"]["validated"].get<bool>());
  EXPECT_EQ(s["gum"]["nominal"]["jcgm101"], "not validated");
  EXPECT_NEAR(s["gum"]["nominal"]["mc_high_pct"].get<double>(), 0.95 * 3.0, 0.02);
  EXPECT_NEAR(s["yield_pct"].get<double>(), 100.0, 1e-9);  // |y| <= 3 % < 3.5 %
  // Order-statistic interval of p95 around the sample p95, the yield curve ending at 100 %.
  const auto& mn = s["modes"]["nominal"];
  EXPECT_LE(mn["error_p95_ci95_pct"][0].get<double>(), mn["error_p95_pct"].get<double>());
  EXPECT_GE(mn["error_p95_ci95_pct"][1].get<double>(), mn["error_p95_pct"].get<double>());
  EXPECT_DOUBLE_EQ(mn["yield_vs_spec_pct"].back()[1].get<double>(), 100.0);
  std::ifstream md(dir / "report.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("GUM NOT validated"), std::string::npos);
  std::filesystem::remove_all(dir);
}

namespace {
std::filesystem::path PrivateDir() {
  std::string t = (std::filesystem::temp_directory_path() / "seedsim-results-XXXXXX").string();
  if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed");
  return t;
}
std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
}  // namespace

TEST(Results, SharesAddUpToR2AndZeroEffectGetsNothing) {
  const MonteCarloPlan plan = PlanWithGum();
  const auto dir = PrivateDir();
  // Offset (index 2) and rf (index 1, on the reel lot) matter; r1 (index 0) has no effect.
  auto f = [](const MonteCarloPlan& p, const std::vector<double>& v) {
    return 1000.0 * v[2] - 50.0 * (v[1] / p.tolerances[1].nominal - 1.0) * 100.0;
  };
  const nlohmann::json s = Synthetic(plan, 2000, f, (dir / "out").string());
  const auto& m = s["modes"]["nominal"];
  ASSERT_TRUE(m["contribution_supported"].get<bool>()) << m["contribution_method"];
  const double r2 = m["regression_r2"].get<double>();
  EXPECT_NEAR(r2, 1.0, 1e-9);  // linear in the inputs
  EXPECT_NEAR(m["contribution_share_sum"].get<double>(), r2, 1e-12);
  const double floor_share = m["contribution_noise_floor_share"].get<double>();
  EXPECT_DOUBLE_EQ(floor_share, 1.0 / 1999.0);
  std::map<std::string, double> share, sign;
  for (const auto& c : m["contributions"]) {
    share[c["input"]] = c["share_of_variance"].get<double>();
    sign[c["input"]] = c["signed_share"].get<double>();
  }
  EXPECT_LT(share["r.xchain.xdiff.r1"], 3 * floor_share);
  EXPECT_LT(share["diode.is"], 3 * floor_share);
  // Known shares: variances of the two terms (the lot adds to rf's deviation).
  const double u_vos = plan.tolerances[2].StandardUncertaintySi(plan.lots) * 1000.0;
  const double u_rf = plan.tolerances[1].StandardUncertaintySi(plan.lots) / plan.tolerances[1].nominal * 5000.0;
  EXPECT_NEAR(share["v.xchain.xdiff.xu1.vos"], u_vos * u_vos / (u_vos * u_vos + u_rf * u_rf), 0.02);
  EXPECT_LT(sign["r.xchain.xbias.rf"], 0);  // the error falls as rf grows
  // The surrogate (exact here: y is linear) reproduces the direct yield within its sampling error.
  ASSERT_TRUE(m["surrogate"]["available"].get<bool>()) << m["surrogate"];
  EXPECT_LT(m["surrogate"]["max_rms_loo_pct"].get<double>(), 1e-6);
  EXPECT_NEAR(m["surrogate"]["yield_pct"].get<double>(), m["yield_pct"].get<double>(), 3.0);
  EXPECT_GT(sign["v.xchain.xdiff.xu1.vos"], 0);
  ASSERT_EQ(m["contribution_sets"].size(), 1u);  // lot reel: rf only
  EXPECT_EQ(m["contribution_sets"][0]["set"], "lot reel");
  EXPECT_DOUBLE_EQ(m["contribution_sets"][0]["share_of_variance"].get<double>(), share["r.xchain.xbias.rf"]);
  std::filesystem::remove_all(dir);
}

TEST(Results, TooFewSamplesFallBackToTheGumRanking) {
  const MonteCarloPlan plan = PlanWithGum();
  const auto dir = PrivateDir();
  auto f = [](const MonteCarloPlan&, const std::vector<double>& v) { return 1000.0 * v[2]; };
  const std::size_t n = plan.tolerances.size() + 9;  // one short of inputs + 10
  const nlohmann::json s = Synthetic(plan, int(n), f, (dir / "out").string());
  const auto& m = s["modes"]["nominal"];
  EXPECT_FALSE(m["contribution_supported"].get<bool>());
  EXPECT_NE(m["contribution_method"].get<std::string>().find("too few"), std::string::npos);
  const std::string md = Slurp(dir / "out" / "report.md");
  EXPECT_NE(md.find("GUM budget's instead"), std::string::npos);
  EXPECT_NE(md.find("| 1 | v.xchain.xdiff.xu1.vos | +100.0 % |"), std::string::npos) << md;
  std::filesystem::remove_all(dir);
}

TEST(Results, GumTypeARepeatabilityMakesGumAndMonteCarloCompareTheSameQuantity) {
  const MonteCarloPlan plan = PlanWithGum();
  ASSERT_EQ(GumTaskCount(plan), GumFirstRepeatTask(plan) + GumRepeatCount(plan));
  ASSERT_GE(GumRepeatCount(plan), 2);
  EXPECT_EQ(GumTaskNoiseIndex(plan, 0), kGumNoiseIndex);
  EXPECT_NE(GumTaskNoiseIndex(plan, GumFirstRepeatTask(plan)), GumTaskNoiseIndex(plan, GumFirstRepeatTask(plan) + 1));
  EXPECT_EQ(GumTaskValues(plan, GumFirstRepeatTask(plan)), GumTaskValues(plan, 0));  // repeats: the nominal instrument
  const auto dir = PrivateDir();
  // y = 1000·vos + sensor noise of sd sigma in every Monte Carlo sample (own noise seed).
  const double sigma = 0.8;
  auto noise = [](std::uint64_t i) { return NormalQuantile(CounterUniform(77, i, 1)); };
  std::vector<SampleRecord> mc, gum;
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    SampleRecord r;
    r.index = i;
    r.values = DrawSample(plan, 3, std::uint64_t(i), std::uint64_t(n));
    const double y = 1000.0 * r.values[2] + sigma * noise(std::uint64_t(i));
    r.readings_v.assign(plan.points.size(), 3.0);
    r.err_nominal_pct = {y};
    r.err_factory_pct = {y};
    r.worst_nominal_pct = r.worst_factory_pct = std::fabs(y);
    mc.push_back(r);
  }
  const int first = GumFirstRepeatTask(plan), reps = GumRepeatCount(plan);
  for (int t = 0; t < GumTaskCount(plan); ++t) {
    SampleRecord r;
    r.index = t;
    r.values = GumTaskValues(plan, t);
    double y = 1000.0 * r.values[2];
    // Repeats: offsets with sample sd exactly sigma.
    if (t >= first) y += sigma * (double(t - first) - 0.5 * (reps - 1)) / std::sqrt(double(reps) * (reps + 1) / 12.0);
    r.err_nominal_pct = {y};
    r.err_factory_pct = {y};
    r.readings_v.assign(plan.points.size(), 3.0 + 1e-3 * 1000.0 * r.values[2]);  // only vos moves the reading
    gum.push_back(r);
  }
  const nlohmann::json s = WriteResults(plan, {3, std::uint64_t(n), "lhs", 0.0}, mc, gum, (dir / "out").string());
  const auto& g = s["gum"]["nominal"];
  const double u_b = plan.tolerances[2].StandardUncertaintySi(plan.lots) * 1000.0;
  EXPECT_NEAR(g["type_a"]["u_pct"].get<double>(), sigma, 1e-12);
  EXPECT_EQ(g["type_a"]["dof"].get<int>(), reps - 1);
  const double uc = g["u_c_pct"].get<double>();
  EXPECT_NEAR(uc, std::hypot(u_b, sigma), 1e-9);
  const double nu = g["nu_eff"].get<double>();
  EXPECT_NEAR(nu, (reps - 1) * std::pow(uc / sigma, 4), 1e-9);
  EXPECT_GT(g["k"].get<double>(), 1.96);
  EXPECT_NEAR(g["U95_pct"].get<double>(), g["k"].get<double>() * uc, 1e-12);
  // The Monte Carlo spread now matches the budget (without Type A it would be u_b alone).
  EXPECT_NEAR(g["mc_sd_pct"].get<double>(), uc, 0.02 * uc);
  EXPECT_GT(std::fabs(g["mc_sd_pct"].get<double>() - u_b), 0.1 * uc);
  // Floor flags: r1 moved no reading, vos did.
  for (const auto& row : g["budget"]) {
    if (row["input"] == "r.xchain.xdiff.r1") EXPECT_TRUE(row["below_numerical_floor"].get<bool>());
    if (row["input"] == "v.xchain.xdiff.xu1.vos") EXPECT_FALSE(row["below_numerical_floor"].get<bool>());
  }
  EXPECT_EQ(g["rows_below_floor"].get<int>(), int(plan.tolerances.size()) - 1);
  const std::string md = Slurp(dir / "out" / "report.md");
  EXPECT_NE(md.find("sensor-noise repeatability"), std::string::npos);
  EXPECT_NE(md.find("below the numerical floor"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace seedsim::montecarlo

namespace seedsim::montecarlo {

// The split writers write what WriteResults wrote before statistics and
// writers were split: the goldens in testdata/results_golden/ came from the
// old code on the same records (testdata/golden_records.h). Deliberate
// changes: report.md links yield_vs_spec.svg; the SVGs are new (not compared);
// the capped linear corner (infeasible with lots) left the report (edited in
// the goldens: "## Worst sampled instruments" keeps the sampled table); the
// worst case by optimisation and yield against spec (worst_case.h, tested in
// worst_case_test) are new sections before "Files:", cut here; nu_eff's last
// digit moved when EffectiveDof became budget's WelchSatterthwaite (edited in
// the goldens).
TEST(Results, SplitWritersReproduceThePreSplitFiles) {
  const std::string src = SEEDSIM_SOURCE_DIR;
  const auto dir = PrivateDir();
  const MonteCarloPlan plan = golden::Plan(src, (dir / "scene.toml").string());
  for (const golden::Run& run : golden::Runs()) {
    SCOPED_TRACE(run.name);
    std::vector<SampleRecord> mc, gum;
    golden::Records(plan, run, &mc, &gum);
    const auto out = dir / run.name;
    WriteResults(plan, {5, std::uint64_t(run.samples), "lhs", 0.0}, mc, gum, out.string());
    const std::filesystem::path want = std::filesystem::path(src) / "libsim/montecarlo/testdata/results_golden" / run.name;
    for (const char* f : {"samples.csv", "points.csv"}) EXPECT_TRUE(Slurp(out / f) == Slurp(want / f)) << f;
    std::string md = Slurp(out / "report.md");
    const std::string added = "![yield against spec](yield_vs_spec.svg)\n\n";
    ASSERT_NE(md.find(added), std::string::npos);
    md.erase(md.find(added), added.size());
    const std::size_t wc = std::min(md.find("\n## Worst case by optimisation\n"), md.find("\n## Yield against spec\n")),
                      files = md.find("\nFiles: ");
    ASSERT_NE(wc, std::string::npos);
    ASSERT_NE(files, std::string::npos);
    ASSERT_LT(wc, files);
    md.erase(wc, files - wc);
    EXPECT_EQ(md, Slurp(want / "report.md"));
    nlohmann::json now = nlohmann::json::parse(Slurp(out / "summary.json"));
    nlohmann::json then = nlohmann::json::parse(Slurp(want / "summary.json"));
    for (const char* k : {"git_commit", "seedsim_version", "ngspice_version"}) now.erase(k), then.erase(k);  // the build, not the result
    EXPECT_EQ(now.dump(1), then.dump(1));
    for (const char* f : {"histogram.svg", "yield_vs_spec.svg", "tornado_nominal.svg", "tornado_factory.svg"})
      EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  }
  // The branches the runs are meant to cover.
  EXPECT_NE(Slurp(dir / "few" / "report.md").find("GUM budget's instead"), std::string::npos);
  EXPECT_NE(Slurp(dir / "no_gum" / "report.md").find("not complete"), std::string::npos);
  EXPECT_NE(Slurp(dir / "ranked" / "report.md").find("| set | lot reel"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace seedsim::montecarlo
