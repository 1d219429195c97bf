#include "montecarlo/jcgm101.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace seedsim::montecarlo {

namespace {

// Ends of the probabilistically symmetric coverage interval (JCGM 101 §7.7):
// q = pM rounded, r = (M − q)/2 (rounded up when odd), y_low = y_(r),
// y_high = y_(r+q) in the 1-based order statistics. Reorders v.
void IntervalEnds(std::vector<double>& v, double p, double* low, double* high) {
  const std::uint64_t m = v.size();
  const std::uint64_t q = std::uint64_t(std::floor(p * double(m) + 0.5));
  const std::uint64_t r = std::max<std::uint64_t>(1, (m - q + 1) / 2);
  const std::uint64_t lo = r - 1, hi = std::min<std::uint64_t>(m - 1, r + q - 1);
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(lo), v.end());
  *low = v[lo];
  std::nth_element(v.begin() + std::ptrdiff_t(lo), v.begin() + std::ptrdiff_t(hi), v.end());
  *high = v[hi];
}

void MeanSd(const double* v, std::size_t n, double* mean, double* sd) {
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += v[i];
  const double m = s / double(n);
  double ss = 0;
  for (std::size_t i = 0; i < n; ++i) ss += (v[i] - m) * (v[i] - m);
  *mean = m;
  *sd = n > 1 ? std::sqrt(ss / double(n - 1)) : NAN;
}

// Standard deviation of the average of h values (JCGM 101 §7.9.4 f).
double SdOfAverage(const std::vector<BatchStats>& b, double BatchStats::*q) {
  const double h = double(b.size());
  double m = 0;
  for (const auto& s : b) m += s.*q / h;
  double ss = 0;
  for (const auto& s : b) ss += (s.*q - m) * (s.*q - m);
  return std::sqrt(ss / (h * (h - 1)));
}

}  // namespace

double NumericalTolerance(double u, int ndig) {
  if (!(u > 0) || !std::isfinite(u) || ndig < 1) return NAN;
  // u = c × 10^l, 10^(ndig−1) ≤ c < 10^ndig.
  int l = int(std::floor(std::log10(u))) - (ndig - 1);
  double c = std::round(u / std::pow(10.0, l));
  if (c >= std::pow(10.0, ndig)) ++l;  // rounding carried into another digit (e.g. 9.96 -> 10)
  return 0.5 * std::pow(10.0, l);
}

AdaptiveResult RunAdaptiveMonteCarlo(const std::function<double(std::uint64_t)>& model, const AdaptiveOptions& o) {
  if (!(o.coverage > 0 && o.coverage < 1)) throw std::invalid_argument("JCGM 101: coverage probability must be in (0, 1)");
  if (double(o.batch) < 100.0 / (1.0 - o.coverage))
    throw std::invalid_argument("JCGM 101: batch size must be at least 100/(1 - p) = " + std::to_string(100.0 / (1.0 - o.coverage)));
  if (o.ndig < 1) throw std::invalid_argument("JCGM 101: ndig must be >= 1");
  if (o.max_batches < 2) throw std::invalid_argument("JCGM 101: max_batches must be >= 2");
  if (o.threads < 1) throw std::invalid_argument("JCGM 101: threads must be >= 1");
  if (o.min_batches < 2 || o.min_batches > o.max_batches)
    throw std::invalid_argument("JCGM 101: min_batches must be in 2..max_batches");
  AdaptiveResult res;
  std::vector<double> all;  // every model value, batch after batch
  std::vector<double> work;
  const std::uint64_t m = o.batch;
  for (std::uint64_t h = 0; h < o.max_batches; ++h) {
    const std::size_t base = all.size();
    all.resize(base + m);
    const std::uint64_t first = h * m;
    auto fill = [&](std::uint64_t a, std::uint64_t b) {
      for (std::uint64_t i = a; i < b; ++i) all[base + i] = model(first + i);
    };
    if (o.threads == 1) {
      fill(0, m);
    } else {
      std::vector<std::thread> th;
      const std::uint64_t t = std::uint64_t(o.threads);
      for (std::uint64_t k = 0; k < t; ++k) th.emplace_back(fill, m * k / t, m * (k + 1) / t);
      for (auto& x : th) x.join();
    }
    BatchStats b;
    MeanSd(all.data() + base, m, &b.y, &b.u);
    work.assign(all.begin() + std::ptrdiff_t(base), all.end());
    IntervalEnds(work, o.coverage, &b.low, &b.high);
    res.per_batch.push_back(b);
    res.batches = h + 1;
    res.draws = all.size();
    if (res.batches < 2) continue;
    const bool check = res.batches >= o.min_batches;
    res.s_y = SdOfAverage(res.per_batch, &BatchStats::y);
    res.s_u = SdOfAverage(res.per_batch, &BatchStats::u);
    res.s_low = SdOfAverage(res.per_batch, &BatchStats::low);
    res.s_high = SdOfAverage(res.per_batch, &BatchStats::high);
    {  // u(y) of all h·M values from the batch means and sds (equal batch sizes)
      const double hh = double(res.per_batch.size()), mm = double(m);
      double mean = 0, within = 0, between = 0;
      for (const auto& q : res.per_batch) mean += q.y / hh;
      for (const auto& q : res.per_batch) within += (mm - 1) * q.u * q.u, between += mm * (q.y - mean) * (q.y - mean);
      res.y = mean;
      res.u = std::sqrt((within + between) / (hh * mm - 1));
    }
    res.delta = NumericalTolerance(res.u, o.ndig);
    // NaN anywhere compares false: no convergence.
    if (check && 2 * res.s_y <= res.delta && 2 * res.s_u <= res.delta && 2 * res.s_low <= res.delta && 2 * res.s_high <= res.delta) {
      res.converged = true;
      break;
    }
  }
  MeanSd(all.data(), all.size(), &res.y, &res.u);
  res.delta = NumericalTolerance(res.u, o.ndig);
  IntervalEnds(all, o.coverage, &res.low, &res.high);
  return res;
}

GumValidation ValidateGum(double y_gum, double u_gum, double U_gum, const AdaptiveResult& mc, int ndig) {
  GumValidation v;
  v.delta = NumericalTolerance(u_gum, ndig);
  v.d_low = std::fabs(y_gum - U_gum - mc.low);
  v.d_high = std::fabs(y_gum + U_gum - mc.high);
  if (!std::isfinite(y_gum) || !std::isfinite(U_gum) || !std::isfinite(v.delta)) {
    v.verdict = "inconclusive";
    v.why = "the GUM result has no finite positive standard uncertainty";
  } else if (!mc.converged) {
    v.verdict = "inconclusive";
    v.why = "the adaptive Monte Carlo procedure did not stabilise u(y) and the interval ends to the tolerance within " +
            std::to_string(mc.batches) + " batches (" + std::to_string(mc.draws) + " draws)";
  } else if (!std::isfinite(v.d_low) || !std::isfinite(v.d_high)) {
    v.verdict = "inconclusive";
    v.why = "the Monte Carlo interval ends are not finite";
  } else {
    v.verdict = v.d_low <= v.delta && v.d_high <= v.delta ? "validated" : "not validated";
    v.borderline = std::fabs(v.d_low - v.delta) <= 2 * mc.s_low || std::fabs(v.d_high - v.delta) <= 2 * mc.s_high;
  }
  return v;
}

}  // namespace seedsim::montecarlo
