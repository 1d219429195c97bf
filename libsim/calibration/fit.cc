#include "calibration/fit.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_multifit.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace seedsim::calibration {

namespace {

// Least squares y ≈ X c with covariance; X is n × p row-major.
void LeastSquares(const std::vector<double>& X, const std::vector<double>& y, std::size_t p,
                  std::vector<double>* coef, std::vector<double>* cov, double* chisq) {
  const std::size_t n = y.size();
  if (n <= p) throw std::invalid_argument("calibration fit: need more points than parameters");
  gsl_matrix* Xm = gsl_matrix_alloc(n, p);
  gsl_vector* yv = gsl_vector_alloc(n);
  gsl_vector* c = gsl_vector_alloc(p);
  gsl_matrix* C = gsl_matrix_alloc(p, p);
  for (std::size_t i = 0; i < n; ++i) {
    gsl_vector_set(yv, i, y[i]);
    for (std::size_t j = 0; j < p; ++j) gsl_matrix_set(Xm, i, j, X[i * p + j]);
  }
  gsl_multifit_linear_workspace* work = gsl_multifit_linear_alloc(n, p);
  const int status = gsl_multifit_linear(Xm, yv, c, C, chisq, work);
  gsl_multifit_linear_free(work);
  coef->assign(p, 0.0);
  cov->assign(p * p, 0.0);
  for (std::size_t j = 0; j < p; ++j) {
    (*coef)[j] = gsl_vector_get(c, j);
    for (std::size_t k = 0; k < p; ++k) (*cov)[j * p + k] = gsl_matrix_get(C, j, k);
  }
  gsl_matrix_free(Xm);
  gsl_vector_free(yv);
  gsl_vector_free(c);
  gsl_matrix_free(C);
  if (status) throw std::runtime_error("calibration fit: gsl_multifit_linear failed");
}

}  // namespace

double PolyFit::Eval(double x) const {
  double y = 0.0, xp = 1.0;
  for (double c : coef) {
    y += c * xp;
    xp *= x;
  }
  return y;
}

double PolyFit::Slope(double x) const {
  double s = 0.0, xp = 1.0;
  for (std::size_t k = 1; k < coef.size(); ++k) {
    s += double(k) * coef[k] * xp;
    xp *= x;
  }
  return s;
}

double PolyFit::ConfidenceHalfWidth(double x, double level) const {
  const std::size_t p = coef.size();
  // gsl_multifit_linear returns cov = σ² (XᵀX)⁻¹ with σ² = chisq/(n-p).
  std::vector<double> xv(p);
  double xp = 1.0;
  for (std::size_t k = 0; k < p; ++k, xp *= x) xv[k] = xp;
  double var = 0.0;
  for (std::size_t j = 0; j < p; ++j)
    for (std::size_t k = 0; k < p; ++k) var += xv[j] * cov[j * p + k] * xv[k];
  const double t = gsl_cdf_tdist_Pinv(0.5 + 0.5 * level, double(n - int(p)));
  return t * std::sqrt(std::max(var, 0.0));
}

double PolyFit::PredictionHalfWidth(double x, double level) const {
  const double t = gsl_cdf_tdist_Pinv(0.5 + 0.5 * level, double(n - int(coef.size())));
  const double conf = ConfidenceHalfWidth(x, level) / t;
  return t * std::sqrt(conf * conf + residual_sd * residual_sd);
}

double PolyFit::Invert(double y, double lo, double hi) const {
  // Bisection on the (assumed monotone) bracket, widened a little so a reading
  // just outside the calibrated range still inverts.
  const double span = hi - lo;
  double a = lo - 0.5 * span, b = hi + 0.5 * span;
  double fa = Eval(a) - y, fb = Eval(b) - y;
  if (fa * fb > 0) {
    a = lo;
    b = hi;
    fa = Eval(a) - y;
    fb = Eval(b) - y;
    if (fa * fb > 0) {
      // No crossing in the range (a reading beyond the curve's reach, or a
      // quadratic that turns over): extrapolate along the tangent at the
      // nearer end of the range, so the error is reported, not hidden.
      const double x_end = std::fabs(fa) < std::fabs(fb) ? lo : hi;
      const double slope = Slope(x_end);
      if (slope == 0.0) throw std::domain_error("reading outside the calibration curve's range");
      return x_end + (y - Eval(x_end)) / slope;
    }
  }
  for (int i = 0; i < 200 && b - a > 1e-14 * span; ++i) {
    const double m = 0.5 * (a + b), fm = Eval(m) - y;
    if ((fm < 0) == (fa < 0)) {
      a = m;
      fa = fm;
    } else {
      b = m;
    }
  }
  return 0.5 * (a + b);
}

PolyFit FitPoly(const std::vector<double>& x, const std::vector<double>& y, int degree) {
  if (x.size() != y.size()) throw std::invalid_argument("FitPoly: x and y differ in length");
  const std::size_t p = std::size_t(degree) + 1;
  std::vector<double> X(x.size() * p);
  for (std::size_t i = 0; i < x.size(); ++i) {
    double xp = 1.0;
    for (std::size_t k = 0; k < p; ++k, xp *= x[i]) X[i * p + k] = xp;
  }
  PolyFit f;
  f.degree = degree;
  f.n = int(x.size());
  LeastSquares(X, y, p, &f.coef, &f.cov, &f.chisq);
  f.residual_sd = std::sqrt(f.chisq / double(f.n - int(p)));
  return f;
}

ModelChoice ChooseModel(const std::vector<double>& x, const std::vector<double>& y, double alpha) {
  ModelChoice m;
  m.linear = FitPoly(x, y, 1);
  m.quadratic = FitPoly(x, y, 2);
  const double dof2 = double(m.quadratic.n - 3);
  m.f_statistic = m.quadratic.chisq > 0 ? (m.linear.chisq - m.quadratic.chisq) / (m.quadratic.chisq / dof2)
                                        : (m.linear.chisq > 0 ? 1e300 : 0.0);
  m.p_value = gsl_cdf_fdist_Q(std::max(m.f_statistic, 0.0), 1.0, dof2);
  double sum_l = 0, sum_q = 0;
  for (double xi : x) {
    sum_l += m.linear.PredictionHalfWidth(xi);
    sum_q += m.quadratic.PredictionHalfWidth(xi);
  }
  m.mean_pred_halfwidth_linear = sum_l / double(x.size());
  m.mean_pred_halfwidth_quadratic = sum_q / double(x.size());
  char buf[200];
  if (m.p_value < alpha && m.mean_pred_halfwidth_quadratic < m.mean_pred_halfwidth_linear) {
    m.chosen_degree = 2;
    std::snprintf(buf, sizeof buf, "quadratic: curvature significant (F=%.3g, p=%.2g) and prediction band narrower (%.3g < %.3g V)",
                  m.f_statistic, m.p_value, m.mean_pred_halfwidth_quadratic, m.mean_pred_halfwidth_linear);
  } else {
    m.chosen_degree = 1;
    std::snprintf(buf, sizeof buf, "linear: curvature %s (F=%.3g, p=%.2g); prediction band %.3g V vs %.3g V quadratic",
                  m.p_value < alpha ? "significant but no narrower band" : "not significant", m.f_statistic,
                  m.p_value, m.mean_pred_halfwidth_linear, m.mean_pred_halfwidth_quadratic);
  }
  m.reason = buf;
  return m;
}

namespace {
void GlobalBasis(double f_hz, double amp_mm, double* phi) {
  const double u = (f_hz - 11.0) / 2.0, v = (amp_mm - 4.0) / 1.0;
  phi[0] = 1.0;
  phi[1] = u;
  phi[2] = v;
  phi[3] = u * u;
  phi[4] = u * v;
  phi[5] = v * v;
}
}  // namespace

double GlobalModel::Eval(double f_hz, double amp_mm, double kappa) const {
  double phi[6];
  GlobalBasis(f_hz, amp_mm, phi);
  double y = 0.0, kp = 1.0;
  for (int j = 0; j < 3; ++j, kp *= kappa)
    for (int i = 0; i < 6; ++i) y += coef[std::size_t(j * 6 + i)] * phi[i] * kp;
  return y;
}

double GlobalModel::Invert(double reading_v, double f_hz, double amp_mm, double lo, double hi) const {
  double phi[6];
  GlobalBasis(f_hz, amp_mm, phi);
  PolyFit curve;
  curve.degree = 2;
  curve.coef.assign(3, 0.0);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 6; ++i) curve.coef[std::size_t(j)] += coef[std::size_t(j * 6 + i)] * phi[i];
  return curve.Invert(reading_v, lo, hi);
}

GlobalModel FitGlobal(const std::vector<Sample>& samples) {
  // Only the terms the grid can identify: u² needs 3 distinct frequencies,
  // v² 3 distinct amplitudes (with two levels, v² is the constant again and
  // a least-squares split between them would be arbitrary off the grid).
  std::vector<double> fs, as;
  for (const Sample& s : samples) {
    if (std::find(fs.begin(), fs.end(), s.f_hz) == fs.end()) fs.push_back(s.f_hz);
    if (std::find(as.begin(), as.end(), s.amp_mm) == as.end()) as.push_back(s.amp_mm);
  }
  const bool use[6] = {true, fs.size() >= 2, as.size() >= 2, fs.size() >= 3, fs.size() >= 2 && as.size() >= 2,
                       as.size() >= 3};
  std::vector<int> columns;  // indices j*6 + i of the fitted coefficients
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 6; ++i)
      if (use[i]) columns.push_back(j * 6 + i);
  const std::size_t p = columns.size();
  std::vector<double> X(samples.size() * p), y(samples.size());
  for (std::size_t r = 0; r < samples.size(); ++r) {
    double phi[6];
    GlobalBasis(samples[r].f_hz, samples[r].amp_mm, phi);
    for (std::size_t c = 0; c < p; ++c) {
      const int j = columns[c] / 6, i = columns[c] % 6;
      X[r * p + c] = phi[i] * std::pow(samples[r].kappa, j);
    }
    y[r] = samples[r].reading_v;
  }
  GlobalModel g;
  std::vector<double> coef, cov;
  double chisq = 0.0;
  LeastSquares(X, y, p, &coef, &cov, &chisq);
  g.coef.assign(18, 0.0);
  for (std::size_t c = 0; c < p; ++c) g.coef[std::size_t(columns[c])] = coef[c];
  g.n = int(samples.size());
  g.residual_sd = std::sqrt(chisq / double(g.n - int(p)));
  return g;
}

}  // namespace seedsim::calibration
