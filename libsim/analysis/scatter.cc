#include "analysis/scatter.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

namespace seedsim::analysis {

std::vector<double> CycleFirstHarmonic(const spice::Waveform& force, double freq_hz) {
  std::vector<double> a;
  if (!(freq_hz > 0) || !(force.dt_s > 0) || force.values.empty()) return a;
  const double period = 1.0 / freq_hz, w = 2 * std::numbers::pi * freq_hz;
  const double t_end = force.t0_s + double(force.values.size() - 1) * force.dt_s;
  // Whole cycles [k T, (k+1) T] inside the record, t = 0 being phase zero.
  const long first = long(std::ceil(force.t0_s / period - 1e-9));
  for (long k = first;; ++k) {
    const double from = double(k) * period, to = from + period;
    if (to > t_end + 0.5 * force.dt_s) break;  // a cycle ending within half a sample of the record counts
    // Trapezoidal projection onto e^{-jωt} over the cycle's samples.
    std::complex<double> c = 0.0;
    const auto i0 = std::size_t(std::ceil((from - force.t0_s) / force.dt_s - 1e-9));
    const auto i1 = std::size_t(std::floor((to - force.t0_s) / force.dt_s + 1e-9));
    for (std::size_t i = i0; i <= i1 && i < force.values.size(); ++i) {
      const double t = force.t0_s + double(i) * force.dt_s;
      const double weight = (i == i0 || i == i1) ? 0.5 : 1.0;
      c += weight * force.values[i] * std::exp(std::complex<double>(0.0, -w * t));
    }
    a.push_back(2.0 * std::abs(c) * force.dt_s / period);
  }
  return a;
}

CycleScatter EstimateCycleScatter(const spice::Waveform& force, double freq_hz) {
  CycleScatter s;
  const std::vector<double> a = CycleFirstHarmonic(force, freq_hz);
  s.cycles = int(a.size());
  if (a.size() < 3) return s;
  double mean = 0.0;
  for (double x : a) mean += x;
  mean /= double(a.size());
  double var = 0.0, cov = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    var += (a[i] - mean) * (a[i] - mean);
    if (i + 1 < a.size()) cov += (a[i] - mean) * (a[i + 1] - mean);
  }
  s.mean_amplitude = mean;
  if (!(mean > 0) || !(var > 0)) return s;
  s.cycle_rel = std::sqrt(var / double(a.size() - 1)) / mean;
  s.lag1_correlation = std::clamp(cov / var, -0.9, 0.9);
  return s;
}

double CycleScatter::RelativeScatter(int n) const {
  if (n < 1 || cycle_rel == 0.0) return 0.0;
  const double rho = lag1_correlation;
  double v = 1.0, rk = 1.0;
  for (int k = 1; k < n; ++k) {
    rk *= rho;
    v += 2.0 * (1.0 - double(k) / double(n)) * rk;
  }
  return cycle_rel * std::sqrt(std::max(v, 0.0) / double(n));
}

int CycleScatter::CyclesForBudget(double budget_rel, int max_cycles) const {
  if (!(budget_rel > 0)) return max_cycles;
  // s(n) falls monotonically for n beyond a few cycles; doubling then bisection.
  int hi = 1;
  while (hi < max_cycles && RelativeScatter(hi) > budget_rel) hi *= 2;
  if (hi >= max_cycles) return max_cycles;
  // hi meets the budget and hi / 2 does not (or hi = 1).
  int lo = hi / 2;
  if (lo < 1) return hi;
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    (RelativeScatter(mid) > budget_rel ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace seedsim::analysis
