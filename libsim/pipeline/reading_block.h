// seedsim::pipeline::ReadingBlock — the whole cycles of force a reading
// replays, cut from a longer record so that the block starts in the flight
// phase.
//
// Why: the circuit replays its block periodically (circuit/reading.h), and in
// that periodic state the bias stage's coupling capacitor takes away the
// block's own mean force. A block whose ends cut through a landing splices
// two partial impacts into one: its mean carries a share of an impact more
// or less than the cycles it stands for, and the splice is a glitch the
// envelope detector holds. At Γ ≈ 3.4 the bed lands right at the tray's
// phase 0, so cutting there mattered: 8 cycles of the full DEM at 13 Hz /
// 5 mm (seed #1, κ 1.0, force seed 7) carry 0.895 W from phase 0 and 0.994 W
// from the flight phase, and the reduced model's expected reading moved by
// 3.6 mV (0.9 % of reading) between a phase-0 cut and any cut in flight,
// which agree within 0.15 mV. A real instrument averages a continuous
// output and has no block ends.
//
// Thread-safety: a plain function of its inputs.
#pragma once

#include "dem/force_model.h"

namespace seedsim::pipeline {

struct ReadingBlockResult {
  // The block: `cycles` whole cycles (as many samples as a record of that
  // duration has), t_s re-based to start at half a sample like a fresh
  // record; floor_z_m keeps the tray's position; mean_force_n over the block.
  dem::ForceWaveform force;
  // Time of the block's t = 0 in the tray's motion, s (sensors::Vibration::start_s).
  double start_s = 0.0;
  // Where the block starts in the record, samples.
  std::size_t first_sample = 0;
};

// Cuts `cycles` whole cycles of freq_hz from `record` (t_s from the tray's
// phase 0 of its first cycle), starting half a cycle after the maximum of
// the record's force folded over one cycle (the landing): in the flight
// phase, or, below the flight onset, opposite the force's maximum.
//  - A record that holds less than one cycle more than the block, or that
//    already starts at that phase (within 2 % of a cycle: the reduced model
//    with ForceRequest::window_in_flight), is used from its first sample.
//  - A bed that does not land every cycle (a cycle from that phase with
//    under a tenth of the mean impulse: Γ ≳ 4) is read over the record's
//    first or last whole cycles, whichever carries more impulse.
// The caller cuts the sensors' outputs at first_sample; they are simulated
// over the whole record with a pre-roll (SensorPairOptions::preroll_s), so
// their filters are running where the block starts.
ReadingBlockResult ReadingBlock(const dem::ForceWaveform& record, double freq_hz, int cycles);

}  // namespace seedsim::pipeline
