#include "circuit/test_signals.h"

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

namespace seedsim::circuit {

spice::Waveform ImpulseTrainForce(const ImpulseTrainOptions& o) {
  if (!(o.freq_hz > 0) || !(o.sample_hz > 0) || !(o.duration_s > 0) || !(o.pulse_width_s > 0) ||
      o.pulse_width_s * o.freq_hz >= 1.0 || o.impact_share < 0 || o.impact_share > 1)
    throw std::invalid_argument("ImpulseTrainForce: inconsistent options");
  const double period = 1.0 / o.freq_hz;
  const std::size_t cycles = std::size_t(std::ceil(o.duration_s * o.freq_hz)) + 1;
  // Per-cycle amplitude factors with zero mean over each pair of cycles.
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, o.scatter_rel);
  std::vector<double> factor(cycles, 1.0);
  for (std::size_t c = 0; c + 1 < cycles; c += 2) {
    const double d = o.scatter_rel > 0 ? normal(rng) : 0.0;
    factor[c] = 1.0 + d;
    factor[c + 1] = 1.0 - d;
  }
  spice::Waveform w;
  w.dt_s = 1.0 / o.sample_hz;
  const std::size_t n = std::size_t(std::ceil(o.duration_s * o.sample_hz - 1e-9)) + 1;
  w.values.resize(n);
  // A half-sine of width tw and peak P has area 2 P tw / pi; one per cycle
  // carrying impact_share * W * period.
  const double peak = o.impact_share * o.weight_n * period * std::numbers::pi / (2.0 * o.pulse_width_s);
  const double t_impact = o.impact_phase_rad / (2 * std::numbers::pi) * period;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) * w.dt_s;
    const std::size_t c = std::size_t(std::floor(t / period));
    const double tc = t - double(c) * period - t_impact;
    double f = (1.0 - o.impact_share) * o.weight_n * (1.0 + std::sin(2 * std::numbers::pi * o.freq_hz * t));
    if (tc >= 0.0 && tc <= o.pulse_width_s)
      f += factor[std::min(c, cycles - 1)] * peak * std::sin(std::numbers::pi * tc / o.pulse_width_s);
    w.values[i] = f;
  }
  return w;
}

}  // namespace seedsim::circuit
