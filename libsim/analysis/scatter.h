// seedsim::analysis::CycleScatter — how much a reading scatters from one
// averaging window to the next because the bed delivers its momentum
// unevenly from cycle to cycle.
//
// The chain's reading follows the peaks of the filtered seed force, one per
// vibration cycle (the envelope detector holds each cycle's peak), so the
// reading of an n-cycle window scatters like the mean of n per-cycle
// amplitudes. Per whole cycle k of the force this takes a_k = |F1_k|, the
// amplitude of the force's first harmonic over that cycle (the part of each
// impact the chain's 15–40 Hz low-pass stages pass), and models the cycle
// series as stationary with lag-one correlation ρ (irregular and
// period-doubled landings show up as ρ < 0, momentum stored over several
// cycles as ρ > 0). The relative scatter of an n-cycle mean is then
//
//     s(n) = (σ_a / mean_a) · √(v(n) / n),
//     v(n) = 1 + 2 Σ_{k=1}^{n-1} (1 − k/n) ρ^k      (AR(1) variance factor),
//
// which is exact for an AR(1) series and otherwise a first-order estimate.
// The estimate is only as good as the cycles it saw: with few cycles ρ is
// uncertain, so |ρ| is capped at 0.9 and the number of cycles is reported.
//
// Thread-safety: plain functions of their inputs.
#pragma once

#include <vector>

#include "spice/engine.h"  // spice::Waveform

namespace seedsim::analysis {

struct CycleScatter {
  int cycles = 0;              // whole cycles the estimate used
  double mean_amplitude = 0.0; // mean of a_k, units of the force (N)
  double cycle_rel = 0.0;      // σ_a / mean_a: one cycle's relative scatter
  double lag1_correlation = 0.0;
  // Relative scatter (1 σ) of the mean of n consecutive cycles, s(n) above.
  double RelativeScatter(int n_cycles) const;
  // The fewest cycles n whose s(n) is within budget_rel (capped at max_cycles).
  int CyclesForBudget(double budget_rel, int max_cycles = 4096) const;
};

// Per-cycle first-harmonic amplitudes of `force` (uniformly sampled) over its
// whole cycles of freq_hz counted from t = 0, and their scatter. Fewer than
// 3 whole cycles: cycles < 3 and zero scatter (not enough to estimate).
CycleScatter EstimateCycleScatter(const spice::Waveform& force, double freq_hz);

// a_k for every whole cycle (exposed for tests and reports).
std::vector<double> CycleFirstHarmonic(const spice::Waveform& force, double freq_hz);

}  // namespace seedsim::analysis
