#include "montecarlo/decorrelated_lhs.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numeric>

#include <Eigen/Dense>

#include "montecarlo/counter_rng.h"

namespace seedsim::montecarlo {

namespace {

// The key of parameter id's plain LHS permutation (as SampleUniform).
std::uint64_t LhsKey(std::uint64_t seed, std::uint64_t id) { return CounterHash(seed, 0xFFFFFFFFFFFFFFFFull, id); }

Strata PlainStrata(std::uint64_t seed, std::uint64_t n, const std::vector<std::uint64_t>& ids) {
  Strata s(ids.size(), std::vector<std::uint32_t>(n));
  for (std::size_t j = 0; j < ids.size(); ++j) {
    const std::uint64_t key = LhsKey(seed, ids[j]);
    for (std::uint64_t i = 0; i < n; ++i) s[j][i] = std::uint32_t(PermuteIndex(i, n, key));
  }
  return s;
}

// Scores of the strata (n x k): centred ranks.
Eigen::MatrixXd Scores(const Strata& s, std::uint64_t n, const std::vector<double>& table) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(s.size()));
  for (std::size_t j = 0; j < s.size(); ++j)
    for (std::uint64_t i = 0; i < n; ++i) m(Eigen::Index(i), Eigen::Index(j)) = table[s[j][i]];
  return m;
}

Eigen::MatrixXd Correlation(const Eigen::MatrixXd& m) {
  const Eigen::MatrixXd c = m.rowwise() - m.colwise().mean();
  Eigen::MatrixXd t = c.transpose() * c;
  const Eigen::VectorXd d = t.diagonal().cwiseSqrt();
  for (Eigen::Index a = 0; a < t.rows(); ++a)
    for (Eigen::Index b = 0; b < t.cols(); ++b) t(a, b) /= d(a) * d(b);
  return t;
}

double MaxOffDiagonal(const Eigen::MatrixXd& t) {
  double mx = 0;
  for (Eigen::Index a = 0; a < t.rows(); ++a)
    for (Eigen::Index b = a + 1; b < t.cols(); ++b) mx = std::max(mx, std::fabs(t(a, b)));
  return mx;
}

}  // namespace

Strata DecorrelatedStrata(std::uint64_t seed, std::uint64_t n, const std::vector<std::uint64_t>& ids,
                          const DecorrelatedLhsOptions& options) {
  Strata s = PlainStrata(seed, n, ids);
  const std::size_t k = ids.size();
  if (k < 2 || n < 3 || n > options.max_samples) return s;
  std::vector<double> table(n);
  for (std::uint64_t i = 0; i < n; ++i) table[i] = double(i) - 0.5 * double(n - 1);
  Strata best = s;
  double best_r = INFINITY;
  std::vector<std::uint32_t> order(n);
  for (int pass = 0; pass <= options.iterations; ++pass) {
    const Eigen::MatrixXd m = Scores(s, n, table);
    Eigen::MatrixXd t = Correlation(m);
    const double r = MaxOffDiagonal(t);
    if (r < best_r) best_r = r, best = s;
    if (pass == options.iterations || r < 1e-12) break;
    // T = L Lᵀ; with k ≥ n (or nearly singular T) add ε I until it factors.
    Eigen::LLT<Eigen::MatrixXd> llt(t);
    for (double eps = 1e-9; llt.info() != Eigen::Success && eps < 1e3; eps *= 10) {
      t.diagonal().array() += eps;
      llt.compute(t);
    }
    if (llt.info() != Eigen::Success) break;
    // s* = m L⁻ᵀ: columns with identity sample correlation.
    const Eigen::MatrixXd w = llt.matrixL().solve(m.transpose()).transpose();
    for (std::size_t j = 0; j < k; ++j) {
      std::iota(order.begin(), order.end(), 0u);
      const Eigen::Index col = Eigen::Index(j);
      std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
        const double va = w(Eigen::Index(a), col), vb = w(Eigen::Index(b), col);
        return va < vb || (va == vb && a < b);
      });
      for (std::uint64_t r_ = 0; r_ < n; ++r_) s[j][order[r_]] = std::uint32_t(r_);
    }
  }
  return best;
}

std::shared_ptr<const Strata> CachedDecorrelatedStrata(std::uint64_t seed, std::uint64_t n,
                                                       const std::vector<std::uint64_t>& ids,
                                                       const DecorrelatedLhsOptions& options) {
  static std::mutex mu;
  static std::uint64_t c_seed = 0, c_n = 0;
  static std::vector<std::uint64_t> c_ids;
  static int c_iter = -1;
  static std::uint64_t c_max = 0;
  static std::shared_ptr<const Strata> cached;
  std::lock_guard<std::mutex> lock(mu);
  if (!cached || c_seed != seed || c_n != n || c_ids != ids || c_iter != options.iterations ||
      c_max != options.max_samples) {
    cached = std::make_shared<const Strata>(DecorrelatedStrata(seed, n, ids, options));
    c_seed = seed, c_n = n, c_ids = ids, c_iter = options.iterations, c_max = options.max_samples;
  }
  return cached;
}

double MaxRankCorrelation(const Strata& s) {
  double mx = 0;
  if (s.size() < 2 || s[0].size() < 2) return 0.0;
  const double n = double(s[0].size()), mean = (n - 1) / 2, var = n * (n * n - 1) / 12;
  for (std::size_t a = 0; a < s.size(); ++a)
    for (std::size_t b = a + 1; b < s.size(); ++b) {
      double sum = 0;
      for (std::size_t i = 0; i < s[a].size(); ++i) sum += (double(s[a][i]) - mean) * (double(s[b][i]) - mean);
      mx = std::max(mx, std::fabs(sum / var));
    }
  return mx;
}

}  // namespace seedsim::montecarlo
