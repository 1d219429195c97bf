#include "montecarlo/sensitivity.h"

#include <cmath>
#include <string>

#include <Eigen/Dense>

namespace seedsim::montecarlo {

ContributionRanking RankContributions(const std::vector<std::vector<double>>& x, const std::vector<double>& y,
                                      const std::vector<InputSet>& sets, const ContributionOptions& options) {
  ContributionRanking out;
  const std::size_t n = y.size();
  const std::size_t p_all = x.empty() ? 0 : x[0].size();
  out.samples = n;
  out.share.assign(p_all, 0.0);
  out.src.assign(p_all, 0.0);
  out.set_share.assign(sets.size(), 0.0);
  if (x.size() != n) {
    out.method = "none (inputs and outputs differ in length)";
    return out;
  }
  // Standardize; keep the columns that vary.
  std::vector<std::size_t> cols;
  std::vector<double> mx(p_all, 0.0), sx(p_all, 0.0);
  for (std::size_t j = 0; j < p_all && n > 1; ++j) {
    double m = 0;
    for (std::size_t i = 0; i < n; ++i) m += x[i][j];
    m /= double(n);
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += (x[i][j] - m) * (x[i][j] - m);
    mx[j] = m;
    sx[j] = std::sqrt(s / double(n - 1));
    if (sx[j] > 0 && sx[j] > 1e-14 * std::fabs(m)) cols.push_back(j);
  }
  const std::size_t p = cols.size();
  out.inputs = p;
  if (p == 0) {
    out.method = "none (no input varies)";
    return out;
  }
  if (n < p + options.min_extra_samples) {
    out.method = "none: " + std::to_string(n) + " samples < " + std::to_string(p) + " varying inputs + " +
                 std::to_string(options.min_extra_samples) + " (too few for a joint regression)";
    return out;
  }
  double my = 0;
  for (double v : y) my += v;
  my /= double(n);
  double sy2 = 0;
  for (double v : y) sy2 += (v - my) * (v - my);
  sy2 /= double(n - 1);
  if (!(sy2 > 0) || !std::isfinite(sy2)) {
    out.method = "none (the output does not vary)";
    return out;
  }
  const double sy = std::sqrt(sy2);
  Eigen::MatrixXd z(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(p));
  Eigen::VectorXd yz(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < p; ++k) z(Eigen::Index(i), Eigen::Index(k)) = (x[i][cols[k]] - mx[cols[k]]) / sx[cols[k]];
    yz(Eigen::Index(i)) = (y[i] - my) / sy;
  }
  const double dof = double(n - 1);
  const Eigen::MatrixXd rxx = z.transpose() * z / dof;
  const Eigen::VectorXd rxy = z.transpose() * yz / dof;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(rxx);
  const Eigen::VectorXd lam = es.eigenvalues();
  const Eigen::MatrixXd& v = es.eigenvectors();
  const double lmax = lam.maxCoeff();
  Eigen::VectorXd sq(lam.size()), isq(lam.size()), inv(lam.size());
  for (Eigen::Index k = 0; k < lam.size(); ++k) {
    const bool keep = lam(k) > options.rank_tolerance * lmax;
    sq(k) = keep ? std::sqrt(lam(k)) : 0.0;
    isq(k) = keep ? 1.0 / std::sqrt(lam(k)) : 0.0;
    inv(k) = keep ? 1.0 / lam(k) : 0.0;
  }
  const Eigen::MatrixXd r_half = v * sq.asDiagonal() * v.transpose();
  const Eigen::VectorXd b_star = v * isq.asDiagonal() * v.transpose() * rxy;  // y on the orthonormal Z*
  const Eigen::VectorXd beta = v * inv.asDiagonal() * v.transpose() * rxy;    // SRC
  double r2 = 0;
  for (std::size_t j = 0; j < p; ++j) {
    double e = 0;
    for (std::size_t k = 0; k < p; ++k) {
      const double a = r_half(Eigen::Index(j), Eigen::Index(k));
      e += a * a * b_star(Eigen::Index(k)) * b_star(Eigen::Index(k));
    }
    out.share[cols[j]] = e;
    out.src[cols[j]] = beta(Eigen::Index(j));
    r2 += e;
  }
  out.r2 = r2;
  const double nn = double(n), pp = double(p);
  out.r2_adjusted = nn - pp - 1 > 0 ? 1.0 - (1.0 - r2) * (nn - 1) / (nn - pp - 1) : NAN;
  out.noise_floor_share = 1.0 / (nn - 1);
  for (std::size_t s = 0; s < sets.size(); ++s)
    for (std::size_t j : sets[s].members)
      if (j < p_all) out.set_share[s] += out.share[j];
  out.supported = true;
  out.method = "relative weights (Johnson 2000) of a linear regression on the standardized inputs: shares add up to R²";
  return out;
}

}  // namespace seedsim::montecarlo
