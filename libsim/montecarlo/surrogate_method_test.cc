// --method surrogate's study (surrogate_method.h) on records whose errors are a
// known quadratic function of the drawn inputs (no simulation): the
// surrogate is then exact, so its hold-out error is ~0, its yield on the
// draws is the function's, the check draws are what the surrogate says, and
// the results do not depend on the number of threads.
#include "montecarlo/surrogate_method.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "montecarlo/results.h"
#include "montecarlo/sample.h"

namespace seedsim::montecarlo {
namespace {

const std::string kScene = std::string(SEEDSIM_SOURCE_DIR) + "/libsim/montecarlo/testdata/small.toml";

double Truth(const MonteCarloPlan& plan, const std::vector<double>& v) {
  const double c[] = {0.5, 0.3, 0.2, 0.4, 0.1, 0.2};
  double y = 0.1;
  for (std::size_t j = 0; j < v.size(); ++j) {
    const double z = (v[j] - plan.tolerances[j].nominal) / plan.tolerances[j].StandardUncertaintySi(plan.lots);
    y += c[j % 6] * z + (j == 0 ? 0.3 * z * z : 0.0);
  }
  return y;
}

SampleRecord Record(const MonteCarloPlan& plan, std::int64_t index, const std::vector<double>& values) {
  SampleRecord r;
  r.index = index;
  r.values = values;
  const double y = Truth(plan, values);
  r.err_nominal_pct = {y};
  r.err_factory_pct = {0.5 * y};
  r.worst_nominal_pct = std::fabs(y);
  r.worst_factory_pct = std::fabs(0.5 * y);
  return r;
}

MonteCarloPlan Plan() {
  MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  plan.spec_pct = 1.0;  // about a fifth of the instruments fail in mode nominal
  return plan;
}

std::vector<SampleRecord> Design(const MonteCarloPlan& plan, int n) {
  std::vector<SampleRecord> mc;
  for (int i = 0; i < n; ++i) mc.push_back(Record(plan, i, DrawSample(plan, 4, std::uint64_t(i), std::uint64_t(n))));
  return mc;
}

TEST(SurrogateMethod, ExactSurrogateReproducesTheFunctionOnItsDraws) {
  const MonteCarloPlan plan = Plan();
  SurrogateMethodOptions o;
  o.draws = 20000;
  o.checks = 6;
  const SurrogateStudy st = BuildSurrogateStudy(plan, 4, Design(plan, 40), o);
  ASSERT_TRUE(st.available) << st.why;
  EXPECT_EQ(st.design, 40u);
  EXPECT_EQ(st.holdout, 4u);  // indices 9, 19, 29, 39
  EXPECT_EQ(st.training, 36u);
  ASSERT_EQ(st.modes.size(), 2u);
  for (const SurrogateModeStudy& ms : st.modes) {
    EXPECT_LT(ms.holdout_rms, 1e-6) << ms.mode;
    EXPECT_LT(ms.max_rms_loo, 1e-6) << ms.mode;
    EXPECT_EQ(ms.holdout_passfail_agree, 4);
  }
  // The function itself on the same draws.
  std::uint64_t pass = 0;
  std::vector<double> worst;
  for (std::uint64_t i = 0; i < o.draws; ++i) {
    const double w = std::fabs(Truth(plan, SurrogateDrawValues(plan, 4, i)));
    pass += w <= plan.spec_pct;
    worst.push_back(w);
  }
  const SurrogateModeStudy& nominal = st.modes[0];
  EXPECT_EQ(nominal.mode, "nominal");
  EXPECT_GT(pass, o.draws / 2);
  EXPECT_LT(pass, o.draws);
  EXPECT_NEAR(double(nominal.passed), double(pass), 2.0);  // draws on the spec itself may round either way
  EXPECT_NEAR(nominal.p95, Percentile(worst, 95), 1e-6);
  EXPECT_NEAR(nominal.p99, Percentile(worst, 99), 1e-6);
  // Checks: at most o.checks, each predicted to fail or to pass within 2e of the spec in some mode.
  ASSERT_FALSE(st.check_draws.empty());
  EXPECT_LE(st.check_draws.size(), 6u);
  for (std::uint64_t d : st.check_draws) {
    const double w = std::fabs(Truth(plan, SurrogateDrawValues(plan, 4, d)));
    const bool fails_somewhere = w > plan.spec_pct || 0.5 * w > plan.spec_pct;
    const bool marginal = std::fabs(w - plan.spec_pct) <= 2 * st.modes[0].error + 1e-6 ||
                          std::fabs(0.5 * w - plan.spec_pct) <= 2 * st.modes[1].error + 1e-6;
    EXPECT_TRUE(fails_somewhere || marginal) << d << " " << w;
  }
}

TEST(SurrogateMethod, FastDrawerIsBitIdenticalToDrawSample) {
  // The default scene has lots and a correlation group; the small one truncated normals and a lot.
  for (const std::string& path : {std::string(SEEDSIM_SOURCE_DIR) + "/scenes/montecarlo.toml", kScene}) {
    const MonteCarloPlan plan = LoadMonteCarloPlan(path);
    const SurrogateDrawer drawer(plan, SurrogateDrawSeed(7));
    std::vector<double> x;
    for (std::uint64_t i = 0; i < 2000; ++i) {
      drawer.Draw(i, &x);
      ASSERT_EQ(x, SurrogateDrawValues(plan, 7, i)) << path << " draw " << i;
    }
  }
}

TEST(SurrogateMethod, SameResultsForAnyThreadCount) {
  const MonteCarloPlan plan = Plan();
  SurrogateMethodOptions one, three;
  one.draws = three.draws = 30000;
  three.threads = 3;
  const auto design = Design(plan, 30);
  const SurrogateStudy a = BuildSurrogateStudy(plan, 4, design, one), b = BuildSurrogateStudy(plan, 4, design, three);
  ASSERT_TRUE(a.available && b.available);
  EXPECT_EQ(a.check_draws, b.check_draws);
  for (std::size_t k = 0; k < a.modes.size(); ++k) {
    EXPECT_EQ(a.modes[k].passed, b.modes[k].passed);
    EXPECT_EQ(a.modes[k].passed_sure, b.modes[k].passed_sure);
    EXPECT_EQ(a.modes[k].p99, b.modes[k].p99);
  }
}

TEST(SurrogateMethod, ReportComparesChecksWithTheirRealErrors) {
  const MonteCarloPlan plan = Plan();
  SurrogateMethodOptions o;
  o.draws = 20000;
  const SurrogateStudy st = BuildSurrogateStudy(plan, 4, Design(plan, 40), o);
  ASSERT_TRUE(st.available);
  std::vector<SampleRecord> checks;
  for (std::uint64_t d : st.check_draws) checks.push_back(Record(plan, std::int64_t(d), SurrogateDrawValues(plan, 4, d)));
  nlohmann::json out;
  const std::string md = SurrogateMethodSection(plan, st, checks, nlohmann::json::object(), &out);
  EXPECT_NE(md.find("## Surrogate method"), std::string::npos);
  const auto& c = out["nominal"]["checks"];
  EXPECT_EQ(c["simulated"].get<std::size_t>(), st.check_draws.size());
  EXPECT_EQ(c["passfail_agree"].get<int>(), c["evaluated"].get<int>());
  EXPECT_GT(c["predicted_fail"].get<int>(), 0);
  EXPECT_EQ(c["predicted_fail_real_fail"].get<int>(), c["predicted_fail"].get<int>());
  EXPECT_LT(c["worst_rms_diff_pct"].get<double>(), 1e-6);
  // Without a GUM budget the JCGM 101 validation cannot conclude, and says why.
  EXPECT_EQ(out["nominal"]["jcgm101"]["verdict"], "inconclusive");
  EXPECT_TRUE(out["nominal"]["jcgm101"]["converged"].get<bool>());
  EXPECT_FALSE(out["nominal"]["jcgm101"]["why"].get<std::string>().empty());
}

TEST(SurrogateMethod, TooFewSamplesIsNoSurrogateWithAReason) {
  const MonteCarloPlan plan = Plan();
  const SurrogateStudy st = BuildSurrogateStudy(plan, 4, Design(plan, 10), {});
  EXPECT_FALSE(st.available);
  EXPECT_NE(st.why.find("needs at least 2p + 2 = 14"), std::string::npos) << st.why;
  SurrogateMethodOptions o;
  o.draws = 10;
  EXPECT_THROW(BuildSurrogateStudy(plan, 4, Design(plan, 10), o), std::invalid_argument);
}

}  // namespace
}  // namespace seedsim::montecarlo
