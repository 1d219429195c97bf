// seedsim::circuit::SplitChain — the reading in two parts: the linear front
// end (stages 1-3) in the frequency domain through ngspice's `.ac`, only the
// envelope detector and the RC output (stages 4-5) in an ngspice transient.
//
// Why it is exact. Stages 1-3 (difference amplifier, Sallen-Key low-pass,
// AC-coupled bias stage) stay linear in operation (the guard below checks it
// for every reading). The reading replays a block of `block_cycles`
// vibration cycles over and over, so the input is periodic with the block's
// period T and the periodic steady state of a linear circuit is
//     v(node, t) = v0(node) + Σ_k [H1(k/T) c1_k + H2(k/T) c2_k] e^{2πikt/T},
// with v0 from ngspice's `.op`, H1, H2 the node's responses to the two sensor
// sources from `.ac` (netlists/split_frontend.cir: the chain's stages 1-3,
// unchanged, with the sensor sources carrying the AC excitation) and c_k the
// exact Fourier coefficients of the piecewise-linear sensor waveforms
// (analysis/periodic_response.h). No warm-up, no coarse blocks, no step
// limiter on the impacts: the impacts never reach a transient.
//
// The back end (netlists/split_backend.cir) runs the detector and the RC
// stage in one ngspice transient, driven by v(out_bias) through an EXTERNAL
// source. The detector loads the bias reference (it discharges its hold
// capacitor into the divider node vref) and the bias stage passes a move of
// vref to its output; the back end keeps that load with a real copy of the
// bias stage whose input is held at its DC level: its output is v0 plus the
// response to the move of vref alone, which the back end adds to the drive.
// Steps are fine (fine_max_step_s) only in the detector's conduction windows,
// which an ideal peak detector run over the linear v(out_bias) predicts, and
// coarse (coarse_max_step_s) elsewhere; the start state (hold capacitor, the
// loaded bias reference, the RC output) comes from the same ideal pass. One
// run = one warm-up cycle (the block's last) + the block; the reading is the
// block mean of the envelope (the RC stage has no DC load) minus the
// first-order effect of the bias copy's coupling-capacitor start error, as
// in the shooting reading. The error estimate (hold and bias-reference
// start/end residuals, half the coupling correction) triggers another pass
// from the block's own end state.
//
// The linearity guard: from the frequency-domain waveforms of every guarded
// node (the op-amp outputs of stages 1-3), the smallest margin to the rails
// (0 V and the supply) and the largest slew against its op-amp's slew rate
// (read from the loaded macro-model). Below SplitOptions::rail_margin_v or
// above max_slew_fraction, Measure returns with reading_path "shooting" and a
// note instead of a reading: the caller reads by shooting (pipeline).
//
// Everything the circuit has is still simulated by ngspice: the split only
// decides which analysis simulates which stage. Parts are altered in both
// halves under the full bench's names (SetParams).
//
// Ownership and thread-safety: a SplitChain owns two engines (two private
// copies of libngspice) and is used from one thread; different SplitChains
// may run in different threads.
#pragma once

#include <complex>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "circuit/reading.h"
#include "spice/engine.h"

namespace seedsim::analysis {
class PeriodicTransform;
}

namespace seedsim::circuit {

// What the split reading needs to know of the bench, declared once. The
// defaults describe netlists/chain_bench.cir through its two halves.
struct SplitBench {
  // The bench this describes (relative to the data dir): a scene naming
  // another bench has no split description and is read by shooting.
  std::string bench_netlist = "netlists/chain_bench.cir";
  std::string frontend_netlist = "netlists/split_frontend.cir";
  std::string backend_netlist = "netlists/split_backend.cir";
  // Front end: the sensor sources (ac 1 on one at a time), the node that
  // drives the back end, the bias stage's input (its DC level holds the
  // back end's copy), the bias reference and the supply.
  std::string sensor1_source = "vsens1";
  std::string sensor2_source = "vsens2";
  std::string drive_node = "out_bias";
  std::string bias_input_node = "out_lpf";
  std::string bias_ref_node = "xchain.vref";
  std::string supply_node = "vdd";
  // The linearity guard: op-amp output nodes of stages 1-3, each with its
  // op-amp's slew G-source and integrator capacitor (slew rate = gain / C).
  struct GuardedNode {
    std::string node, slew_source, slew_capacitor;
  };
  std::vector<GuardedNode> guarded = {
      {"out_diff", "g.xchain.xdiff.xu1.g2", "c.xchain.xdiff.xu1.cc"},
      {"out_lpf", "g.xchain.xlpf.xu1.g2", "c.xchain.xlpf.xu1.cc"},
      {"out_bias", "g.xchain.xbias.xu1.g2", "c.xchain.xbias.xu1.cc"}};
  // Back end: the drive source, the copy's input source, the nodes read.
  std::string drive_source = "vlin";
  std::string bias_input_source = "vbiasin";
  std::string envelope_node = "out_env";
  std::string output_node = "out";
  std::string hold_node = "xchain.xenv.h";
  std::string coupling_node = "xchain.xbias.n1";  // the copy's coupling capacitor, at the rin side
  std::string coupling_input = "bias_in";         // ... at the input side
  std::string coupling_ref = "xchain.xbias.nm";   // the copy's virtual ground
  // Parts whose values the back end reads from its loaded circuit.
  std::string coupling_resistor = "r.xchain.xbias.rin";
  std::string coupling_capacitor = "c.xchain.xbias.cc";
  std::string bias_feedback_resistor = "r.xchain.xbias.rf";
  std::string divider_top = "r.xchain.xbias.rb1";
  std::string divider_bottom = "r.xchain.xbias.rb2";
  std::string divider_capacitor = "c.xchain.xbias.cb";
  std::string hold_resistor = "r.xchain.xenv.rd";
  std::string hold_capacitor = "c.xchain.xenv.ch";
  std::string hold_diode_model = "d1n4148";  // its IS leaks the hold capacitor
  std::string rc_resistor = "r.xchain.xrc.r1";
  std::string rc_capacitor = "c.xchain.xrc.c1";
};

struct SplitOptions {
  double freq_hz = 11.0;
  int block_cycles = 4;             // the reading is the mean over the whole block
  double reltol = 1e-4;             // ngspice's, back end
  double fine_max_step_s = 0.5e-3;  // in the detector's conduction windows
  double drive_step_s = 40e-6;      // sample spacing of the drive fed to the back end
  double coarse_max_step_s = 5e-3;  // elsewhere
  // A window opens this long before the ideal detector charges and closes
  // this long after. 1 ms / 2 ms left a skipping-bed reading (64 cycles,
  // seed type 2, 12 Hz / 5 mm, kappa 1.8, force seed 107) 32 µV below tight
  // shooting with an error estimate of 18 µV; 3 ms / 5 ms reads it within
  // 2.3 µV for ~13 % more time points (tests/split_reading_test.cc).
  double window_lead_s = 3e-3;
  double window_lag_s = 5e-3;
  // Front end: `.ac dec` points per decade, interpolated to every harmonic
  // (0: `.ac lin` at every harmonic, exact and slow: the reference), and the
  // highest harmonic kept, Hz (the front end passes < 1e-6 above 5 kHz).
  int ac_points_per_decade = 40;
  double max_harmonic_hz = 5000.0;
  double settle_tol_v = 1e-4;       // another back-end pass above this error estimate
  int max_passes = 3;
  double rail_margin_v = 0.1;       // guard: least margin of a guarded node to its rails
  double max_slew_fraction = 0.1;   // guard: largest slew / the op-amp's slew rate
};

// The ideal peak detector over a periodic drive u (M samples, spacing dt_s):
// the hold voltage follows u while u is above it, else decays towards ref_v
// with time constant tau_s and by leak_v_per_s. `hold_v` is the periodic
// solution at the samples; `charging` the sample ranges [first, last] where it
// follows u (conduction).
struct IdealDetector {
  std::vector<double> hold_v;
  std::vector<std::pair<int, int>> charging;
};
IdealDetector IdealPeakDetector(const std::vector<double>& u, double dt_s, double tau_s, double ref_v,
                                double leak_v_per_s);

class SplitChain {
 public:
  struct Options {
    SplitBench bench;
    std::vector<std::string> extra_netlist_lines;  // e.g. ".options method=gear" (both halves)
  };
  // The front end's periodic response for one block layout and part set.
  struct FrontEnd {
    double period_s = 0.0;
    int harmonics = 0;  // K: H at k/T for k = 0 .. K
    struct Node {
      double v0 = 0.0;                       // operating point, V
      std::vector<std::complex<double>> h1, h2;  // at k/T, k = 0 .. (DC first)
    };
    std::map<std::string, Node> nodes;       // guarded nodes (drive node included)
    double vdd_v = 0.0, bias_input_v = 0.0, bias_ref_v = 0.0;
    double coupling_offset_v = 0.0;          // virtual ground - bias reference at the operating point
    std::vector<double> slew_rate_v_per_s;   // per SplitBench::guarded entry
    long ac_points = 0;
    double wall_s = 0.0;
  };

  explicit SplitChain(Options options);
  ~SplitChain();

  // Overrides as Chain::SetParams, under the full bench's names; each goes
  // to the half (or halves) whose circuit has it. A name neither half has
  // throws SpiceError(kUsage).
  void SetParams(const std::map<std::string, double>& params);

  // The reading of the chain driven by the block [0, block_cycles/f] of the
  // two sensor waveforms (the EXTERNAL sources' values, V, as for Chain).
  // reading_path "split", or "shooting" with path_note when the guard found
  // the front end out of its linear range (no reading then).
  ReadingResult Measure(const spice::Waveform& sensor1_v, const spice::Waveform& sensor2_v,
                        const SplitOptions& options);

  // The front end for a block of period_s with harmonics 0 .. K (cached per
  // part set, period and K).
  const FrontEnd& FrontEndFor(double period_s, int harmonics, const SplitOptions& options);

  spice::Engine& frontend() { return front_; }
  spice::Engine& backend() { return back_; }
  const Options& options() const { return options_; }

 private:
  struct Pass;
  Pass RunBackend(const spice::Waveform& drive, const spice::TranSpec& spec, const std::map<std::string, double>& ic,
                  double bias_input_v, const SplitOptions& o);
  void MeasureBackend(const std::vector<double>& drive_v, const FrontEnd& fe, double h_s, int per_cycle,
                      const SplitOptions& o, ReadingResult& r);
  std::map<std::string, double> NextPassState(const Pass& pass);
  void FinishBackend(Pass& pass, const SplitOptions& o, ReadingResult& r);
  analysis::PeriodicTransform& Transform(int samples);
  void LoadFront();
  void LoadBack(const std::map<std::string, double>& initial_conditions, double reltol);
  std::set<std::string> ApplyParams(spice::Engine& engine, const std::set<std::string>& instances);
  FrontEnd ComputeFrontEnd(double period_s, int harmonics, const SplitOptions& options);
  // Part values of the back end the reading computes with (per part set).
  struct BackParts {
    double rd, ch, leak_v_per_s, r_th, tau_ref_s, rin, tau_c_s, gain_c, tau_rc_s;
  };
  const BackParts& Parts();
  std::unique_ptr<BackParts> parts_;

  Options options_;
  spice::Engine front_, back_;
  std::set<std::string> front_instances_, back_instances_;
  std::set<std::string> applied_front_, applied_back_;  // overrides each half took
  std::map<std::string, double> params_;
  std::string params_key_;
  std::map<std::string, FrontEnd> front_cache_;    // by layout + parts
  std::vector<std::string> front_cache_order_;     // oldest first
  std::map<int, std::unique_ptr<analysis::PeriodicTransform>> transforms_;  // by samples
};

// Every instance name of the loaded circuit, lower case (ngspice `listing e`).
std::set<std::string> InstanceNames(spice::Engine& engine);

}  // namespace seedsim::circuit
