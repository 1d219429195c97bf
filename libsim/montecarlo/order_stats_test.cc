// Order-statistic intervals of quantiles (coverage checked by simulation on
// uniform draws) and the yield-against-spec curve.
#include "montecarlo/order_stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "montecarlo/counter_rng.h"

namespace seedsim::montecarlo {

TEST(OrderStats, QuantileIntervalCoversAtItsLevel) {
  // 2000 independent samples of 200 uniforms: how often [lo, hi] holds the true p95 (0.95).
  int covered = 0;
  const int trials = 2000;
  double cov = 0;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> v;
    for (int i = 0; i < 200; ++i) v.push_back(CounterUniform(std::uint64_t(t), std::uint64_t(i), 3));
    const QuantileInterval ci = QuantileCi(v, 0.95);
    ASSERT_GT(ci.rank_lo, 0);
    ASSERT_GT(ci.rank_hi, ci.rank_lo);
    covered += ci.lo <= 0.95 && 0.95 <= ci.hi;
    cov = ci.coverage;
  }
  EXPECT_GE(cov, 0.95);
  // Binomial sd of the observed coverage: sqrt(0.95 * 0.05 / 2000) = 0.005.
  EXPECT_NEAR(double(covered) / trials, cov, 0.02);
}

TEST(OrderStats, OpenBoundWhenTooFewSamples) {
  std::vector<double> v;
  for (int i = 0; i < 40; ++i) v.push_back(i);
  const QuantileInterval p99 = QuantileCi(v, 0.99);
  EXPECT_TRUE(std::isnan(p99.hi));  // 40 samples cannot bound p99 from above
  EXPECT_EQ(p99.rank_hi, 0);
  const QuantileInterval p50 = QuantileCi(v, 0.5);
  EXPECT_LT(p50.lo, 19.5);
  EXPECT_GT(p50.hi, 19.5);
}

TEST(OrderStats, YieldVsSpecIsTheEmpiricalCdfOverAllSamples) {
  const auto c = YieldVsSpec({3, 1, 2, 2}, 5);  // 5 samples, one failed
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0], std::make_pair(1.0, 0.2));
  EXPECT_EQ(c[1], std::make_pair(2.0, 0.6));
  EXPECT_EQ(c[2], std::make_pair(3.0, 0.8));  // the failed one never passes
  std::vector<double> many;
  for (int i = 0; i < 5000; ++i) many.push_back(i);
  const auto d = YieldVsSpec(many, 5000);
  EXPECT_LE(d.size(), 101u);
  EXPECT_DOUBLE_EQ(d.back().second, 1.0);
  for (std::size_t k = 1; k < d.size(); ++k) EXPECT_GT(d[k].first, d[k - 1].first);
}

}  // namespace seedsim::montecarlo
