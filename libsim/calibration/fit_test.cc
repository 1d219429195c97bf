// Calibration fits against exact algebra and known statistics.
#include "calibration/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace seedsim::calibration {
namespace {

TEST(FitPoly, ExactForPolynomialData) {
  std::vector<double> x, y;
  for (int i = 0; i < 9; ++i) {
    x.push_back(0.2 * (i + 1));
    y.push_back(3.0 + 0.4 * x.back() - 0.05 * x.back() * x.back());
  }
  PolyFit q = FitPoly(x, y, 2);
  EXPECT_NEAR(q.coef[0], 3.0, 1e-12);
  EXPECT_NEAR(q.coef[1], 0.4, 1e-12);
  EXPECT_NEAR(q.coef[2], -0.05, 1e-12);
  EXPECT_NEAR(q.Invert(q.Eval(1.3), 0.2, 1.8), 1.3, 1e-10);
  EXPECT_NEAR(q.Slope(1.0), 0.4 - 0.1, 1e-12);
}

TEST(FitPoly, PredictionBandCoversNewPointsAtItsLevel) {
  // Linear truth with Gaussian noise: the 95 % prediction band must contain
  // about 95 % of fresh readings (binomial: 2000 trials, ±1.5 % is > 3σ).
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.01);
  int inside = 0, trials = 0;
  for (int rep = 0; rep < 200; ++rep) {
    std::vector<double> x, y;
    for (int i = 0; i < 9; ++i) {
      x.push_back(0.2 * (i + 1));
      y.push_back(3.0 + 0.35 * x.back() + noise(rng));
    }
    PolyFit f = FitPoly(x, y, 1);
    for (int k = 0; k < 10; ++k) {
      const double xn = 0.2 + 1.6 * k / 9.0, yn = 3.0 + 0.35 * xn + noise(rng);
      inside += std::fabs(yn - f.Eval(xn)) <= f.PredictionHalfWidth(xn, 0.95);
      ++trials;
    }
  }
  EXPECT_NEAR(double(inside) / trials, 0.95, 0.015);
}

TEST(ChooseModel, PicksQuadraticOnlyWhenCurvatureIsReal) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::vector<double> x, lin, curved;
  for (int rep = 0; rep < 3; ++rep)
    for (int i = 0; i < 9; ++i) {
      const double k = 0.2 * (i + 1);
      x.push_back(k);
      lin.push_back(3.0 + 0.35 * k + noise(rng));
      curved.push_back(3.0 + 0.35 * k - 0.03 * k * k + noise(rng));
    }
  EXPECT_EQ(ChooseModel(x, lin).chosen_degree, 1) << ChooseModel(x, lin).reason;
  EXPECT_EQ(ChooseModel(x, curved).chosen_degree, 2) << ChooseModel(x, curved).reason;
}

TEST(GlobalModel, RecoversASmoothSurface) {
  std::vector<Sample> s;
  auto truth = [](double f, double a, double k) {
    return 3.0 + 0.01 * (f - 11) + (0.35 - 0.01 * (a - 4) + 0.002 * (f - 11) * (f - 11)) * k - 0.02 * k * k;
  };
  for (double f : {9.0, 10.0, 11.0, 12.0, 13.0})
    for (double a : {3.0, 4.0, 5.0})
      for (int i = 1; i <= 9; ++i) s.push_back({f, a, 0.2 * i, truth(f, a, 0.2 * i)});
  GlobalModel g = FitGlobal(s);
  EXPECT_NEAR(g.Eval(10.5, 3.5, 0.7), truth(10.5, 3.5, 0.7), 1e-10);
  EXPECT_NEAR(g.Invert(truth(12.3, 4.6, 1.1), 12.3, 4.6, 0.2, 1.8), 1.1, 1e-9);
}

TEST(GlobalModel, TwoAmplitudeLevelsDoNotInventCurvature) {
  // With A in {3, 5} only, v² equals the constant on the grid; the model must
  // still interpolate a surface linear in A correctly at A = 3.5 mm.
  std::vector<Sample> s;
  auto truth = [](double f, double a, double k) { return 3.0 + 0.01 * (a - 4) + (0.35 + 0.02 * (f - 11)) * k; };
  for (double f : {9.0, 11.0, 13.0})
    for (double a : {3.0, 5.0})
      for (int i = 1; i <= 9; ++i) s.push_back({f, a, 0.2 * i, truth(f, a, 0.2 * i)});
  GlobalModel g = FitGlobal(s);
  EXPECT_NEAR(g.Eval(10.5, 3.5, 0.7), truth(10.5, 3.5, 0.7), 1e-10);
  EXPECT_NEAR(g.Invert(truth(10.5, 3.5, 0.2), 10.5, 3.5, 0.2, 1.8), 0.2, 1e-9);
}

}  // namespace
}  // namespace seedsim::calibration
