// The JCGM 101 adaptive procedure and GUM validation on analytic models with
// known answers: a linear model of normal inputs (the GUM is exact: validated)
// and exp of a normal input (the GUM's symmetric interval is wrong: not
// validated).
#include "montecarlo/jcgm101.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "montecarlo/counter_rng.h"

namespace seedsim::montecarlo {
namespace {

constexpr double kZ975 = 1.959963984540054;

double Normal(std::uint64_t i, std::uint64_t id) { return NormalQuantile(CounterUniform(11, i, id)); }

TEST(Jcgm101, NumericalToleranceFromSignificantDigits) {
  EXPECT_DOUBLE_EQ(NumericalTolerance(0.0057, 2), 0.00005);  // 57 × 10^-4
  EXPECT_DOUBLE_EQ(NumericalTolerance(1.234, 2), 0.05);      // 12 × 10^-1
  EXPECT_DOUBLE_EQ(NumericalTolerance(1.234, 1), 0.5);       // 1 × 10^0
  EXPECT_DOUBLE_EQ(NumericalTolerance(35.0, 2), 0.5);        // 35 × 10^0
  EXPECT_DOUBLE_EQ(NumericalTolerance(9.96, 2), 0.5);        // rounds to 10 × 10^0
  EXPECT_TRUE(std::isnan(NumericalTolerance(0.0, 2)));
  EXPECT_TRUE(std::isnan(NumericalTolerance(1.0, 0)));
}

TEST(Jcgm101, LinearGaussianModelIsValidated) {
  // Y = X1 + 2 X2, X ~ N(0, 1): y = 0, u = sqrt(5), 95 % interval ±1.96 sqrt(5) exactly.
  // The Monte Carlo stabilised to one more digit than the validation uses, so
  // its own numerical error (2 s <= delta / 10) does not decide the verdict.
  auto model = [](std::uint64_t i) { return Normal(i, 1) + 2 * Normal(i, 2); };
  AdaptiveOptions o;
  o.ndig = 3;
  const AdaptiveResult r = RunAdaptiveMonteCarlo(model, o);
  ASSERT_TRUE(r.converged);
  EXPECT_GE(r.batches, 10u);
  EXPECT_EQ(r.draws, r.batches * 10000);
  EXPECT_EQ(r.per_batch.size(), r.batches);
  // The stopping rule held at the end.
  EXPECT_LE(2 * r.s_y, r.delta);
  EXPECT_LE(2 * r.s_u, r.delta);
  EXPECT_LE(2 * r.s_low, r.delta);
  EXPECT_LE(2 * r.s_high, r.delta);
  const double u = std::sqrt(5.0);
  EXPECT_DOUBLE_EQ(r.delta, 0.005);  // u(y) ≈ 2.24
  // Stabilised to delta: each within 2 delta (4 of its s) of the exact value.
  EXPECT_NEAR(r.y, 0.0, 2 * r.delta);
  EXPECT_NEAR(r.u, u, 2 * r.delta);
  EXPECT_NEAR(r.low, -kZ975 * u, 2 * r.delta);
  EXPECT_NEAR(r.high, kZ975 * u, 2 * r.delta);
  const GumValidation v = ValidateGum(0.0, u, kZ975 * u, r, 2);
  EXPECT_DOUBLE_EQ(v.delta, 0.05);
  EXPECT_EQ(v.verdict, "validated") << v.d_low << " " << v.d_high << " " << v.delta;
  EXPECT_FALSE(v.borderline);
  EXPECT_LE(v.d_low, v.delta);
  EXPECT_LE(v.d_high, v.delta);
}

TEST(Jcgm101, StronglyNonlinearModelIsNotValidated) {
  // Y = exp(X), X ~ N(0, 0.5²). GUM: y = 1, u = 0.5, interval 1 ∓ 0.98; the
  // true 95 % interval is [exp(−0.98), exp(0.98)] = [0.375, 2.66].
  const double s = 0.5;
  auto model = [&](std::uint64_t i) { return std::exp(s * Normal(i, 7)); };
  AdaptiveOptions o;
  o.threads = 2;
  const AdaptiveResult r = RunAdaptiveMonteCarlo(model, o);
  ASSERT_TRUE(r.converged);
  EXPECT_NEAR(r.low, std::exp(-kZ975 * s), 2 * r.delta);
  EXPECT_NEAR(r.high, std::exp(kZ975 * s), 2 * r.delta);
  const double u_true = std::sqrt((std::exp(s * s) - 1) * std::exp(s * s));
  EXPECT_NEAR(r.u, u_true, 2 * r.delta);
  const GumValidation v = ValidateGum(1.0, s, kZ975 * s, r);
  EXPECT_EQ(v.verdict, "not validated");
  EXPECT_GT(v.d_low, v.delta);
  EXPECT_GT(v.d_high, v.delta);
}

TEST(Jcgm101, ResultsDoNotDependOnThreads) {
  auto model = [](std::uint64_t i) { return Normal(i, 3) * Normal(i, 4) + Normal(i, 5); };
  AdaptiveOptions one, three;
  three.threads = 3;
  const AdaptiveResult a = RunAdaptiveMonteCarlo(model, one), b = RunAdaptiveMonteCarlo(model, three);
  EXPECT_EQ(a.batches, b.batches);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.u, b.u);
  EXPECT_EQ(a.low, b.low);
  EXPECT_EQ(a.high, b.high);
}

TEST(Jcgm101, TooFewBatchesIsInconclusiveWithAReason) {
  auto model = [](std::uint64_t i) { return std::exp(Normal(i, 8)); };
  AdaptiveOptions o;
  o.max_batches = 2;
  o.min_batches = 2;
  const AdaptiveResult r = RunAdaptiveMonteCarlo(model, o);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.batches, 2u);
  const GumValidation v = ValidateGum(1.0, 1.0, kZ975, r);
  EXPECT_EQ(v.verdict, "inconclusive");
  EXPECT_NE(v.why.find("did not stabilise"), std::string::npos) << v.why;
  // No GUM uncertainty: inconclusive too, with its own reason.
  EXPECT_EQ(ValidateGum(1.0, 0.0, 0.0, r).verdict, "inconclusive");
}

TEST(Jcgm101, RefusesBadOptions) {
  auto model = [](std::uint64_t) { return 1.0; };
  AdaptiveOptions o;
  o.batch = 1000;  // < 100 / (1 − 0.95) = 2000
  EXPECT_THROW(RunAdaptiveMonteCarlo(model, o), std::invalid_argument);
  o = {};
  o.coverage = 1.0;
  EXPECT_THROW(RunAdaptiveMonteCarlo(model, o), std::invalid_argument);
  o = {};
  o.min_batches = 1;
  EXPECT_THROW(RunAdaptiveMonteCarlo(model, o), std::invalid_argument);
  o = {};
  o.threads = 0;
  EXPECT_THROW(RunAdaptiveMonteCarlo(model, o), std::invalid_argument);
}

}  // namespace
}  // namespace seedsim::montecarlo
