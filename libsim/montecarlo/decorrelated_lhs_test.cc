// Iman–Conover rank-correlation control of the Latin hypercube: columns stay
// permutations (a Latin hypercube), the correlations between the inputs fall
// well below random pairing at N = 40, p = 39, and a sample's draws are a pure
// function of (seed, N, parameters) whatever order samples are drawn in.
#include "montecarlo/decorrelated_lhs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>

#include <stdlib.h>

#include "montecarlo/counter_rng.h"
#include "montecarlo/tolerance.h"

namespace seedsim::montecarlo {

namespace {
std::vector<std::uint64_t> Ids(std::size_t k) {
  std::vector<std::uint64_t> ids;
  for (std::size_t j = 0; j < k; ++j) ids.push_back(NameId("instance:p" + std::to_string(j)));
  return ids;
}
Strata Plain(std::uint64_t seed, std::uint64_t n, const std::vector<std::uint64_t>& ids) {
  DecorrelatedLhsOptions o;
  o.iterations = 0;  // pass 0 only: the plain keyed permutations
  return DecorrelatedStrata(seed, n, ids, o);
}
// Largest |Pearson r| between input columns of drawn samples.
double MaxInputCorrelation(const std::vector<std::vector<double>>& x) {
  const std::size_t n = x.size(), p = x[0].size();
  std::vector<double> m(p, 0), s(p, 0);
  for (std::size_t j = 0; j < p; ++j) {
    for (const auto& r : x) m[j] += r[j] / double(n);
    for (const auto& r : x) s[j] += (r[j] - m[j]) * (r[j] - m[j]);
  }
  double mx = 0;
  for (std::size_t a = 0; a < p; ++a)
    for (std::size_t b = a + 1; b < p; ++b) {
      double c = 0;
      for (const auto& r : x) c += (r[a] - m[a]) * (r[b] - m[b]);
      mx = std::max(mx, std::fabs(c / std::sqrt(s[a] * s[b])));
    }
  return mx;
}
}  // namespace

TEST(DecorrelatedLhs, StaysLatinAndCutsTheCorrelations) {
  const std::uint64_t n = 40;
  const auto ids = Ids(39);
  const Strata ic = DecorrelatedStrata(1, n, ids);
  ASSERT_EQ(ic.size(), 39u);
  for (const auto& col : ic) {
    std::vector<std::uint32_t> c = col;
    std::sort(c.begin(), c.end());
    for (std::uint32_t i = 0; i < n; ++i) ASSERT_EQ(c[i], i);  // a permutation of the strata
  }
  const double plain = MaxRankCorrelation(Plain(1, n, ids));
  const double controlled = MaxRankCorrelation(ic);
  RecordProperty("max_rank_r_plain", std::to_string(plain));
  RecordProperty("max_rank_r_ic", std::to_string(controlled));
  EXPECT_GT(plain, 0.35);  // random pairing: the issue saw 0.47
  EXPECT_LT(controlled, 0.5 * plain);
  // At N = 200 with 10 parameters the control is nearly exact.
  const auto ids10 = Ids(10);
  const double plain200 = MaxRankCorrelation(Plain(3, 200, ids10));
  const double ic200 = MaxRankCorrelation(DecorrelatedStrata(3, 200, ids10));
  RecordProperty("max_rank_r_n200_p10_lhs", std::to_string(plain200));
  RecordProperty("max_rank_r_n200_p10_lhs_ic", std::to_string(ic200));
  EXPECT_LT(ic200, 0.02);
  EXPECT_GT(plain200, 0.1);
}

TEST(DecorrelatedLhs, PureFunctionOfSeedNAndParameters) {
  const auto ids = Ids(12);
  const Strata a = DecorrelatedStrata(9, 50, ids);
  EXPECT_EQ(a, DecorrelatedStrata(9, 50, ids));
  EXPECT_EQ(a, *CachedDecorrelatedStrata(9, 50, ids));
  EXPECT_NE(a, DecorrelatedStrata(10, 50, ids));
  (void)CachedDecorrelatedStrata(9, 51, ids);  // another run in between
  EXPECT_EQ(a, *CachedDecorrelatedStrata(9, 50, ids));
}

TEST(DecorrelatedLhs, SceneSamplingLhsIcDrawsAreOrderIndependentAndDecorrelated) {
  // The test scene with 39 resistor tolerances (no lots, no groups) and sampling "lhs_ic".
  std::string text = "[montecarlo]\nseed_types = [1]\nfreqs_hz = [11]\namps_mm = [4]\nkappas = [1.0]\n"
                     "factory_kappas = [0.2, 1.8]\nsampling = \"SAMPLING\"\ngum = false\n";
  for (int j = 0; j < 39; ++j)
    text += "[[tolerance]]\ntarget = \"r.test.r" + std::to_string(j) + "\"\nnominal = 1000\ntol = 0.01\n";
  std::string dir = (std::filesystem::temp_directory_path() / "seedsim-iclhs-XXXXXX").string();
  ASSERT_NE(mkdtemp(dir.data()), nullptr);
  auto plan_of = [&](const std::string& sampling) {
    const std::string path = dir + "/" + sampling + ".toml";
    std::ofstream(path) << std::regex_replace(text, std::regex("SAMPLING"), sampling);
    return LoadMonteCarloPlan(path);
  };
  const MonteCarloPlan ic = plan_of("lhs_ic"), lhs = plan_of("lhs");
  ASSERT_EQ(ic.sampling, Sampling::kLatinHypercubeIc);
  EXPECT_STREQ(SamplingName(ic.sampling), "lhs_ic");
  const std::uint64_t n = 40;
  std::vector<std::vector<double>> xi, xl, rev(n);
  for (std::uint64_t i = 0; i < n; ++i) xi.push_back(DrawSample(ic, 1, i, n)), xl.push_back(DrawSample(lhs, 1, i, n));
  // Drawn backwards, with another run's table built in between: the same numbers.
  (void)DrawSample(ic, 2, 0, 17);
  for (std::uint64_t i = n; i-- > 0;) rev[i] = DrawSample(ic, 1, i, n);
  EXPECT_EQ(xi, rev);
  for (const auto& r : xi)
    for (double v : r) EXPECT_LE(std::fabs(v / 1000 - 1), 0.01);
  const double r_lhs = MaxInputCorrelation(xl), r_ic = MaxInputCorrelation(xi);
  RecordProperty("max_r_drawn_n40_p39_lhs", std::to_string(r_lhs));
  RecordProperty("max_r_drawn_n40_p39_lhs_ic", std::to_string(r_ic));
  EXPECT_LT(r_ic, 0.5 * r_lhs);
  std::filesystem::remove_all(dir);
}

}  // namespace seedsim::montecarlo
