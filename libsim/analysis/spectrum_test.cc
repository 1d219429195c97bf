#include "analysis/spectrum.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace seedsim::analysis {
namespace {

TEST(Spectrum, RecoversAmplitudesAndPhases) {
  const double dt = 1e-4, f = 11.0;
  const std::size_t n = std::size_t(std::llround(10.0 / f / dt));  // 10 whole cycles
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) * dt;
    x[i] = 0.7 + 2.0 * std::cos(2 * std::numbers::pi * f * t + 0.3) + 0.5 * std::sin(2 * std::numbers::pi * 3 * f * t);
  }
  Spectrum s = AmplitudeSpectrum(x, dt);
  // n dt is 10 periods only to within one sample: allow the leakage that implies.
  EXPECT_NEAR(s.At(0).real(), 0.7, 1e-3);
  EXPECT_NEAR(std::abs(s.At(f)), 2.0, 5e-3);
  EXPECT_NEAR(std::arg(s.At(f)), 0.3, 5e-3);
  EXPECT_NEAR(std::abs(s.At(3 * f)), 0.5, 5e-3);
  EXPECT_NEAR(std::arg(s.At(3 * f)), -std::numbers::pi / 2, 1e-2);
  EXPECT_NEAR(std::abs(s.At(2 * f)), 0.0, 5e-3);
}

TEST(Spectrum, ResampleIsLinearInterpolation) {
  std::vector<double> t = {0.0, 1.0, 3.0}, y = {0.0, 2.0, 6.0};
  std::vector<double> r = Resample(t, y, 0.0, 0.5, 7);
  std::vector<double> expected = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0};
  for (std::size_t i = 0; i < r.size(); ++i) EXPECT_DOUBLE_EQ(r[i], expected[i]);
}

}  // namespace
}  // namespace seedsim::analysis
