// The contribution ranking on synthetic functions whose variance shares are
// known: they add up to R² exactly, match the analytic shares within the
// sampling error, inputs with no effect get ~0 (within the stated noise
// floor), correlated inputs do not push the sum past 100 %.
#include "montecarlo/sensitivity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "montecarlo/counter_rng.h"

namespace seedsim::montecarlo {

namespace {
// N rows of p independent uniforms on (-1, 1), deterministic.
std::vector<std::vector<double>> Inputs(std::size_t n, std::size_t p, std::uint64_t seed) {
  std::vector<std::vector<double>> x(n, std::vector<double>(p));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < p; ++j) x[i][j] = 2 * CounterUniform(seed, i, j) - 1;
  return x;
}
double Sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }
}  // namespace

TEST(Sensitivity, LinearFunctionSharesAreKnownAndAddUp) {
  const std::size_t n = 2000;
  const auto x = Inputs(n, 6, 1);
  const double a[6] = {3, 2, -1, 0, 0.5, 0};
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i)
    for (int j = 0; j < 6; ++j) y[i] += a[j] * x[i][std::size_t(j)];
  const ContributionRanking r = RankContributions(x, y, {{"first two", {0, 1}}});
  ASSERT_TRUE(r.supported) << r.method;
  EXPECT_NEAR(r.r2, 1.0, 1e-9);                 // y is linear in the inputs
  EXPECT_NEAR(Sum(r.share), r.r2, 1e-12);       // the shares add up to R² exactly
  const double total = 9 + 4 + 1 + 0.25;        // equal input variances
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(r.share[std::size_t(j)], a[j] * a[j] / total, 0.01) << "input " << j;
  EXPECT_LT(r.share[3], 1e-3);
  EXPECT_LT(r.share[5], 1e-3);
  EXPECT_GT(r.src[0], 0);
  EXPECT_LT(r.src[2], 0);  // signed: y falls when input 2 grows
  EXPECT_NEAR(r.set_share[0], r.share[0] + r.share[1], 1e-15);
}

TEST(Sensitivity, NoiseIsNotSharedOutAndZeroEffectStaysUnderTheFloor) {
  const std::size_t n = 2000;
  const auto x = Inputs(n, 8, 2);
  std::vector<double> y(n);
  // Signal variance 4/3 + 1/3 = 5/3; noise uniform with variance 5/9: R² = 0.75.
  for (std::size_t i = 0; i < n; ++i)
    y[i] = 2 * x[i][0] + x[i][1] + std::sqrt(5.0 / 3.0) * (2 * CounterUniform(99, i, 0) - 1);
  const ContributionRanking r = RankContributions(x, y);
  ASSERT_TRUE(r.supported);
  EXPECT_NEAR(Sum(r.share), r.r2, 1e-12);
  // sd of R² here is about 2·sqrt(R²)(1 − R²)/sqrt(N) = 0.01.
  EXPECT_NEAR(r.r2, 0.75, 0.03);
  EXPECT_NEAR(r.share[0], 0.6, 0.03);
  EXPECT_NEAR(r.share[1], 0.15, 0.02);
  EXPECT_DOUBLE_EQ(r.noise_floor_share, 1.0 / double(n - 1));
  for (std::size_t j = 2; j < 8; ++j) EXPECT_LT(r.share[j], 3 * r.noise_floor_share) << "input " << j;
}

TEST(Sensitivity, CorrelatedInputsDoNotAddUpPastOne) {
  const std::size_t n = 500;
  auto x = Inputs(n, 3, 3);
  for (auto& row : x) row[1] = row[0] + 0.3 * row[1];  // input 1 strongly follows input 0
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = x[i][0] + x[i][1];
  const ContributionRanking r = RankContributions(x, y);
  ASSERT_TRUE(r.supported);
  EXPECT_NEAR(Sum(r.share), 1.0, 1e-9);
  EXPECT_GT(r.share[0], 0.3);
  EXPECT_GT(r.share[1], 0.3);
  EXPECT_LT(r.share[2], 0.01);
  // What the old ranking summed (single-input r²) is well past 100 % here.
  double r2sum = 0;
  for (int j = 0; j < 2; ++j) {
    double sxy = 0, sxx = 0, syy = 0, mx = 0, my = 0;
    for (std::size_t i = 0; i < n; ++i) mx += x[i][std::size_t(j)] / double(n), my += y[i] / double(n);
    for (std::size_t i = 0; i < n; ++i) {
      sxy += (x[i][std::size_t(j)] - mx) * (y[i] - my);
      sxx += (x[i][std::size_t(j)] - mx) * (x[i][std::size_t(j)] - mx);
      syy += (y[i] - my) * (y[i] - my);
    }
    r2sum += sxy * sxy / (sxx * syy);
  }
  EXPECT_GT(r2sum, 1.5);
}

TEST(Sensitivity, TooFewSamplesAndConstantInputsAreSaid) {
  auto x = Inputs(40, 39, 4);
  std::vector<double> y(40);
  for (std::size_t i = 0; i < 40; ++i) y[i] = x[i][0];
  const ContributionRanking few = RankContributions(x, y);
  EXPECT_FALSE(few.supported);
  EXPECT_NE(few.method.find("too few"), std::string::npos) << few.method;
  EXPECT_EQ(Sum(few.share), 0.0);

  auto x2 = Inputs(100, 3, 5);
  for (auto& row : x2) row[2] = 7.0;  // does not vary
  std::vector<double> y2(100);
  for (std::size_t i = 0; i < 100; ++i) y2[i] = x2[i][0] - x2[i][1];
  const ContributionRanking r = RankContributions(x2, y2);
  ASSERT_TRUE(r.supported);
  EXPECT_EQ(r.inputs, 2u);
  EXPECT_EQ(r.share[2], 0.0);
  EXPECT_NEAR(Sum(r.share), 1.0, 1e-9);
}

}  // namespace seedsim::montecarlo
