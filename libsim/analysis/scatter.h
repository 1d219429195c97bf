// seedsim::analysis::CycleScatter — how much a reading scatters from one
// averaging window to the next because the bed delivers its momentum
// unevenly from cycle to cycle.
//
// The chain's reading follows one number per vibration cycle: the envelope
// detector holds each cycle's trough of the seed force as filtered by the
// difference amplifier's pole (39.8 Hz, first order) and the active low-pass
// (15 Hz Sallen–Key, Q 0.707); stage 3 inverts, so the trough is what it
// detects (netlists/README.md). The bias stage's coupling capacitor takes
// away the mean force of the window being read, so the reading of an n-cycle
// window scatters like the mean of n per-cycle trough depths
//     a_k = (cycle k's mean force) − (cycle k's minimum of the filtered force),
// the mean over a cycle that starts half a cycle after the landing (so a
// landing that comes early or late stays in its cycle, as in the reading's
// block), the minimum over a cycle centred on the mean trough phase. A cycle
// that delivers more momentum reads a deeper trough: the flight phase stays
// near zero force whatever the bed delivered. The series is modelled as
// stationary with lag-one correlation ρ (irregular and period-doubled
// landings show up as ρ < 0, momentum stored over several cycles as ρ > 0). The relative scatter of an
// n-cycle mean is then
//
//     s(n) = (σ_a / mean_a) · √(v(n) / n),
//     v(n) = 1 + 2 Σ_{k=1}^{n-1} (1 − k/n) ρ^k      (AR(1) variance factor),
//
// which is exact for an AR(1) series and otherwise a first-order estimate.
// The estimate is only as good as the cycles it saw: with few cycles ρ is
// uncertain, so |ρ| is capped at 0.9 and the number of cycles is reported.
//
// Why the filtered trough and not each cycle's first harmonic (the series
// used before, still available as Series::kFirstHarmonic): a landing that
// comes a little early or late moves its impulse across a cycle boundary,
// which swings the per-cycle projection by a whole impact while the
// filtered force, and so the reading, hardly moves. At high Γ the bed's
// landings jitter by 1–3 ms, and the first-harmonic series overstated the
// reading scatter: 18 % of the seed signal at 8 cycles for 13 Hz / 5 mm,
// seed #1, κ 1.4, where 16 independent 8-cycle readings of the same
// fluctuating force scatter 0.3 % (this series says 1.8 %).
//
// Thread-safety: plain functions of their inputs.
#pragma once

#include <vector>

#include <seedsim/spice/engine.h>  // spice::Waveform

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

// Which per-cycle series the estimate is built on, and the chain filter the
// trough series models (defaults: the bench's stages 1 and 2).
struct ScatterOptions {
  enum class Series { kChainTrough, kFirstHarmonic };
  Series series = Series::kChainTrough;
  double pole_hz = 39.8;       // stage 1: first-order pole, Hz
  double lowpass_hz = 15.0;    // stage 2: second-order low-pass corner, Hz
  double lowpass_q = 0.7071;   // stage 2: quality factor (Butterworth)
};

// The per-cycle series of `force` (uniformly sampled, N) chosen by
// options.series at freq_hz, and its scatter. Fewer than 3 cycles: cycles < 3
// and zero scatter (not enough to estimate).
CycleScatter EstimateCycleScatter(const spice::Waveform& force, double freq_hz, const ScatterOptions& options = {});

// Trough depths a_k (N) of `force` filtered as options says (see above): the
// filter starts in its steady state at the record's mean; the first whole
// cycle is left out (the filter's memory of the record's start); the two
// windows of each cycle are placed as above. Empty when the record holds
// fewer than 2 whole cycles.
std::vector<double> CycleTroughDepth(const spice::Waveform& force, double freq_hz, const ScatterOptions& options = {});

// First-harmonic amplitudes |F1_k| (N) of every whole cycle of freq_hz
// counted from t = 0 (exposed for tests and reports).
std::vector<double> CycleFirstHarmonic(const spice::Waveform& force, double freq_hz);

}  // namespace seedsim::analysis
