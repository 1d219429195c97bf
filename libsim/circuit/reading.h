// seedsim::circuit::MeasureReading — the instrument's reading: the mean of
// the chain output over whole vibration cycles in the periodic steady state.
//
// The input is replayed as a block of `block_cycles` cycles, so the steady
// state is periodic with the block's period T. Its slow states are a handful
// of linear first-order modes: the bias stage's coupling capacitor (time
// constant rin·cc ≈ 0.2 s) and the passive RC output (r·c ≈ 0.22 s); every
// other state settles within milliseconds or is refreshed every cycle (the
// envelope detector's hold capacitor).
//
// Method::kShooting (default) finds the periodic state directly:
//  1. a warm-up of `warm_cycles` replays the block's *last* cycles from the
//     operating point, so the fast states reach the block start as they would
//     in the periodic state (the block's predecessor is its own tail);
//  2. each block's waveforms give the slow modes' periodic states exactly:
//     for a first-order mode x' = (u − x)/τ driven by a waveform u(t) the
//     periodic solution is x*(0) = B / (1 − e^{−T/τ}), with B the state a
//     run from x = 0 reaches at T (computed exactly for u linear between
//     ngspice's time points). For the coupling capacitor u = v(input) −
//     v(virtual ground) is set by the earlier, fast stages alone; for the RC
//     output u = v(envelope). τ comes from the loaded circuit's own part
//     values (so altered parts are followed);
//  3. the reading is the mean of the chain output over the block in the
//     periodic state, which is exactly the mean of the envelope (the RC stage
//     has no DC load) — so the RC state does not have to settle — minus the
//     effect of the coupling capacitor's remaining start error e0 on the
//     envelope, G·e0·(τ/T)(1 − e^{−T/τ}) with G the bias stage's gain;
//  4. the next block starts from the last one's end with the slow modes set
//     to their periodic values, until the correction and the other residuals
//     (hold capacitor, bias reference) are below settle_tol_v.
// Method::kFixedPoint (the earlier method, kept as a baseline for `seedsim
// bench`): warm passes with heuristic jumps of the slow modes, then blocks
// from the previous block's end until two successive readings agree.
//
// Thread-safety: uses the Chain it is given (one engine), nothing else.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include <seedsim/circuit/chain.h>

namespace seedsim::circuit {

struct ReadingOptions {
  enum class Method { kShooting, kFixedPoint };
  Method method = Method::kShooting;
  double freq_hz = 11.0;
  bool warm_start = true;
  int warm_cycles = 2;        // cycles of the warm-up (per pass for kFixedPoint)
  int warm_passes = 2;        // kFixedPoint: warm-start passes
  // kShooting: the warm-up and the first block only have to place the slow
  // modes; they run at reltol, limiter tolerance and tmax this many times
  // looser than the chain's (1: no coarse runs). The reading itself always
  // comes from a block at the chain's own accuracy.
  double coarse_factor = 10.0;
  double coarse_max_step_s = 2e-3;
  int coarse_blocks = 2;            // coarse blocks before the first fine one (0: no coarse runs at all)
  // kShooting: after the last coarse block, replay its last this many cycles
  // at fine accuracy before the first fine block, so that block starts from
  // fast states as accurate as its own (0: start from the coarse block's end).
  int fine_tail_cycles = 1;
  int block_cycles = 4;
  int average_cycles = 4;     // reading = mean over the last this many cycles
  int max_cycles = 60;        // total simulated cycles before giving up
  // kShooting: settled when the estimated remaining error is below this, V
  // (the estimate is conservative: `seedsim bench` measures readings settled
  // at 1e-4 within 10 µV of a tight reference); kFixedPoint: when two
  // successive blocks agree within it.
  double settle_tol_v = 1e-4;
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
  // kShooting: the parts whose values set the slow modes' time constants and
  // the bias stage's gain (instance names of the loaded circuit).
  std::string coupling_resistor = "r.xchain.xbias.rin";
  std::string coupling_capacitor = "c.xchain.xbias.cc";
  std::string bias_feedback_resistor = "r.xchain.xbias.rf";  // gain rf/rin
  std::string rc_resistor = "r.xchain.xrc.r1";
  std::string rc_capacitor = "c.xchain.xrc.c1";
  std::string bias_ref_node = "xchain.vref";  // its start/end residual is checked
};

struct ReadingResult {
  double reading_v = 0.0;
  bool settled = false;
  int cycles_simulated = 0;
  int runs = 0;
  std::vector<double> cycle_means_v;  // of the output, last block
  // kShooting diagnostics, V: the last block's mean of the output as
  // simulated, its mean envelope, the coupling-capacitor correction applied
  // and the estimated remaining error of the reading.
  double block_out_mean_v = 0.0;
  double block_env_mean_v = 0.0;
  double coupling_correction_v = 0.0;
  double error_estimate_v = 0.0;
  double wall_s = 0.0;
  long time_points = 0;
  spice::AnalysisResult last_tran;    // the last block's saved vectors
  // How the reading was made: "shooting", "fixed_point" or "split"
  // (circuit/split_reading.h); path_note says why a split reading fell back.
  std::string reading_path = "shooting";
  std::string path_note;
  // Split readings: the front end's frequency points (ngspice .ac), the
  // back-end passes, and each stage node's (min, max) over the block, V.
  long ac_points = 0;
  int passes = 0;
  std::map<std::string, std::pair<double, double>> node_swing_v;
  // Split readings: the linearity guard's figures (stages 1-3): the smallest
  // margin of a guarded node to its rails, V, and the largest slew as a
  // fraction of its op-amp's slew rate.
  double guard_margin_v = 0.0;
  double guard_slew_fraction = 0.0;
};

// Needs sensor waveforms covering max(warm_cycles, block_cycles) periods from t = 0.
ReadingResult MeasureReading(Chain& chain, const spice::Waveform& sensor1_v, const spice::Waveform& sensor2_v,
                             const ReadingOptions& options, const std::vector<std::string>& extra_vectors = {});

// The periodic state at t = 0 of x' = (u − x)/tau over the run's time span,
// u linear between the time points t_s (exact exponential integration).
double FirstOrderPeriodicStart(const std::vector<double>& t_s, const std::vector<double>& u, double tau_s);

// Per-cycle means of y(t) over the whole cycles in [0, t_end].
std::vector<double> CycleMeans(const std::vector<double>& t_s, const std::vector<double>& y, double freq_hz);

}  // namespace seedsim::circuit
