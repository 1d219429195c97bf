#include "montecarlo/order_stats.h"

#include <algorithm>
#include <cmath>

#include <gsl/gsl_cdf.h>

namespace seedsim::montecarlo {

QuantileInterval QuantileCi(std::vector<double> v, double q, const OrderStatOptions& options) {
  QuantileInterval out;
  std::sort(v.begin(), v.end());
  const unsigned n = unsigned(v.size());
  const double a = (1 - options.level) / 2;
  // F(k) = P(Binomial(n, q) <= k).
  auto F = [&](int k) { return k < 0 ? 0.0 : k >= int(n) ? 1.0 : gsl_cdf_binomial_P(unsigned(k), q, n); };
  for (int l = int(n); l >= 1; --l)
    if (F(l - 1) <= a) {
      out.rank_lo = l;
      break;
    }
  for (int u = 1; u <= int(n); ++u)
    if (F(u - 1) >= 1 - a) {
      out.rank_hi = u;
      break;
    }
  out.lo = out.rank_lo ? v[std::size_t(out.rank_lo - 1)] : NAN;
  out.hi = out.rank_hi ? v[std::size_t(out.rank_hi - 1)] : NAN;
  out.coverage = (out.rank_hi ? F(out.rank_hi - 1) : 1.0) - (out.rank_lo ? F(out.rank_lo - 1) : 0.0);
  return out;
}

std::vector<std::pair<double, double>> YieldVsSpec(std::vector<double> v, std::uint64_t total, const OrderStatOptions& options) {
  std::vector<std::pair<double, double>> out;
  if (v.empty() || total == 0) return out;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size(), m = std::max<std::size_t>(2, std::min(options.max_points, n));
  for (std::size_t k = 0; k < m; ++k) {
    std::size_t i = (n - 1) * k / (m - 1);
    while (i + 1 < n && v[i + 1] == v[i]) ++i;  // the step's top: every sample at this error passes
    const double y = double(i + 1) / double(total);
    if (!out.empty() && out.back().first == v[i]) continue;
    out.push_back({v[i], y});
  }
  return out;
}

}  // namespace seedsim::montecarlo
