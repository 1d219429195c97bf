// The curve interpolation over (Γ, f): it passes through the calibrated
// curves, follows a response that depends on Γ alone between settings of
// different f, its error estimate is ~0 on the nodes and largest between
// them, and its leave-one-out choice of length scales sees that the
// frequency does not matter when it does not.
#include "calibration/interp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace seedsim::calibration {
namespace {

// A bed whose response depends on Γ only: the slope rises steeply above the
// flight onset and saturates (the shape the reduced model shows).
double Slope(double gamma) { return 0.30 + 0.07 * (1.0 - std::exp(-std::max(gamma - 0.95, 0.0) / 0.25)); }

std::vector<CurveNode> Grid(const std::vector<double>& fs, const std::vector<double>& as) {
  std::vector<CurveNode> nodes;
  for (double f : fs)
    for (double a : as) nodes.push_back({f, a, {3.0, Slope(PeakAcceleration(f, a)), 0.002}});
  return nodes;
}

TEST(CurveInterpolator, PassesThroughTheCalibratedCurves) {
  const auto nodes = Grid({9, 10, 11, 12, 13}, {3, 4, 5});
  const CurveInterpolator ip = FitCurveInterpolator(nodes, 0.2, 1.8);
  for (const CurveNode& n : nodes) {
    const CurvePrediction p = ip.Predict(n.f_hz, n.amp_mm);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.coef[std::size_t(k)], n.coef[std::size_t(k)], 1e-6) << n.f_hz << " " << n.amp_mm;
    EXPECT_LT(ip.ErrorEstimatePct(n.f_hz, n.amp_mm, {0.2, 1.0, 1.8}), 1e-3);
    // Inversion of the node's own reading gives κ back.
    EXPECT_NEAR(ip.Invert(3.0 + n.coef[1] * 1.2 + n.coef[2] * 1.44, n.f_hz, n.amp_mm, 0.2, 1.8), 1.2, 1e-5);
  }
  EXPECT_GT(ip.ErrorEstimatePct(9.5, 3.5, {0.2, 1.0, 1.8}), 10 * ip.ErrorEstimatePct(9, 3, {0.2, 1.0, 1.8}));
}

TEST(CurveInterpolator, FollowsAGammaOnlyResponseWithinItsEstimate) {
  // Dense where the response bends (f 9..10, A 3..4), as a calibration grid should be.
  const auto nodes = Grid({9, 9.5, 10, 11, 12, 13}, {3, 3.5, 4, 5});
  const CurveInterpolator ip = FitCurveInterpolator(nodes, 0.2, 1.8);
  std::printf("nu %.1f delta %.3g len_x %.3g len_f %.3g Hz sd_scale %.3g loo rms %.3f max %.3f %%\n", ip.nu, ip.warp_delta,
              ip.len_x, ip.len_freq_hz, ip.sd_scale, ip.loo_rms_error_pct, ip.loo_max_error_pct);
  // f does not matter at fixed Γ: leave-one-out chooses a length in f longer than the whole range.
  EXPECT_GE(ip.len_freq_hz, 4.0);
  double worst = 0, worst_ratio = 0;
  for (double f = 9.05; f < 13; f += 0.2)
    for (double a = 3.05; a < 5; a += 0.1) {
      const double truth = Slope(PeakAcceleration(f, a));
      const double reading = 3.0 + truth * 1.0 + 0.002;
      const double err = std::fabs(ip.Invert(reading, f, a, 0.2, 1.8) - 1.0) * 100.0;
      worst = std::max(worst, err);
      worst_ratio = std::max(worst_ratio, err / std::max(ip.ErrorEstimatePct(f, a, {1.0}), 1e-3));
    }
  std::printf("worst off-grid error %.3f %% of reading, worst error / estimate %.2f\n", worst, worst_ratio);
  EXPECT_LT(worst, 1.0);
  // The estimate is an honest scale of the error: no point errs by more than 4 sd.
  EXPECT_LT(worst_ratio, 4.0);
}

TEST(CurveInterpolator, RefusesTooFewSettings) {
  EXPECT_THROW(FitCurveInterpolator(Grid({9, 10}, {3}), 0.2, 1.8), std::invalid_argument);
  CurveInterpolator ip;
  ip.nodes = Grid({9, 9}, {3, 3, 4});  // two nodes at the same setting
  EXPECT_THROW(ip.Prepare(), std::invalid_argument);
}

TEST(CurveInterpolator, LeaveOneOutOfAnInteriorSettingIsSmall) {
  const auto nodes = Grid({9, 10, 11, 12, 13}, {3, 4, 5});
  const CurveInterpolator ip = FitCurveInterpolator(nodes, 0.2, 1.8);
  // 11 Hz / 4 mm (Γ 1.95, on the plateau) from its neighbours.
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].f_hz == 11 && nodes[i].amp_mm == 4) {
      EXPECT_LT(LeaveOneOutErrorPct(ip, i), 0.5);
    }
}

}  // namespace
}  // namespace seedsim::calibration
