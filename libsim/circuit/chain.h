// seedsim::circuit::Chain — the five-stage signal chain (netlists/chain_bench.cir)
// driven by two sensor waveforms through EXTERNAL sources.
//
// Ownership: a Chain owns its Engine (one private copy of libngspice), so a
// Chain is not thread-safe but different Chains may run in different threads.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <seedsim/spice/engine.h>

namespace seedsim::circuit {

class Chain {
 public:
  struct Options {
    // Test bench netlist, relative to the data dir (see data_dir.h).
    std::string bench_netlist = "netlists/chain_bench.cir";
    std::string sensor1_source = "vsens1";  // EXTERNAL source of sensor 1
    std::string sensor2_source = "vsens2";  // EXTERNAL source of sensor 2
    std::string output_vector = "v(out)";   // the chain's DC output
    // Simulator accuracy: relative tolerance of ngspice (reltol) and the
    // engine's EXTERNAL-source step limiter tolerance.
    double reltol = 1e-4;
    double external_step_rel_tol = 1e-4;
    // Limiter mode: 0 bounds each step's chord deviation; > 0 bounds the
    // chord error seen through a low-pass of this time constant, s (the
    // difference amplifier's pole, 1/(2π·40 Hz) = 4 ms, filters everything
    // the sensors feed in; spice/step_limiter.h).
    double external_filter_tau_s = 0.0;
    // ngspice tmax. 0.25 ms: without sensor noise (which makes the limiter
    // take short steps anyway) 0.5 ms left readings 40 µV off (seedsim bench).
    double max_step_s = 0.25e-3;
    std::vector<std::string> extra_netlist_lines;  // e.g. ".options method=gear"
    // The bench as vetted lines (a scene's CheckSceneNetlist(...).lines, see
    // netlist_check.h); empty: bench_netlist is loaded as a trusted file.
    std::vector<std::string> bench_lines;
  };

  struct Result {
    double reading_v = 0.0;           // mean of the output over the averaging window, V
    double window_from_s = 0.0, window_to_s = 0.0;
    spice::AnalysisResult tran;       // saved vectors (time first)
    long time_points = 0;             // accepted time points
    double wall_s = 0.0;              // wall time of the transient, s
  };

  Chain();
  explicit Chain(Options options);

  // Runs a transient of t_stop_s with the given sensor voltages and returns
  // the mean output over [t_stop_s - average_s, t_stop_s]. `average_s` should
  // be a whole number of vibration periods. `extra_vectors` are saved too;
  // "all" saves every vector.
  Result Run(const spice::Waveform& sensor1_v, const spice::Waveform& sensor2_v, double t_stop_s,
             double average_s, const std::vector<std::string>& extra_vectors = {});

  // Reloads the bench with `.ic` lines for the given nodes (node -> volts;
  // empty clears them) and re-applies the parameter overrides.
  void SetInitialConditions(const std::map<std::string, double>& node_v);
  // Instance/model parameter overrides applied with `alter` (e.g.
  // {"r.xchain.xdiff.r1", 10.1e3}); kept across reloads. Two prefixed forms:
  // "model:NAME:PARAM" (altermod, e.g. "model:d1n4148:is") and
  // "param:SUBCKT PARAM" (alterparam + reset, e.g. "param:opamp gbw": every
  // instance of the subcircuit).
  void SetParams(const std::map<std::string, double>& params);

  // Simulator accuracy for the next runs (reltol, limiter tolerance, tmax;
  // see Options). The reltol takes effect at the next reload of the bench
  // (SetInitialConditions with a different state, or SetParams removing one).
  struct Accuracy {
    double reltol, external_step_rel_tol, max_step_s;
  };
  Accuracy accuracy() const { return {options_.reltol, options_.external_step_rel_tol, options_.max_step_s}; }
  void SetAccuracy(const Accuracy& a);

  spice::Engine& engine() { return engine_; }
  const Options& options() const { return options_; }

 private:
  void LoadBench();
  void ApplyParams();

  Options options_;
  spice::Engine engine_;
  std::map<std::string, double> initial_conditions_;
  std::map<std::string, double> params_;
};

}  // namespace seedsim::circuit
