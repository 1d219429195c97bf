// seedsim::circuit::MeasureReading — the instrument's reading: the chain
// output's mean over whole vibration cycles once settled.
//
// Warm start: the slow states are started at their steady state: the RC
// output (time constant ~0.2 s) and the bias stage's coupling capacitor
// (~0.2 s). A short run of `warm_cycles` from the operating point
// gives the envelope detector's mean output (its attack is fast, so it settles
// within a cycle or two); the RC output's steady state is that mean, so it is
// set with `.ic`; the coupling capacitor is set to hold the mean of its
// input minus the bias reference; the envelope hold capacitor starts where
// the warm run left it. Every run spans whole cycles, so a run's final state
// is a state at phase 0 and can start the next run. Then blocks of `block_cycles` are simulated, each starting
// from the previous block's final state, until settling is detected: two
// successive blocks (which replay the same input) give readings closer than
// settle_tol_v and the geometric extrapolation of the remaining change is
// below it too (the extrapolated reading is returned). Without warm start the chain starts from its
// operating point with no initial condition and the same settling test runs.
#pragma once

#include <string>
#include <vector>

#include "circuit/chain.h"

namespace seedsim::circuit {

struct ReadingOptions {
  double freq_hz = 11.0;
  bool warm_start = true;
  int warm_cycles = 2;        // cycles per warm-start pass
  int warm_passes = 2;        // warm-start passes: the first settles the coupling capacitor
  int block_cycles = 4;
  int average_cycles = 4;     // reading = mean over the last this many cycles
  int max_cycles = 60;        // total simulated cycles before giving up
  double settle_tol_v = 1e-4;  // above the simulator's own block-to-block noise at reltol 1e-4
  std::string envelope_vector = "v(out_env)";
  std::string envelope_input = "out_bias";          // node the peak detector follows
  std::string envelope_hold_node = "xchain.xenv.h"; // its hold capacitor; empty: none
  std::string slow_node = "out";  // the chain output (RC capacitor)
  // The bias stage's AC coupling (series capacitor from `coupling_input` to
  // `coupling_node`, feeding a resistor into the virtual ground
  // `coupling_ref`) is also a slow state: its capacitor must hold
  // mean(input) - mean(ref). Empty coupling_node: none.
  std::string coupling_node = "xchain.xbias.n1";
  std::string coupling_input = "out_lpf";
  std::string coupling_ref = "xchain.xbias.nm";
};

struct ReadingResult {
  double reading_v = 0.0;
  bool settled = false;
  int cycles_simulated = 0;
  int runs = 0;
  std::vector<double> cycle_means_v;  // of the output, last block
  double wall_s = 0.0;
  long time_points = 0;
  spice::AnalysisResult last_tran;    // the last block's saved vectors
};

// Needs sensor waveforms covering max(warm_cycles, block_cycles) periods from t = 0.
ReadingResult MeasureReading(Chain& chain, const spice::Waveform& sensor1_v, const spice::Waveform& sensor2_v,
                             const ReadingOptions& options, const std::vector<std::string>& extra_vectors = {});

// Per-cycle means of y(t) over the whole cycles in [0, t_end].
std::vector<double> CycleMeans(const std::vector<double>& t_s, const std::vector<double>& y, double freq_hz);

}  // namespace seedsim::circuit
