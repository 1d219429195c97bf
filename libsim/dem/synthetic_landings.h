// Test helper (not part of the library): a force record of synthetic
// landings whose impulses are known, for the flight-phase tests of
// dem/waveform_test.cc and pipeline/reading_block_test.cc.
#pragma once

#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include "dem/force_model.h"

namespace seedsim::dem::synthetic {

constexpr double kF = 12.5, kRate = 20000.0, kWeight = 2.0, kWidth = 4e-3, kAmp = 5e-3;  // Hz, Hz, N, s, m

// Landings (triangles kWidth wide) centred at the tray's phase
// `landing_phase` of every cycle of kF. Landing k carries impulse
// W T (1 + q_{k−1} − q_k) (stored momentum passed on; q empty: W T each) and
// is shifted by jitter_s sin(1.7 k); with landing_phase 0 each landing
// straddles a cycle boundary, as the bed's do at Γ ≈ 3.4. t_s from phase 0
// of the record's first cycle + start_phase; floor_z_m = kAmp sin 2π kF t_s.
inline ForceWaveform Landings(int cycles, double landing_phase, double jitter_s, const std::vector<double>& q = {},
                              double start_phase = 0.0) {
  ForceWaveform w;
  w.sample_hz = kRate;
  w.weight_n = kWeight;
  const double period = 1.0 / kF, height = 2.0 * kWeight * period / kWidth;
  const auto n = std::size_t(std::llround(cycles * period * kRate));
  auto q_at = [&](int k) { return k >= 0 && k < int(q.size()) ? q[std::size_t(k)] : 0.0; };
  for (std::size_t i = 0; i < n; ++i) {
    const double t = start_phase * period + (double(i) + 0.5) / kRate;
    double f = 0.0;
    for (int k = -1; k <= cycles + 1; ++k) {
      const double centre = (k + landing_phase) * period + jitter_s * std::sin(1.7 * k);
      const double x = std::fabs(t - centre) / (0.5 * kWidth);
      if (x < 1.0) f += height * (1.0 + q_at(k - 1) - q_at(k)) * (1.0 - x);
    }
    w.t_s.push_back(t);
    w.force_n.push_back(f);
    w.floor_z_m.push_back(kAmp * std::sin(2 * std::numbers::pi * kF * t));
  }
  w.whole_cycles = cycles;
  return w;
}

}  // namespace seedsim::dem::synthetic
