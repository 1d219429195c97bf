// seedsim::sensors — the two cantilever force sensors under the tray.
//
// Reading of the differential scheme (paper: "two cantilever force sensors
// back-to-back fixed at the bottom of the seed tray"): both cantilevers are
// clamped to the same vibrating frame, so both feel the same base
// acceleration a(t) = d²z/dt². Sensor 1 carries the tray with the seeds: the
// force on it is m_1 (g + a) + F_n, where F_n is the seeds' normal force on
// the tray. Sensor 2, mounted back to back, carries a matched dummy mass m_2
// and no seeds: m_2 (g + a). With matched sensitivities, masses and
// dynamics, S (m_1 − m_2)(g + a) = 0 and the difference is S F_n: the
// inertia force, several newtons at 13 Hz / 5 mm, cancels, while F_n, which
// is shifted in phase by ψ against the inertia force (the bed lands at a
// phase set by Γ), survives whole. Any mismatch δS, δm, δf_n or phase leaves
// a residue ≈ (δS/S + δm/m) m a + (dynamic terms) that scales with A ω².
//
// Each sensor: force → second-order mechanical response (natural frequency
// f_n, damping ζ; unit gain at DC) → bridge + front-end amplifier
// (sensitivity S in V/N at the chain input, its own noise, band-limited at
// noise_bandwidth_hz) → the front-end's bandwidth (a 2nd-order Butterworth
// at frontend_bandwidth_hz) → output bias → the front-end's output swing
// limits (rails). The rails clip: a sensor driven beyond them loses the top
// of its impacts, so the clipping is reported (SensorSignals::clip), never
// silent. The output impedance is modelled in the bench netlist.
//
// Thread-safety: plain functions of their inputs; safe to call concurrently.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <seedsim/spice/engine.h>  // spice::Waveform: uniformly sampled signal

namespace seedsim::sensors {

struct SensorParams {
  double sensitivity_v_per_n = 0.02;   // at the chain input (bridge × front-end gain), V/N
  double carried_mass_kg = 0.10;       // tray (sensor 1) or dummy (sensor 2) mass, kg
  double natural_freq_hz = 800.0;      // cantilever + mass first mode, Hz
  double damping_ratio = 0.05;         // ζ of the first mode
  double delay_s = 0.0;                // extra phase delay (e.g. from mounting), s
  double output_bias_v = 2.5;          // front-end output at zero force, V
  double output_impedance_ohm = 1000;  // modelled in the bench netlist as a series R, Ω
  double noise_v_per_sqrt_hz = 0.0;    // output noise density, V/√Hz (white before band-limit)
};

struct SensorPairOptions {
  SensorParams sensor1;                // tray + seeds
  SensorParams sensor2;                // matched reference (dummy mass, no seeds)
  double noise_bandwidth_hz = 2000.0;  // noise is low-passed (2nd-order Butterworth) here, Hz
  // The bridge amplifier's bandwidth: a 2nd-order Butterworth low-pass on
  // its output (signal and noise), Hz; 0: unlimited (an ideal amplifier).
  double frontend_bandwidth_hz = 0.0;
  // The front-end's output swing (its own supply less its output stage's
  // headroom), V. Outputs beyond are clipped and counted.
  double rail_low_v = -1e9;
  double rail_high_v = 1e9;
  bool include_gravity = true;         // static load m g on both sensors
  // Seed of the noise draws: sensor 1 draws stream 1, sensor 2 stream 2, sample i
  // of the record draw i of its stream (counter-based, sensors/noise.h).
  std::uint64_t noise_seed = 1;
  // Time the sensors have been vibrating before the record starts, s: their
  // filters run over it on the inertia force (and the record's first seed
  // force) first, so a record that starts part-way into a cycle, or with the
  // static load on, does not start with a step. 0: from rest (the earlier
  // behaviour). The pipeline uses one vibration cycle.
  double preroll_s = 0.0;
};

// The sensor at `temperature_c` (°C): its sensitivity scaled by
// 1 + sensitivity_tc_per_k · (temperature_c − reference_c) (1/K; the bridge's
// gauge factor and the spring's modulus, after the front end's compensation).
// At reference_c the parameters are returned unchanged (bit for bit).
SensorParams AtTemperature(const SensorParams& nominal, double sensitivity_tc_per_k, double temperature_c,
                           double reference_c = 27.0);

// Applies `mismatch` (relative, e.g. 0.01 = 1 %) to sensor 2 relative to
// sensor 1: sensitivity, carried mass, natural frequency, and a phase delay
// of `phase_deg` at `freq_hz`.
SensorPairOptions MismatchedPair(const SensorParams& nominal, double sensitivity_rel, double mass_rel,
                                 double natural_freq_rel, double phase_deg, double freq_hz);

struct Vibration {
  double freq_hz = 11.0;
  double amp_m = 4e-3;  // floor z = amp sin(2π f (t + start_s)) (along the sensing axis)
  // Time of the force record's t = 0 in the tray's motion, s: a record cut
  // from a longer one starts part-way into a cycle (the pipeline starts a
  // reading's block in the flight phase).
  double start_s = 0.0;
};

// How close a sensor output came to the front-end's rails.
struct ClipStats {
  double min_v = 0.0, max_v = 0.0;  // before clipping, V
  double margin_low_v = 0.0;        // min_v − rail_low_v (negative: clipped), V
  double margin_high_v = 0.0;       // rail_high_v − max_v (negative: clipped), V
  std::size_t clipped_samples = 0;
  bool clipped() const { return clipped_samples > 0; }
};

struct SensorSignals {
  spice::Waveform sensor1_v;     // voltage at the chain input, V
  spice::Waveform sensor2_v;
  spice::Waveform inertia_n;     // m_1 a(t): the inertia force on sensor 1, N
  // The inertia residue in (sensor1 − sensor2) without seeds or noise, V:
  // what a perfect difference amplifier would pass of the inertia force.
  spice::Waveform residual_inertia_v;
  ClipStats clip1, clip2;        // sensor 1 and sensor 2 against the rails
};

// Turns the seeds' normal force F_n(t) (N, sampled uniformly; t = 0 is the
// floor phase origin, z = A sin(2πft)) into the two sensor voltages.
SensorSignals SimulateSensors(const spice::Waveform& seed_force_n, const Vibration& vibration,
                              const SensorPairOptions& options);

// Second-order low-pass of unit DC gain (bilinear transform, pre-warped at
// f0), applied in place to samples at interval dt_s, starting in the steady
// state of a constant input `start` (default: the first sample). Used for the
// cantilever response, the noise band-limit and the reading-scatter series
// (analysis/scatter.h).
void SecondOrderLowPass(std::vector<double>& x, double dt_s, double f0_hz, double zeta,
                        std::optional<double> start = std::nullopt);

}  // namespace seedsim::sensors
