// Worst-case search over the tolerance box on functions whose answer is
// known: a lot is one variable (its members cannot deviate independently),
// interior optima of quadratic terms, zero-gradient interactions, groups
// mapped as DrawSample maps them; FindWorstCases on samples of a known
// function; the interval-width arithmetic behind sample-size advice and
// --ci-width.
#include "montecarlo/worst_case.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "montecarlo/results.h"
#include "montecarlo/sample.h"
#include "montecarlo/tolerance.h"

namespace seedsim::montecarlo {

namespace {
const std::string kScene = std::string(SEEDSIM_SOURCE_DIR) + "/libsim/montecarlo/testdata/small.toml";

// small.toml's inputs: 0 r.xchain.xdiff.r1 (uniform 0.1 %), 1 r.xchain.xbias.rf (uniform 0.7 %, lot reel
// 0.3 %), 2 vos (truncnormal ±4.5 mV), 3 sensitivity mismatch (±0.01 absolute), 4 diode.is, 5 vibration.amp_mm.
double Rel(const MonteCarloPlan& p, const std::vector<double>& x, std::size_t i) { return x[i] / p.tolerances[i].nominal - 1; }

MonteCarloPlan TwoPartsOnOneReel() {
  MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  plan.tolerances[0].lot = "reel";  // r1 joins rf on the reel
  return plan;
}
}  // namespace

TEST(WorstCase, ALotIsOneVariableSoItsMembersCannotDeviateApart) {
  const MonteCarloPlan plan = TwoPartsOnOneReel();
  ASSERT_EQ(plan.lots.at("reel").Limit(), 0.003);
  // An error that grows with r1 and falls with rf: a shared reel deviation cancels.
  const auto diff = [&](const std::vector<double>& x) { return Rel(plan, x, 0) - Rel(plan, x, 1); };
  const Corner c = MaximiseOverBox(plan, diff);
  // Feasible optimum: the two own deviations only (0.1 % + 0.7 %); treating the
  // reel as independent per part would claim 0.1 + 0.3 + 0.7 + 0.3 = 1.4 %.
  EXPECT_NEAR(c.objective, 0.008, 1e-12);
  EXPECT_NEAR(diff(c.values), c.objective, 1e-15);
  // Both parts carry the same reel deviation: what is left after their own part.
  const auto vars = CornerVariables(plan);
  ASSERT_EQ(vars[0].kind, CornerVariable::Kind::kLot);
  const double lot0 = Rel(plan, c.values, 0) - c.t[1] * plan.tolerances[0].instance.Limit();
  const double lot1 = Rel(plan, c.values, 1) - c.t[2] * plan.tolerances[1].instance.Limit();
  EXPECT_NEAR(lot0, lot1, 1e-15);
  EXPECT_NEAR(lot0, c.t[0] * 0.003, 1e-15);
  // The reel does not matter for this error: it stays nominal.
  EXPECT_EQ(c.t[0], 0.0);
  // An error that grows with both: the reel goes to its limit once, for both.
  const auto sum = [&](const std::vector<double>& x) { return Rel(plan, x, 0) + Rel(plan, x, 1); };
  const Corner s = MaximiseOverBox(plan, sum);
  EXPECT_NEAR(s.objective, 0.001 + 0.007 + 2 * 0.003, 1e-12);
  EXPECT_EQ(s.t[0], 1.0);
  // Every corner is inside the box.
  for (double t : c.t) EXPECT_LE(std::fabs(t), 1.0);
}

TEST(WorstCase, QuadraticTermsAndInteractionsAreFound) {
  const MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  // Interior optimum of r1 at 40 % of its limit, plus a pure interaction of
  // vos and the mismatch (no gradient at the centre): best at equal signs.
  const auto f = [&](const std::vector<double>& x) {
    const double a = Rel(plan, x, 0) / 0.001, b = x[2] / 4.5e-3, m = x[3] / 0.01;
    return -(a - 0.4) * (a - 0.4) + 2.0 * b * m;
  };
  const Corner c = MaximiseOverBox(plan, f);
  EXPECT_NEAR(c.objective, 2.0, 1e-12);
  EXPECT_NEAR(c.t[1], 0.4, 1e-9);  // variable 0 is the reel
  EXPECT_EQ(std::fabs(c.t[3]), 1.0);
  EXPECT_EQ(c.t[3], c.t[4]);
  // Inputs without any effect stay nominal.
  EXPECT_EQ(c.t[0], 0.0);
  EXPECT_EQ(c.t[2], 0.0);
  EXPECT_EQ(c.t[5], 0.0);
  EXPECT_EQ(c.t[6], 0.0);
}

TEST(WorstCase, GroupedInputsFollowTheirGroupAsTheDrawDoes) {
  MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  plan.groups["g"] = 1.0;  // fully correlated: the own factors have no weight
  plan.tolerances[0].group = "g";
  plan.tolerances[1].group = "g";
  const auto vars = CornerVariables(plan);
  ASSERT_EQ(vars.size(), 1 + 1 + plan.tolerances.size());
  ASSERT_EQ(vars[1].kind, CornerVariable::Kind::kGroup);
  std::vector<double> t(vars.size(), 0.0);
  t[1] = 1.0;   // the group's factor at +3 sigma
  t[2] = -1.0;  // own factors pulling the other way: no effect at rho = 1
  t[3] = -0.3;
  const auto x = CornerInputs(plan, t);
  // Uniform inputs at the quantile Phi(3) of their range.
  const double u = NormalCdf(3.0);
  EXPECT_NEAR(Rel(plan, x, 0), plan.tolerances[0].instance.FromUniform(u), 1e-15);
  EXPECT_NEAR(Rel(plan, x, 1), plan.tolerances[1].instance.FromUniform(u), 1e-15);
  EXPECT_THROW(CornerInputs(plan, std::vector<double>(2, 0.0)), std::invalid_argument);
}

TEST(WorstCase, FindsTheBoxOptimumOfSampledErrorsBeyondEverySample) {
  const MonteCarloPlan plan = TwoPartsOnOneReel();
  // Samples of the real draw with a known error function (linear plus a square).
  const auto truth = [&](const std::vector<double>& x) {
    return 1.0 + 0.5 * Rel(plan, x, 0) / 0.001 - 0.8 * Rel(plan, x, 1) / 0.01 + 0.3 * std::pow(x[2] / 4.5e-3, 2);
  };
  std::vector<SampleRecord> recs;
  const std::uint64_t n = 40;
  double sampled_max = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    SampleRecord r;
    r.index = std::int64_t(i);
    r.values = DrawSample(plan, 3, i, n);
    const double e = truth(r.values);
    r.err_nominal_pct = {e};
    r.err_factory_pct = {e / 10};
    r.worst_nominal_pct = std::fabs(e);
    r.worst_factory_pct = std::fabs(e / 10);
    sampled_max = std::max(sampled_max, std::fabs(e));
    recs.push_back(r);
  }
  WorstCaseAnalysis a = FindWorstCases(plan, recs);
  ASSERT_TRUE(a.supported) << a.why;
  ASSERT_EQ(a.candidates.size(), 2u);  // one validation point, two modes
  const WorstCaseCandidate& c = a.candidates[0];
  EXPECT_EQ(c.mode, "nominal");
  // The feasible box optimum: r1 at +0.1 %, rf's own part at -0.7 %, the reel
  // once for both at +0.3 % (it adds 1.5 through r1, takes 0.24 through rf),
  // vos at its limit.
  const double best = 1.0 + 0.5 * (1 + 3) - 0.8 * (-0.007 + 0.003) / 0.01 + 0.3;
  EXPECT_NEAR(truth(c.corner.values), best, 1e-9);
  EXPECT_NEAR(c.predicted_pct, best, 0.05 * best);
  EXPECT_GT(truth(c.corner.values), sampled_max);
  ASSERT_FALSE(c.causes.empty());
  // Simulated with the function itself: predicted and simulated agree.
  SimulateWorstCases(plan, a, [&](const std::vector<std::vector<double>>& list) {
    std::vector<SampleRecord> out;
    for (const auto& v : list) {
      SampleRecord r;
      r.values = v;
      const double e = truth(v);
      r.err_nominal_pct = {e};
      r.err_factory_pct = {e / 10};
      r.worst_nominal_pct = std::fabs(e);
      r.worst_factory_pct = std::fabs(e / 10);
      out.push_back(r);
    }
    return out;
  });
  ASSERT_TRUE(a.candidates[0].simulated);
  EXPECT_NEAR(a.candidates[0].simulated_pct, best, 1e-9);
  EXPECT_EQ(a.candidates[0].within_spec, best <= plan.spec_pct);
  // Too few samples: said so, not guessed.
  recs.resize(10);
  const WorstCaseAnalysis few = FindWorstCases(plan, recs);
  EXPECT_FALSE(few.supported);
  EXPECT_NE(few.why.find("2 x inputs + 2"), std::string::npos);
}

TEST(WorstCase, SampleSizeAdviceAndTheCiWidthRuleAgreeWithWilson) {
  for (double w : {10.0, 5.0, 2.0}) {
    std::uint64_t n = SamplesForWidth(0.5, w);
    n += n % 2;  // an even n has the observed yield exactly
    EXPECT_LE(WilsonWidthPct(n / 2, n), w);
    EXPECT_GT(WilsonWidthPct(n / 2 - 2, n - 4), w);
  }
  // At 100 % the interval is one-sided: far fewer samples for the same width.
  EXPECT_LT(SamplesForWidth(1.0, 5.0), SamplesForWidth(0.5, 5.0) / 10);
  EXPECT_EQ(SamplesForWidth(0.9, 0.0), 0u);
  // Every mode must be narrow enough.
  EXPECT_TRUE(CiWidthReached({10, 10}, 10, WilsonWidthPct(10, 10)));
  EXPECT_FALSE(CiWidthReached({10, 5}, 10, WilsonWidthPct(10, 10)));
  EXPECT_FALSE(CiWidthReached({}, 10, 50));
}

TEST(WorstCase, YieldVsSpecIsMonotoneAndCountsFailedSamples) {
  const MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  std::vector<SampleRecord> recs;
  for (int i = 0; i < 20; ++i) {
    SampleRecord r;
    r.index = i;
    r.status = i == 19 ? "failed" : "ok";
    r.worst_nominal_pct = 0.25 * i;
    r.worst_factory_pct = 0.01 * i;
    recs.push_back(r);
  }
  const auto t = YieldVsSpecTable(plan, recs);
  double last = -1;
  std::string mode;
  for (const auto& y : t) {
    if (y.mode != mode) last = -1, mode = y.mode;
    EXPECT_EQ(y.samples, 20u);
    EXPECT_GE(y.yield_pct, last);
    EXPECT_LE(y.lo_pct, y.yield_pct);
    EXPECT_GE(y.hi_pct, y.yield_pct);
    last = y.yield_pct;
    if (y.mode == "nominal" && y.spec_pct == plan.spec_pct) EXPECT_EQ(y.passed, 15u);  // 0, 0.25, ..., 3.5
  }
  EXPECT_LE(t.back().passed, 19u);  // the failed sample never passes
}

}  // namespace seedsim::montecarlo
