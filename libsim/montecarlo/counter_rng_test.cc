#include "montecarlo/counter_rng.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

namespace seedsim::montecarlo {

TEST(CounterRng, DrawDependsOnlyOnTheTriple) {
  const double a = CounterUniform(7, 123, NameId("r1"));
  // Drawing many others in between changes nothing.
  for (int i = 0; i < 1000; ++i) (void)CounterUniform(7, std::uint64_t(i), NameId("x"));
  EXPECT_EQ(a, CounterUniform(7, 123, NameId("r1")));
  EXPECT_NE(a, CounterUniform(8, 123, NameId("r1")));
  EXPECT_NE(a, CounterUniform(7, 124, NameId("r1")));
  EXPECT_NE(a, CounterUniform(7, 123, NameId("r2")));
}

TEST(CounterRng, UniformMomentsAndRange) {
  const int n = 200000;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = CounterUniform(42, std::uint64_t(i), 5);
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
    s2 += u * u;
  }
  const double m = s / n, v = s2 / n - m * m;
  EXPECT_NEAR(m, 0.5, 4 * std::sqrt(1.0 / 12 / n));
  EXPECT_NEAR(v, 1.0 / 12, 0.002);
}

TEST(CounterRng, NeighbouringCountersAreUncorrelated) {
  const int n = 100000;
  double sxy = 0, sx = 0, sy = 0;
  for (int i = 0; i < n; ++i) {
    const double x = CounterUniform(1, std::uint64_t(i), 0) - 0.5, y = CounterUniform(1, std::uint64_t(i), 1) - 0.5;
    const double z = CounterUniform(1, std::uint64_t(i + 1), 0) - 0.5;
    sxy += x * y;
    sx += x * z;
    sy += x * x;
  }
  EXPECT_LT(std::fabs(sxy / sy), 0.02);
  EXPECT_LT(std::fabs(sx / sy), 0.02);
}

TEST(CounterRng, NormalQuantileInvertsTheCdf) {
  for (double u : {1e-12, 1e-6, 0.001, 0.02425, 0.1, 0.3, 0.5, 0.7, 0.97575, 0.999, 1 - 1e-9}) {
    const double z = NormalQuantile(u);
    EXPECT_NEAR(NormalCdf(z), u, 1e-14 + 1e-12 * u) << u;
  }
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_EQ(NormalQuantile(0.5), 0.0);
}

TEST(CounterRng, PermutationIsABijection) {
  for (std::uint64_t n : {1ull, 2ull, 3ull, 7ull, 64ull, 100ull, 1000ull, 1025ull}) {
    std::set<std::uint64_t> seen;
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::uint64_t j = PermuteIndex(i, n, 99);
      ASSERT_LT(j, n);
      seen.insert(j);
    }
    EXPECT_EQ(seen.size(), n) << n;
  }
  // Different keys, different permutations.
  int same = 0;
  for (std::uint64_t i = 0; i < 100; ++i) same += PermuteIndex(i, 100, 1) == PermuteIndex(i, 100, 2);
  EXPECT_LT(same, 20);
}

TEST(CounterRng, LatinHypercubeFillsEveryStratumOnce) {
  const std::uint64_t n = 50;
  for (std::uint64_t id : {NameId("a"), NameId("b")}) {
    std::vector<int> count(n, 0);
    for (std::uint64_t i = 0; i < n; ++i) {
      const double u = SampleUniform(Sampling::kLatinHypercube, 3, i, n, id);
      ASSERT_GT(u, 0.0);
      ASSERT_LT(u, 1.0);
      count[std::size_t(u * double(n))]++;
    }
    EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; }));
  }
  // Two parameters are stratified independently (not the same permutation).
  int same = 0;
  for (std::uint64_t i = 0; i < n; ++i)
    same += int(SampleUniform(Sampling::kLatinHypercube, 3, i, n, NameId("a")) * n) ==
            int(SampleUniform(Sampling::kLatinHypercube, 3, i, n, NameId("b")) * n);
  EXPECT_LT(same, 10);
}

}  // namespace seedsim::montecarlo
