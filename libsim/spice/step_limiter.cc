#include "spice/step_limiter.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace seedsim::spice {

namespace {
constexpr double kReachedFraction = 1e-7;  // of a sample spacing
}

StepLimiter::StepLimiter(Waveform waveform, double rel_tol, double filter_tau_s)
    : waveform_(std::move(waveform)), filter_tau_s_(filter_tau_s > 0.0 ? filter_tau_s : 0.0) {
  const auto& v = waveform_.values;
  const std::size_t n = v.size();
  const double h = waveform_.dt_s;
  kink_.assign(n, 0.0);
  if (n >= 2 && h > 0.0) {
    // The waveform is held at its end values outside the samples, so the end
    // samples kink by their segment's whole slope.
    for (std::size_t i = 0; i < n; ++i) {
      const double before = i > 0 ? v[i] - v[i - 1] : 0.0;
      const double after = i + 1 < n ? v[i + 1] - v[i] : 0.0;
      kink_[i] = std::fabs(after - before) / h;
    }
  }
  double range = 0.0;
  if (n) {
    auto [mn, mx] = std::minmax_element(v.begin(), v.end());
    range = *mx - *mn;
  }
  range_ = range;
  tolerance_ = rel_tol * (range > 0.0 ? range : 1.0);
  if (filtered() && n >= 2 && h > 0.0) {
    prefix_.assign(n, 0.0);
    for (std::size_t i = 1; i < n; ++i) prefix_[i] = prefix_[i - 1] + 0.5 * (v[i - 1] + v[i]) * h;
  }
  Restart(waveform_.t0_s < 0.0 ? 0.0 : waveform_.t0_s);
}

double StepLimiter::Integral(double t_s) const {
  const auto& v = waveform_.values;
  const double h = waveform_.dt_s;
  if (prefix_.empty()) return 0.0;
  const double x = (t_s - waveform_.t0_s) / h;
  if (x <= 0.0) return (t_s - waveform_.t0_s) * v.front();
  const std::size_t last = v.size() - 1;
  if (x >= double(last)) return prefix_[last] + (t_s - waveform_.end_s()) * v.back();
  const std::size_t i = std::size_t(x);
  const double ti = waveform_.t0_s + double(i) * h;
  return prefix_[i] + 0.5 * (v[i] + waveform_.At(t_s)) * (t_s - ti);
}

double StepLimiter::ChordErrorArea(double t_s, double d_s) const {
  return Integral(t_s + d_s) - Integral(t_s) - 0.5 * (waveform_.At(t_s) + waveform_.At(t_s + d_s)) * d_s;
}

void StepLimiter::Restart(double t_s) {
  area_ = 0.0;
  t_last_ = t_s;
}

void StepLimiter::AcceptedTo(double t_s) {
  if (!filtered()) return;
  if (t_s < t_last_) {  // a new transient
    Restart(t_s);
    return;
  }
  if (t_s == t_last_) return;
  const double d = t_s - t_last_;
  area_ = area_ * std::exp(-d / filter_tau_s_) + ChordErrorArea(t_last_, d);
  t_last_ = t_s;
}

double StepLimiter::Limit(double t_s, double proposed_s) {
  if (!filtered()) return MaxStep(t_s, proposed_s);
  AcceptedTo(t_s);
  const std::size_t n = waveform_.values.size();
  const double h = waveform_.dt_s;
  if (n < 2 || !(h > 0.0) || !(proposed_s > 0.0)) return proposed_s;
  const double budget = tolerance_ * filter_tau_s_;
  auto fits = [&](double d) {
    return std::fabs(area_ * std::exp(-d / filter_tau_s_) + ChordErrorArea(t_s, d)) <= budget;
  };
  if (fits(proposed_s)) return proposed_s;
  // The longest sample-landing step that fits; the next sample always does
  // (no chord error up to it).
  double best = 0.0;
  for (std::size_t j = FirstSampleAfter(t_s); j < n; ++j) {
    const double dist = waveform_.t0_s + double(j) * h - t_s;
    if (dist >= proposed_s) break;
    if (best == 0.0 || fits(dist)) best = dist;
  }
  return best > 0.0 ? best : proposed_s;
}

std::size_t StepLimiter::FirstSampleAfter(double t_s) const {
  const double x = (t_s - waveform_.t0_s) / waveform_.dt_s;
  if (x < 0.0) return 0;
  return std::size_t(std::floor(x + kReachedFraction)) + 1;
}

double StepLimiter::MaxStep(double t_s, double proposed_s) const {
  const std::size_t n = waveform_.values.size();
  const double h = waveform_.dt_s;
  if (n < 2 || !(h > 0.0) || !(proposed_s > 0.0)) return proposed_s;
  const double budget = 4.0 * tolerance_;
  double kink_sum = 0.0;  // kinks of the samples passed so far
  for (std::size_t j = FirstSampleAfter(t_s); j < n; ++j) {
    const double dist = waveform_.t0_s + double(j) * h - t_s;  // to sample j
    // Steps ending in (previous sample, sample j] hold the kinks passed so far.
    if (kink_sum * proposed_s <= budget && dist >= proposed_s) return proposed_s;
    if (kink_sum * dist > budget) {
      // Landing on sample j would break the bound: the longest allowed step
      // ends between the previous sample and j, at budget / kink_sum (which
      // is at least the distance to the previous sample, see below).
      return std::min(proposed_s, budget / kink_sum);
    }
    kink_sum += kink_[j];
    // Steps beyond sample j: allowed up to budget / kink_sum. If that does
    // not reach past sample j, sample j itself is the answer (landing on it
    // is always allowed).
    if (kink_sum * dist >= budget) return dist;
  }
  // Past the last sample the waveform is held: a straight line.
  if (kink_sum > 0.0) return std::min(proposed_s, budget / kink_sum);
  return proposed_s;
}

double StepLimiter::DeviationBound(double t_s, double d_s) const {
  const std::size_t n = waveform_.values.size();
  const double h = waveform_.dt_s;
  if (n < 2 || !(h > 0.0) || !(d_s > 0.0)) return 0.0;
  double kink_sum = 0.0;
  for (std::size_t j = FirstSampleAfter(t_s); j < n; ++j) {
    const double dist = waveform_.t0_s + double(j) * h - t_s;
    if (dist >= d_s * (1.0 - 1e-12)) break;
    kink_sum += kink_[j];
  }
  return kink_sum * d_s / 4.0;
}

double StepLimiter::ChordDeviation(double t_s, double d_s) const {
  const std::size_t n = waveform_.values.size();
  const double h = waveform_.dt_s;
  if (n < 2 || !(h > 0.0) || !(d_s > 0.0)) return 0.0;
  const double v0 = waveform_.At(t_s), v1 = waveform_.At(t_s + d_s);
  double worst = 0.0;
  // The difference between a piecewise-linear function and a chord is
  // piecewise linear, so its extremes sit on the samples.
  const double x0 = (t_s - waveform_.t0_s) / h;
  std::size_t j = x0 < 0.0 ? 0 : std::size_t(std::floor(x0)) + 1;
  for (; j < n; ++j) {
    const double tj = waveform_.t0_s + double(j) * h;
    if (tj >= t_s + d_s) break;
    if (tj <= t_s) continue;
    const double chord = v0 + (v1 - v0) * (tj - t_s) / d_s;
    worst = std::max(worst, std::fabs(waveform_.values[j] - chord));
  }
  return worst;
}

}  // namespace seedsim::spice
