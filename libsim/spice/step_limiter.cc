#include "spice/step_limiter.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace seedsim::spice {

namespace {
constexpr double kReachedFraction = 1e-7;  // of a sample spacing
}

StepLimiter::StepLimiter(Waveform waveform, double rel_tol) : waveform_(std::move(waveform)) {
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
  tolerance_ = rel_tol * (range > 0.0 ? range : 1.0);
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
