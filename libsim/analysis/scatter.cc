#include "analysis/scatter.h"

#include "sensors/sensor_pair.h"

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

namespace {

// First-order low-pass 1 / (1 + s/ωp) (bilinear, pre-warped at the pole),
// in place, started in the steady state of a constant input `start`.
void FirstOrderLowPass(std::vector<double>& x, double sample_hz, double pole_hz, double start) {
  const double k = std::tan(std::numbers::pi * pole_hz / sample_hz);
  const double b = k / (1 + k), a1 = (k - 1) / (k + 1);
  double x1 = start, y1 = start;
  for (double& v : x) {
    const double y = b * (v + x1) - a1 * y1;
    x1 = v;
    y1 = y;
    v = y;
  }
}

CycleScatter ScatterOfSeries(const std::vector<double>& a) {
  CycleScatter s;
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

}  // namespace

std::vector<double> CycleTroughDepth(const spice::Waveform& force, double freq_hz, const ScatterOptions& o) {
  std::vector<double> a;
  if (!(freq_hz > 0) || !(force.dt_s > 0) || force.values.size() < 2) return a;
  const double sample_hz = 1.0 / force.dt_s;
  // Samples per cycle (not an integer in general: windows are placed by time).
  const double per_cycle = sample_hz / freq_hz;
  const auto whole = long(std::floor(double(force.values.size() - 1) / per_cycle + 1e-9));
  if (whole < 2) return a;
  const auto used = std::size_t(std::llround(double(whole) * per_cycle));
  double mean = 0.0;
  for (std::size_t i = 0; i < used; ++i) mean += force.values[i];
  mean /= double(used);
  // Stage 1's pole, then stage 2's low-pass, both started at the mean.
  std::vector<double> y = force.values;
  FirstOrderLowPass(y, sample_hz, o.pole_hz, mean);
  sensors::SecondOrderLowPass(y, force.dt_s, o.lowpass_hz, 0.5 / o.lowpass_q, mean);
  // Cycle-folded raw and filtered force (cycles 1.., 256 phase bins): the
  // raw fold's maximum is the landing, the filtered fold's minimum the trough.
  constexpr int kBins = 256;
  std::vector<double> raw(kBins, 0.0), filtered(kBins, 0.0);
  std::vector<int> count(kBins, 0);
  const auto first = std::size_t(std::ceil(per_cycle));
  for (std::size_t i = first; i < used; ++i) {
    const double phase = std::fmod(double(i) / per_cycle, 1.0);
    const int bin = std::min(kBins - 1, int(phase * kBins));
    raw[bin] += force.values[i];
    filtered[bin] += y[i];
    ++count[bin];
  }
  int low = 0, high = 0;
  for (int b = 1; b < kBins; ++b) {
    if (!count[b]) continue;
    if (!count[low] || filtered[b] / count[b] < filtered[low] / count[low]) low = b;
    if (!count[high] || raw[b] / count[b] > raw[high] / count[high]) high = b;
  }
  // Two window series, paired in order, each wholly after the first cycle:
  //  - the cycle's delivered momentum over windows that start half a cycle
  //    after the landing (in flight, so a landing that comes early or late
  //    stays inside its cycle, as in the reading's block, reading_block.h);
  //  - its filtered minimum over windows centred on the mean trough phase.
  auto windows = [&](double start_phase) {
    std::vector<std::pair<std::size_t, std::size_t>> w;
    for (long k = 0;; ++k) {
      const double from = (double(k) + start_phase) * per_cycle, to = from + per_cycle;
      if (from < per_cycle - 1e-9) continue;
      if (to > double(y.size() - 1) + 1e-9) break;
      w.push_back({std::size_t(std::ceil(from)), std::size_t(std::ceil(to))});
    }
    return w;
  };
  const double flight = std::fmod((high + 0.5) / kBins + 0.5, 1.0);
  const auto mean_windows = windows(flight);
  const auto trough_windows = windows(std::fmod((low + 0.5) / kBins + 0.5, 1.0));
  const std::size_t n_pairs = std::min(mean_windows.size(), trough_windows.size());
  for (std::size_t k = 0; k < n_pairs; ++k) {
    // In the chain the coupling capacitor removes the mean force of the
    // window being read, so a cycle that delivers more momentum reads a
    // deeper trough, while the trough itself (the flight phase) stays near
    // zero force.
    double sum = 0.0;
    for (std::size_t i = mean_windows[k].first; i < mean_windows[k].second; ++i) sum += force.values[i];
    double lo = y[trough_windows[k].first];
    for (std::size_t i = trough_windows[k].first; i < trough_windows[k].second; ++i) lo = std::min(lo, y[i]);
    a.push_back(sum / double(mean_windows[k].second - mean_windows[k].first) - lo);
  }
  return a;
}

CycleScatter EstimateCycleScatter(const spice::Waveform& force, double freq_hz, const ScatterOptions& options) {
  return ScatterOfSeries(options.series == ScatterOptions::Series::kFirstHarmonic
                             ? CycleFirstHarmonic(force, freq_hz)
                             : CycleTroughDepth(force, freq_hz, options));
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
