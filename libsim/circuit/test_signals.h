// Synthetic force and sensor waveforms for exercising the circuit before (and
// independently of) the DEM: a periodic train of impulsive peaks on a smooth
// in-contact component. Not a physical model of the seed bed — see libsim/dem
// for that — but it has the features that stress a transient simulator:
// narrow peaks (0.5 ms) recurring at the vibration frequency.
#pragma once

#include <cstdint>

#include "spice/engine.h"

namespace seedsim::circuit {

struct ImpulseTrainOptions {
  double weight_n = 1.0;           // mean force = weight (momentum balance), N
  double freq_hz = 11.0;           // vibration frequency, Hz
  double pulse_width_s = 0.5e-3;   // full width of each half-sine impact, s
  double impact_share = 0.8;       // share of the mean force delivered by impacts (0..1)
  double impact_phase_rad = 1.2;   // phase of the impact within the cycle, rad
  double scatter_rel = 0.0;        // cycle-to-cycle relative scatter of impact amplitude
  std::uint64_t seed = 1;          // seed of the scatter draws
  double duration_s = 2.0;
  double sample_hz = 50'000.0;
};

// The normal force of the seeds on the tray, N, sampled at sample_hz. The
// exact time average over whole cycles is weight_n (scatter is drawn with
// zero mean per pair of cycles, so it is exact over even cycle counts).
spice::Waveform ImpulseTrainForce(const ImpulseTrainOptions& options);

}  // namespace seedsim::circuit
