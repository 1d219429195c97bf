// seedsim::calibration::CurveInterpolator — the calibration curve at any
// vibration setting (f, A) between the calibrated ones, with an estimate of
// the interpolation's own error.
//
// Physics: the bed's behaviour is set by the dimensionless peak acceleration
// Γ = A ω² / g (the seeds leave the tray once Γ > 1, and the flight, landing
// phase and impulse shape are functions of Γ); the frequency f adds only the
// chain's smooth frequency response. So the curves are interpolated in the
// coordinates (x, f) with x = δ·asinh((Γ − 1)/δ): near the flight onset x ≈
// Γ − 1, far above it x grows like δ·ln Γ (the bed's response changes sharply
// just above Γ = 1 and slowly at large Γ). δ is chosen by leave-one-out.
//
// Model: each setting's fitted curve g_s(κ) = c0 + c1 κ + c2 κ² is sampled at
// three κ nodes (κ_lo, the middle, κ_hi; a quadratic is fixed by them); each
// node's value over (x, f) is a Gaussian process (kriging): a constant mean
// estimated by generalised least squares plus a Matérn covariance with
// length scales ℓ_x, ℓ_f, shared by the three nodes, its amplitude per node by
// maximum likelihood. The prediction passes through every calibrated curve.
// The kernel (ν ∈ {1/2, 3/2, 5/2}), δ, ℓ_x and ℓ_f are chosen by leave-one-out
// cross-validation over the settings (the error of κ̂, % of reading, when a
// setting is predicted from the others); the predictive standard deviation is
// then rescaled so the leave-one-out residuals are, in RMS, one standard
// deviation (an error estimate calibrated on the data, not only the prior).
//
// Thread-safety: a plain value; const methods are safe to use concurrently.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace seedsim::calibration {

// Γ = A ω² / g (g = 9.80665 m/s²), A single amplitude.
double PeakAcceleration(double f_hz, double amp_mm);

struct CurveNode {
  double f_hz = 0, amp_mm = 0;
  std::array<double, 3> coef{};  // reading (V) = c0 + c1 κ + c2 κ², κ in g/cm²
};

struct CurvePrediction {
  std::array<double, 3> coef{};     // interpolated curve
  std::array<double, 3> node_sd_v{};  // error estimate (1 sd) at the κ nodes, V
};

struct CurveInterpolator {
  // Hyperparameters (chosen by FitCurveInterpolator, or read from a table).
  double nu = 1.5;              // Matérn smoothness: 0.5, 1.5 or 2.5
  double warp_delta = 0.2;      // δ of x = δ asinh((Γ − 1)/δ)
  double len_x = 0.3;           // length scale in x
  double len_freq_hz = 4.0;     // length scale in f, Hz
  double sd_scale = 1.0;        // leave-one-out calibration factor of the sd
  std::array<double, 3> kappa_nodes{0.2, 1.0, 1.8};  // g/cm²
  std::vector<CurveNode> nodes;
  // Derived by Prepare(): per κ node the GLS mean, the process sd (ML) and
  // the weights K⁻¹(y − m).
  std::array<double, 3> mean_v{}, process_sd_v{};
  double loo_rms_error_pct = 0.0, loo_max_error_pct = 0.0;  // of the chosen hyperparameters

  bool empty() const { return nodes.size() < 3; }
  // Builds K, its Cholesky factor and the weights from nodes and the
  // hyperparameters. Throws std::invalid_argument for < 3 nodes or nodes at
  // the same (Γ, f).
  void Prepare();
  CurvePrediction Predict(double f_hz, double amp_mm) const;
  // κ̂ from a reading at (f, A), searched in [lo, hi] (PolyFit::Invert).
  double Invert(double reading_v, double f_hz, double amp_mm, double lo, double hi) const;
  // The interpolation's error estimate (1 sd) at (f, A), as an error of κ̂ in
  // % of reading, the largest over `kappas`.
  double ErrorEstimatePct(double f_hz, double amp_mm, const std::vector<double>& kappas) const;

  // Internal state of Prepare().
  std::vector<double> chol_;                 // n×n lower Cholesky factor of the correlation matrix
  std::array<std::vector<double>, 3> alpha_; // K⁻¹ (y − m 1) per node
  std::vector<double> kinv_one_;             // K⁻¹ 1
  double one_kinv_one_ = 0.0;
  double Coordinate(double f_hz, double amp_mm) const;  // x
  double Correlation(double x1, double f1, double x2, double f2) const;
};

// Chooses the hyperparameters by leave-one-out over `nodes` (>= 3 settings;
// fewer: std::invalid_argument) and prepares the interpolator. The κ nodes
// are kappa_lo, (kappa_lo + kappa_hi)/2 and kappa_hi.
CurveInterpolator FitCurveInterpolator(const std::vector<CurveNode>& nodes, double kappa_lo, double kappa_hi);

// One leave-one-out prediction: setting i predicted from the others with the
// interpolator's hyperparameters; the largest |κ̂ − κ|/κ over the κ nodes, %.
double LeaveOneOutErrorPct(const CurveInterpolator& interp, std::size_t i);

}  // namespace seedsim::calibration
