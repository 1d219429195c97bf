#include "montecarlo/surrogate.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "montecarlo/sensitivity.h"

namespace seedsim::montecarlo {

namespace {
double Term(const std::pair<int, int>& t, const std::vector<double>& z) {
  if (t.first < 0) return 1.0;
  if (t.second < 0) return z[std::size_t(t.first)];
  return z[std::size_t(t.first)] * z[std::size_t(t.second)];
}
}  // namespace

double Surrogate::Predict(const std::vector<double>& x) const {
  std::vector<double> z(mean.size(), 0.0);
  for (std::size_t j = 0; j < mean.size() && j < x.size(); ++j) z[j] = sd[j] > 0 ? (x[j] - mean[j]) / sd[j] : 0.0;
  double y = 0;
  for (std::size_t t = 0; t < terms.size(); ++t) y += coef[t] * Term(terms[t], z);
  return y;
}

Surrogate FitSurrogate(const std::vector<std::vector<double>>& x_in, const std::vector<double>& y_in,
                       const SurrogateOptions& options) {
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  for (std::size_t i = 0; i < y_in.size() && i < x_in.size(); ++i)
    if (std::isfinite(y_in[i])) x.push_back(x_in[i]), y.push_back(y_in[i]);
  const std::size_t n = y.size(), p = x.empty() ? 0 : x[0].size();
  if (n < 2 * p + 2) throw std::invalid_argument("surrogate: " + std::to_string(n) + " design samples for " + std::to_string(p) +
                                                 " inputs; needs at least 2p + 2 = " + std::to_string(2 * p + 2));
  Surrogate s;
  s.design_samples = n;
  s.mean.assign(p, 0.0);
  s.sd.assign(p, 0.0);
  for (std::size_t j = 0; j < p; ++j) {
    for (std::size_t i = 0; i < n; ++i) s.mean[j] += x[i][j] / double(n);
    double v = 0;
    for (std::size_t i = 0; i < n; ++i) v += (x[i][j] - s.mean[j]) * (x[i][j] - s.mean[j]);
    s.sd[j] = std::sqrt(v / double(n - 1));
    if (!(s.sd[j] > 1e-14 * std::fabs(s.mean[j]))) s.sd[j] = 0.0;
  }
  // Terms: constant, linear, squares, then interactions of the inputs that matter most.
  const std::size_t cap = std::max<std::size_t>(p + 1, std::size_t(options.max_terms_per_sample * double(n)));
  s.terms.push_back({-1, -1});
  for (std::size_t j = 0; j < p; ++j)
    if (s.sd[j] > 0) s.terms.push_back({int(j), -1});
  if (options.squares)
    for (std::size_t j = 0; j < p && s.terms.size() < cap; ++j)
      if (s.sd[j] > 0) s.terms.push_back({int(j), int(j)});
  if (options.interactions && s.terms.size() < cap) {
    ContributionOptions co;
    co.min_extra_samples = 2;
    const ContributionRanking lin = RankContributions(x, y, {}, co);
    std::vector<std::pair<double, std::pair<int, int>>> pairs;
    for (std::size_t j = 0; j < p; ++j)
      for (std::size_t k = j + 1; k < p; ++k)
        if (s.sd[j] > 0 && s.sd[k] > 0) pairs.push_back({-std::fabs(lin.src[j] * lin.src[k]), {int(j), int(k)}});
    std::sort(pairs.begin(), pairs.end());
    for (const auto& pr : pairs) {
      if (s.terms.size() >= cap) break;
      s.terms.push_back(pr.second);
    }
  }
  const std::size_t m = s.terms.size();
  Eigen::MatrixXd a(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m));
  Eigen::VectorXd b(static_cast<Eigen::Index>(n));
  std::vector<double> z(p);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < p; ++j) z[j] = s.sd[j] > 0 ? (x[i][j] - s.mean[j]) / s.sd[j] : 0.0;
    for (std::size_t t = 0; t < m; ++t) a(Eigen::Index(i), Eigen::Index(t)) = Term(s.terms[t], z);
    b(Eigen::Index(i)) = y[i];
  }
  Eigen::MatrixXd ata = a.transpose() * a;
  const double lam = options.ridge * ata.diagonal().mean();
  for (Eigen::Index t = 1; t < ata.rows(); ++t) ata(t, t) += lam;
  const Eigen::LDLT<Eigen::MatrixXd> f(ata);
  const Eigen::VectorXd c = f.solve(a.transpose() * b);
  s.coef.assign(c.data(), c.data() + c.size());
  const Eigen::VectorXd res = b - a * c;
  const Eigen::MatrixXd minv_at = f.solve(a.transpose());  // m x n
  double press = 0, my = b.mean(), ss = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double h = a.row(Eigen::Index(i)).dot(minv_at.col(Eigen::Index(i)));
    const double e = res(Eigen::Index(i)) / std::max(1e-12, 1.0 - h);
    press += e * e;
    ss += (b(Eigen::Index(i)) - my) * (b(Eigen::Index(i)) - my);
  }
  s.rms_fit = std::sqrt(res.squaredNorm() / double(n));
  s.rms_loo = std::sqrt(press / double(n));
  s.q2 = ss > 0 ? 1.0 - press / ss : NAN;
  return s;
}

SurrogateYield SurrogateYieldOf(const std::vector<Surrogate>& points, const std::function<std::vector<double>(std::uint64_t)>& draw,
                                std::uint64_t samples, double spec, bool keep_worst) {
  SurrogateYield out;
  out.samples = samples;
  double margin = 0;
  for (const auto& s : points) margin = std::max(margin, 2 * s.rms_loo);
  out.error_margin = margin;
  std::uint64_t sure = 0, maybe = 0;
  if (keep_worst) out.worst.reserve(samples);
  for (std::uint64_t i = 0; i < samples; ++i) {
    const std::vector<double> x = draw(i);
    double w = 0;
    for (const auto& s : points) w = std::max(w, std::fabs(s.Predict(x)));
    out.passed += w <= spec;
    sure += w <= spec - margin;
    maybe += w <= spec + margin;
    if (keep_worst) out.worst.push_back(w);
  }
  if (samples) {
    out.yield = double(out.passed) / double(samples);
    out.yield_sure = double(sure) / double(samples);
    out.yield_maybe = double(maybe) / double(samples);
  }
  return out;
}

}  // namespace seedsim::montecarlo
