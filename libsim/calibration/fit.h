// seedsim::calibration — calibration curves reading = g(κ) fitted with GSL:
// polynomial least squares with covariance, confidence and prediction bands,
// the linear/quadratic choice made on evidence, inversion κ̂ = g⁻¹(reading),
// and a global model over (f, A) for settings between grid points.
//
// Thread-safety: plain values and functions; safe to use concurrently.
#pragma once

#include <string>
#include <vector>

namespace seedsim::calibration {

// y = Σ_k coef[k] x^k, fitted by ordinary least squares.
struct PolyFit {
  int degree = 1;
  std::vector<double> coef;  // size degree + 1
  std::vector<double> cov;   // (degree+1)² row-major covariance of coef (scaled by the residual variance)
  double residual_sd = 0.0;  // sqrt(chisq / (n - p)), units of y
  int n = 0;                 // points fitted
  double chisq = 0.0;        // sum of squared residuals

  double Eval(double x) const;
  double Slope(double x) const;
  // Half-widths of the two-sided `level` bands at x (Student t, n - p dof):
  // confidence band of the fitted mean, and prediction band of a new reading.
  double ConfidenceHalfWidth(double x, double level = 0.95) const;
  double PredictionHalfWidth(double x, double level = 0.95) const;
  // x such that Eval(x) = y, searched in [lo, hi] widened by half its span;
  // with no crossing there, the tangent at the nearer end is extrapolated
  // (std::domain_error only for a flat curve).
  double Invert(double y, double lo, double hi) const;
};

PolyFit FitPoly(const std::vector<double>& x, const std::vector<double>& y, int degree);

// Linear and quadratic fits and the choice between them: the quadratic is
// chosen when its extra term is significant (extra-sum-of-squares F test,
// p < alpha) and it narrows the mean prediction band over the data range.
struct ModelChoice {
  PolyFit linear, quadratic;
  int chosen_degree = 1;
  double f_statistic = 0.0, p_value = 1.0;
  double mean_pred_halfwidth_linear = 0.0, mean_pred_halfwidth_quadratic = 0.0;
  std::string reason;
  const PolyFit& chosen() const { return chosen_degree == 2 ? quadratic : linear; }
};

ModelChoice ChooseModel(const std::vector<double>& x, const std::vector<double>& y, double alpha = 0.05);

// Global model: reading = Σ_j κ^j Σ_i c_ij φ_i(f, A), j = 0..2, with
// φ = {1, u, v, u², uv, v²}, u = (f − 11 Hz)/2 Hz, v = (A − 4 mm)/1 mm.
struct GlobalModel {
  std::vector<double> coef;  // 18: index j*6 + i
  double residual_sd = 0.0;
  int n = 0;
  double Eval(double f_hz, double amp_mm, double kappa) const;
  double Invert(double reading_v, double f_hz, double amp_mm, double lo, double hi) const;
};

struct Sample {
  double f_hz, amp_mm, kappa, reading_v;
};
GlobalModel FitGlobal(const std::vector<Sample>& samples);

}  // namespace seedsim::calibration
