// seedsim::montecarlo — distribution-free statistics of a sample of errors:
// confidence intervals of quantiles from order statistics, and the yield
// against spec curve.
//
// Quantile interval: for N independent draws, the number below the true
// q-quantile ξ_q is Binomial(N, q), so [x_(l), x_(u)] (1-based order
// statistics) covers ξ_q with probability F(u − 1) − F(l − 1), F the binomial
// CDF. l is the largest rank with F(l − 1) ≤ (1 − level)/2, u the smallest
// with F(u − 1) ≥ (1 + level)/2; when no such rank exists inside [1, N] the
// bound is open (NaN: more samples are needed, e.g. above the largest
// sample for p99 with N < 300). Latin hypercube samples are not independent,
// but stratification only narrows the true spread: the interval is conservative.
//
// Yield against spec: the share of all samples (failed ones never pass)
// whose error is ≤ s, as a step function, sampled at ≤ options.max_points
// error values (the sorted sample, thinned evenly).
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace seedsim::montecarlo {

struct OrderStatOptions {
  double level = 0.95;       // coverage of the quantile intervals; default 0.95
  std::size_t max_points = 101;  // points of the yield-vs-spec curve; default 101
};

struct QuantileInterval {
  double lo = 0.0, hi = 0.0;  // NaN where open
  int rank_lo = 0, rank_hi = 0;  // 1-based; 0 where open
  double coverage = 0.0;      // actual coverage probability of [lo, hi] (bounds open: of what is closed)
};

// q in (0, 1); values unsorted, NaN-free.
QuantileInterval QuantileCi(std::vector<double> values, double q, const OrderStatOptions& options = {});

// (spec, yield fraction) pairs, spec ascending; `total` counts the samples
// that never pass too (≥ values.size()).
std::vector<std::pair<double, double>> YieldVsSpec(std::vector<double> values, std::uint64_t total,
                                                   const OrderStatOptions& options = {});

}  // namespace seedsim::montecarlo
