// Quadratic response surfaces on a function of the test scene's toleranced
// inputs whose answer is known: the leave-one-out error matches the error on
// held-out draws, and the yield on the surrogate matches the yield of the
// function itself within the reported band.
#include "montecarlo/surrogate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include <stdlib.h>

#include "montecarlo/results.h"
#include "montecarlo/sample.h"
#include "montecarlo/tolerance.h"

namespace seedsim::montecarlo {

namespace {
const std::string kScene = std::string(SEEDSIM_SOURCE_DIR) + "/libsim/montecarlo/testdata/small.toml";

// A validation point's error (% of reading) with curvature and an interaction, plus "noise".
double Truth(const MonteCarloPlan& p, const std::vector<double>& v) {
  const double vos = v[2] / 1.5e-3, rf = (v[1] / p.tolerances[1].nominal - 1) / 0.005, mis = v[3] / 0.01;
  return 1.0 + 1.2 * vos + 0.8 * rf * rf - 0.6 * rf * mis + 0.3 * mis;
}
}  // namespace

TEST(Surrogate, CrossValidatedErrorAndYieldMatchTheFunction) {
  const MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  const std::uint64_t n = 60;
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  const double noise = 0.05;
  for (std::uint64_t i = 0; i < n; ++i) {
    x.push_back(DrawSample(plan, 1, i, n));
    y.push_back(Truth(plan, x.back()) + noise * NormalQuantile(CounterUniform(5, i, 0)));
  }
  const Surrogate s = FitSurrogate(x, y);
  EXPECT_EQ(s.design_samples, n);
  EXPECT_LE(s.terms.size(), 30u);
  EXPECT_GT(s.q2, 0.98);
  EXPECT_GT(s.rms_loo, s.rms_fit);           // leave-one-out is the honest error
  EXPECT_GT(s.rms_loo, 0.7 * noise);
  EXPECT_LT(s.rms_loo, 2.0 * noise);
  // Held-out draws (another seed): the error there is what leave-one-out said.
  double se = 0;
  const std::uint64_t m = 2000;
  for (std::uint64_t i = 0; i < m; ++i) {
    const auto v = DrawSample(plan, 2, i, m);
    const double e = s.Predict(v) - Truth(plan, v);
    se += e * e;
  }
  const double rms_held = std::sqrt(se / double(m));
  EXPECT_LT(rms_held, 1.5 * s.rms_loo);
  // Yield at a spec where about a sixth fail, on 10^5 surrogate draws.
  const double spec = 3.0;
  const std::uint64_t big = 100000;
  auto draw = [&](std::uint64_t i) { return DrawSample(plan, 3, i, big); };
  const SurrogateYield sy = SurrogateYieldOf({s}, draw, big, spec);
  std::uint64_t pass = 0;
  for (std::uint64_t i = 0; i < big; ++i) pass += std::fabs(Truth(plan, draw(i))) <= spec;
  const double truth = double(pass) / double(big);
  std::printf("surrogate yield %.4f [%.4f, %.4f], function %.4f, rms_loo %.4f, held-out %.4f, q2 %.5f\n", sy.yield,
              sy.yield_sure, sy.yield_maybe, truth, s.rms_loo, rms_held, s.q2);
  EXPECT_GT(truth, 0.3);
  EXPECT_LT(truth, 0.95);
  EXPECT_LE(sy.yield_sure, truth);
  EXPECT_GE(sy.yield_maybe, truth);
  EXPECT_NEAR(sy.yield, truth, 0.02);
}

TEST(Surrogate, RefusesTooSmallADesign) {
  const MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  for (std::uint64_t i = 0; i < 10; ++i) x.push_back(DrawSample(plan, 1, i, 10)), y.push_back(1.0);
  EXPECT_THROW(FitSurrogate(x, y), std::invalid_argument);  // 6 inputs need 14
}

// Real readings (libngspice, the reduced force model): a surrogate fitted to
// 30 instruments of the test scene predicts 8 others, read directly, within
// its cross-validated error, and its yield on 10^5 draws lies inside the
// direct samples' interval.
TEST(Surrogate, AgreesWithDirectSamplesOnTheSmallScene) {
  const MonteCarloPlan plan = LoadMonteCarloPlan(kScene);
  std::string cache = (std::filesystem::temp_directory_path() / "seedsim-surrogate-XXXXXX").string();
  ASSERT_NE(mkdtemp(cache.data()), nullptr);
  Evaluator ev(plan, Evaluator::Options{cache});
  const std::uint64_t n = 30, held = 8;
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  std::uint64_t direct_pass = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    const SampleRecord r = ev.Evaluate(DrawSample(plan, 1, i, n), 1, i);
    x.push_back(r.values);
    y.push_back(r.err_nominal_pct.at(0));
    direct_pass += r.worst_nominal_pct <= plan.spec_pct;
  }
  const Surrogate s = FitSurrogate(x, y);
  double se = 0;
  for (std::uint64_t i = 0; i < held; ++i) {
    const SampleRecord r = ev.Evaluate(DrawSample(plan, 2, i, held), 2, i);
    const double e = s.Predict(r.values) - r.err_nominal_pct.at(0);
    se += e * e;
    direct_pass += r.worst_nominal_pct <= plan.spec_pct;
  }
  const double rms_held = std::sqrt(se / double(held));
  const std::uint64_t big = 100000;
  const SurrogateYield sy = SurrogateYieldOf({s}, [&](std::uint64_t i) { return DrawSample(plan, 3, i, big); }, big, plan.spec_pct);
  const WilsonInterval w = Wilson(direct_pass, n + held);
  std::printf("real: q2 %.3f, rms_fit %.4f %%, rms_loo %.4f %%, held-out rms %.4f %%, surrogate yield %.4f [%.4f, %.4f], direct %llu/%llu [%.3f, %.3f]\n",
              s.q2, s.rms_fit, s.rms_loo, rms_held, sy.yield, sy.yield_sure, sy.yield_maybe,
              (unsigned long long)direct_pass, (unsigned long long)(n + held), w.lo, w.hi);
  EXPECT_TRUE(std::isfinite(s.rms_loo));
  EXPECT_LT(rms_held, 2.0 * s.rms_loo);
  EXPECT_GE(sy.yield, w.lo);
  EXPECT_LE(sy.yield, w.hi + 1e-12);  // Wilson hi is 1 up to rounding
  std::filesystem::remove_all(cache);
}

}  // namespace seedsim::montecarlo
