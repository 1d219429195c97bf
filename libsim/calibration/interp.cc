#include "calibration/interp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "calibration/fit.h"

namespace seedsim::calibration {

namespace {

constexpr double kG = 9.80665;  // m/s²
constexpr double kJitter = 1e-10;  // relative, on the correlation matrix's diagonal (conditioning only)

double Matern(double nu, double r) {
  if (nu < 1.0) return std::exp(-r);
  if (nu < 2.0) {
    const double s = std::sqrt(3.0) * r;
    return (1.0 + s) * std::exp(-s);
  }
  const double s = std::sqrt(5.0) * r;
  return (1.0 + s + s * s / 3.0) * std::exp(-s);
}

// In-place lower Cholesky factor of the n×n row-major matrix a.
void Cholesky(std::vector<double>& a, std::size_t n) {
  for (std::size_t j = 0; j < n; ++j) {
    double d = a[j * n + j];
    for (std::size_t k = 0; k < j; ++k) d -= a[j * n + k] * a[j * n + k];
    if (!(d > 0.0)) throw std::invalid_argument("curve interpolation: correlation matrix not positive definite (two settings at the same (Gamma, f)?)");
    const double l = std::sqrt(d);
    a[j * n + j] = l;
    for (std::size_t i = j + 1; i < n; ++i) {
      double s = a[i * n + j];
      for (std::size_t k = 0; k < j; ++k) s -= a[i * n + k] * a[j * n + k];
      a[i * n + j] = s / l;
    }
    for (std::size_t k = j + 1; k < n; ++k) a[j * n + k] = 0.0;
  }
}

// Solves L Lᵀ x = b.
std::vector<double> CholSolve(const std::vector<double>& l, std::size_t n, std::vector<double> b) {
  for (std::size_t i = 0; i < n; ++i) {
    double s = b[i];
    for (std::size_t k = 0; k < i; ++k) s -= l[i * n + k] * b[k];
    b[i] = s / l[i * n + i];
  }
  for (std::size_t i = n; i-- > 0;) {
    double s = b[i];
    for (std::size_t k = i + 1; k < n; ++k) s -= l[k * n + i] * b[k];
    b[i] = s / l[i * n + i];
  }
  return b;
}

double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

double EvalCurve(const std::array<double, 3>& c, double k) { return c[0] + c[1] * k + c[2] * k * k; }

// Quadratic through (k_j, y_j), j = 0..2, as coefficients.
std::array<double, 3> FromNodes(const std::array<double, 3>& k, const std::array<double, 3>& y) {
  std::array<double, 3> c{};
  for (int j = 0; j < 3; ++j) {
    const int a = (j + 1) % 3, b = (j + 2) % 3;
    const double den = (k[j] - k[a]) * (k[j] - k[b]);
    // L_j(κ) = (κ − k_a)(κ − k_b)/den = (κ² − (k_a + k_b) κ + k_a k_b)/den
    c[0] += y[j] * k[a] * k[b] / den;
    c[1] -= y[j] * (k[a] + k[b]) / den;
    c[2] += y[j] / den;
  }
  return c;
}

PolyFit AsPoly(const std::array<double, 3>& c) {
  PolyFit p;
  p.degree = 2;
  p.coef = {c[0], c[1], c[2]};
  return p;
}

struct LooStats {
  double rms_pct = 0, max_pct = 0, z_rms = 0;
};

LooStats LeaveOneOut(const CurveInterpolator& base) {
  LooStats s;
  double ss = 0, zz = 0;
  int n = 0, nz = 0;
  for (std::size_t i = 0; i < base.nodes.size(); ++i) {
    CurveInterpolator other = base;
    other.nodes.erase(other.nodes.begin() + std::ptrdiff_t(i));
    other.sd_scale = 1.0;
    other.Prepare();
    const CurveNode& held = base.nodes[i];
    const CurvePrediction p = other.Predict(held.f_hz, held.amp_mm);
    const PolyFit curve = AsPoly(p.coef);
    for (int j = 0; j < 3; ++j) {
      const double k = base.kappa_nodes[std::size_t(j)];
      const double truth = EvalCurve(held.coef, k);
      double err;
      try {
        err = (curve.Invert(truth, base.kappa_nodes[0], base.kappa_nodes[2]) - k) / k * 100.0;
      } catch (const std::domain_error&) {
        err = 100.0;
      }
      ss += err * err;
      ++n;
      s.max_pct = std::max(s.max_pct, std::fabs(err));
      const double sd = p.node_sd_v[std::size_t(j)];
      if (sd > 0) {
        const double z = (EvalCurve(p.coef, k) - truth) / sd;
        zz += z * z;
        ++nz;
      }
    }
  }
  s.rms_pct = n ? std::sqrt(ss / n) : 0.0;
  s.z_rms = nz ? std::sqrt(zz / nz) : 1.0;
  return s;
}

}  // namespace

double PeakAcceleration(double f_hz, double amp_mm) {
  const double w = 2.0 * M_PI * f_hz;
  return amp_mm * 1e-3 * w * w / kG;
}

double CurveInterpolator::Coordinate(double f_hz, double amp_mm) const {
  return warp_delta * std::asinh((PeakAcceleration(f_hz, amp_mm) - 1.0) / warp_delta);
}

double CurveInterpolator::Correlation(double x1, double f1, double x2, double f2) const {
  const double dx = (x1 - x2) / len_x, df = (f1 - f2) / len_freq_hz;
  return Matern(nu, std::sqrt(dx * dx + df * df));
}

void CurveInterpolator::Prepare() {
  const std::size_t n = nodes.size();
  if (n < 3) throw std::invalid_argument("curve interpolation needs at least 3 calibrated settings, got " + std::to_string(n));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (std::fabs(nodes[i].f_hz - nodes[j].f_hz) < 1e-9 && std::fabs(nodes[i].amp_mm - nodes[j].amp_mm) < 1e-9)
        throw std::invalid_argument("curve interpolation: two calibrated settings at the same f and A");
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = Coordinate(nodes[i].f_hz, nodes[i].amp_mm);
  chol_.assign(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      chol_[i * n + j] = Correlation(x[i], nodes[i].f_hz, x[j], nodes[j].f_hz) + (i == j ? kJitter : 0.0);
  Cholesky(chol_, n);
  kinv_one_ = CholSolve(chol_, n, std::vector<double>(n, 1.0));
  one_kinv_one_ = 0;
  for (double v : kinv_one_) one_kinv_one_ += v;
  for (int j = 0; j < 3; ++j) {
    std::vector<double> y(n);
    for (std::size_t i = 0; i < n; ++i) y[i] = EvalCurve(nodes[i].coef, kappa_nodes[std::size_t(j)]);
    const double m = Dot(kinv_one_, y) / one_kinv_one_;
    for (double& v : y) v -= m;
    alpha_[std::size_t(j)] = CholSolve(chol_, n, y);
    mean_v[std::size_t(j)] = m;
    process_sd_v[std::size_t(j)] = std::sqrt(std::max(Dot(y, alpha_[std::size_t(j)]), 0.0) / double(n - 1));
  }
}

CurvePrediction CurveInterpolator::Predict(double f_hz, double amp_mm) const {
  const std::size_t n = nodes.size();
  if (chol_.size() != n * n || n < 3) throw std::logic_error("CurveInterpolator::Predict before Prepare");
  const double xq = Coordinate(f_hz, amp_mm);
  std::vector<double> k(n);
  for (std::size_t i = 0; i < n; ++i) k[i] = Correlation(xq, f_hz, Coordinate(nodes[i].f_hz, nodes[i].amp_mm), nodes[i].f_hz);
  const std::vector<double> kinv_k = CholSolve(chol_, n, k);
  // Universal-kriging variance factor (constant mean estimated from the data).
  const double u = 1.0 - Dot(kinv_one_, k);
  const double var = std::max(1.0 + kJitter - Dot(k, kinv_k) + u * u / one_kinv_one_, 0.0);
  CurvePrediction p;
  std::array<double, 3> y{};
  for (int j = 0; j < 3; ++j) {
    y[std::size_t(j)] = mean_v[std::size_t(j)] + Dot(k, alpha_[std::size_t(j)]);
    p.node_sd_v[std::size_t(j)] = sd_scale * process_sd_v[std::size_t(j)] * std::sqrt(var);
  }
  p.coef = FromNodes(kappa_nodes, y);
  return p;
}

double CurveInterpolator::Invert(double reading_v, double f_hz, double amp_mm, double lo, double hi) const {
  return AsPoly(Predict(f_hz, amp_mm).coef).Invert(reading_v, lo, hi);
}

double CurveInterpolator::ErrorEstimatePct(double f_hz, double amp_mm, const std::vector<double>& kappas) const {
  const CurvePrediction p = Predict(f_hz, amp_mm);
  const std::array<double, 3>& kn = kappa_nodes;
  double worst = 0.0;
  for (double k : kappas) {
    // The curve at κ is Σ L_j(κ) y_j; the nodes' errors are independent processes.
    double var = 0.0;
    for (int j = 0; j < 3; ++j) {
      const int a = (j + 1) % 3, b = (j + 2) % 3;
      const double l = (k - kn[std::size_t(a)]) * (k - kn[std::size_t(b)]) /
                       ((kn[std::size_t(j)] - kn[std::size_t(a)]) * (kn[std::size_t(j)] - kn[std::size_t(b)]));
      var += l * l * p.node_sd_v[std::size_t(j)] * p.node_sd_v[std::size_t(j)];
    }
    const double slope = std::fabs(p.coef[1] + 2.0 * p.coef[2] * k);
    if (slope > 0) worst = std::max(worst, std::sqrt(var) / slope / k * 100.0);
  }
  return worst;
}

double LeaveOneOutErrorPct(const CurveInterpolator& interp, std::size_t i) {
  CurveInterpolator other = interp;
  other.nodes.erase(other.nodes.begin() + std::ptrdiff_t(i));
  other.Prepare();
  const CurveNode& held = interp.nodes.at(i);
  const PolyFit curve = AsPoly(other.Predict(held.f_hz, held.amp_mm).coef);
  double worst = 0;
  for (double k : interp.kappa_nodes) {
    const double kh = curve.Invert(EvalCurve(held.coef, k), interp.kappa_nodes[0], interp.kappa_nodes[2]);
    worst = std::max(worst, std::fabs((kh - k) / k * 100.0));
  }
  return worst;
}

CurveInterpolator FitCurveInterpolator(const std::vector<CurveNode>& nodes, double kappa_lo, double kappa_hi) {
  if (nodes.size() < 3)
    throw std::invalid_argument("curve interpolation needs at least 3 calibrated settings, got " + std::to_string(nodes.size()));
  CurveInterpolator base;
  base.nodes = nodes;
  base.kappa_nodes = {kappa_lo, 0.5 * (kappa_lo + kappa_hi), kappa_hi};
  // Candidate hyperparameters; leave-one-out (need >= 4 settings) picks the
  // best, ties to the first.
  double xmin = 1e300, xmax = -1e300, fmin = 1e300, fmax = -1e300;
  for (const CurveNode& c : nodes) {
    fmin = std::min(fmin, c.f_hz);
    fmax = std::max(fmax, c.f_hz);
  }
  const double deltas[] = {0.05, 0.1, 0.2, 0.5, 1e3};
  const double nus[] = {0.5, 1.5, 2.5};
  const double lx_rel[] = {0.05, 0.1, 0.2, 0.35, 0.6, 1.0, 2.0};
  const double lf_rel[] = {0.125, 0.25, 0.5, 1.0, 2.0, 4.0};
  const double f_span = std::max(fmax - fmin, 1.0);
  CurveInterpolator best;
  double best_score = std::numeric_limits<double>::infinity();
  for (double delta : deltas) {
    base.warp_delta = delta;
    xmin = 1e300;
    xmax = -1e300;
    for (const CurveNode& c : nodes) {
      const double x = base.Coordinate(c.f_hz, c.amp_mm);
      xmin = std::min(xmin, x);
      xmax = std::max(xmax, x);
    }
    const double x_span = std::max(xmax - xmin, 1e-6);
    for (double nu : nus)
      for (double lx : lx_rel)
        for (double lf : lf_rel) {
          CurveInterpolator c = base;
          c.nu = nu;
          c.len_x = lx * x_span;
          c.len_freq_hz = lf * f_span;
          double score;
          try {
            if (nodes.size() < 4) {
              c.Prepare();
              score = 0.0;
            } else {
              score = LeaveOneOut(c).rms_pct;
            }
          } catch (const std::invalid_argument&) {
            continue;  // ill-conditioned for these length scales
          }
          if (score < best_score) {
            best_score = score;
            best = c;
          }
          if (nodes.size() < 4) break;
        }
  }
  if (!std::isfinite(best_score)) throw std::invalid_argument("curve interpolation: no usable kernel for these settings");
  if (nodes.size() >= 4) {
    const LooStats s = LeaveOneOut(best);
    best.loo_rms_error_pct = s.rms_pct;
    best.loo_max_error_pct = s.max_pct;
    if (std::isfinite(s.z_rms) && s.z_rms > 0) best.sd_scale = s.z_rms;
  }
  best.Prepare();
  return best;
}

}  // namespace seedsim::calibration
