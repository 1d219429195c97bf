#include "circuit/reading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <initializer_list>
#include <map>

#include "base/log.h"
#include "base/number_format.h"

namespace seedsim::circuit {

std::vector<double> CycleMeans(const std::vector<double>& t, const std::vector<double>& y, double freq_hz) {
  const double period = 1.0 / freq_hz;
  const int cycles = int(std::floor(t.back() / period + 1e-9));
  std::vector<double> means;
  for (int k = 0; k < cycles; ++k) means.push_back(spice::TimeAverage(t, y, k * period, (k + 1) * period));
  return means;
}

double FirstOrderPeriodicStart(const std::vector<double>& t, const std::vector<double>& u, double tau) {
  if (t.size() != u.size() || t.size() < 2 || !(tau > 0))
    throw spice::SpiceError(spice::ErrorKind::kUsage, "FirstOrderPeriodicStart needs matching vectors and tau > 0",
                            "", {});
  // x(t_{i+1}) = u_{i+1} - s tau + (x_i - u_i + s tau) E, E = exp(-h/tau),
  // s the slope of u on the interval: affine in x_i. From x = 0 the run
  // reaches B at the end; the map over the span is x -> exp(-span/tau) x + B.
  double x = 0.0;
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    const double h = t[i + 1] - t[i];
    if (!(h > 0)) continue;
    const double slope_tau = (u[i + 1] - u[i]) / h * tau;
    x = u[i + 1] - slope_tau + (x - u[i] + slope_tau) * std::exp(-h / tau);
  }
  const double lambda = std::exp(-(t.back() - t.front()) / tau);
  return x / (1.0 - lambda);
}

namespace {

void CheckOptions(const ReadingOptions& o) {
  if (!(o.freq_hz > 0) || o.block_cycles < 2 || o.average_cycles < 1 || o.average_cycles > o.block_cycles ||
      o.warm_cycles < 1 || o.warm_passes < 1)
    throw spice::SpiceError(spice::ErrorKind::kUsage, "bad reading options", "", {});
}

// Every node voltage at the end of a run (node name -> V): the complete state
// to continue from. Vectors saved with "all" carry bare node names.
// Every node voltage at time point `index` of a run.
std::map<std::string, double> StateAt(const spice::AnalysisResult& tran, std::size_t index) {
  std::map<std::string, double> ic;
  for (const auto& vec : tran.vectors) {
    if (vec.unit != "V" || vec.is_complex || vec.real.size() <= index) continue;
    ic[vec.name] = vec.real[index];
  }
  return ic;
}

std::map<std::string, double> FinalState(const spice::AnalysisResult& tran) {
  const std::size_t n = tran.at("time").real.size();
  return n ? StateAt(tran, n - 1) : std::map<std::string, double>{};
}

std::string V(const std::string& node) { return "v(" + node + ")"; }

// The per-cycle means of `vectors` of a run, one "  name: m1 m2 ..." line each
// (debug traces).
std::string CycleMeansTrace(const spice::AnalysisResult& tran, std::initializer_list<const char*> vectors,
                            double freq_hz, int decimals) {
  std::string s;
  for (const char* vec : vectors) {
    s += std::string("\n  ") + vec + ":";
    for (double m : CycleMeans(tran.at("time").real, tran.at(vec).real, freq_hz)) s += " " + base::FormatFixed(m, decimals);
  }
  return s;
}

// Whatever happens, the chain leaves with the accuracy it came with.
struct RestoreAccuracy {
  Chain& chain;
  Chain::Accuracy accuracy;
  ~RestoreAccuracy() {
    try {
      chain.SetAccuracy(accuracy);
    } catch (...) {
    }
  }
};

// Method::kShooting (reading.h): one reading, as a sequence of runs of the
// chain. Used once, by MeasureShooting.
class Shooting {
 public:
  Shooting(Chain& chain, const spice::Waveform& s1, const spice::Waveform& s2, const ReadingOptions& o)
      : chain_(chain), s1_(s1), s2_(s2), o_(o), period_(1.0 / o.freq_hz), block_s_(o.block_cycles * period_),
        coupling_(!o.coupling_node.empty()), fine_(chain.accuracy()) {
    spice::Engine& engine = chain.engine();
    if (coupling_) {
      const double rin = engine.DeviceParameter(o.coupling_resistor, "resistance");
      tau_c_ = rin * engine.DeviceParameter(o.coupling_capacitor, "capacitance");
      gain_c_ = engine.DeviceParameter(o.bias_feedback_resistor, "resistance") / rin;
    }
    tau_r_ = engine.DeviceParameter(o.rc_resistor, "resistance") * engine.DeviceParameter(o.rc_capacitor, "capacitance");
  }

  ReadingResult Run() {
    const auto start = std::chrono::steady_clock::now();
    RestoreAccuracy restore{chain_, fine_};
    EnterCoarseAccuracy();
    chain_.SetInitialConditions({});
    if (o_.warm_start) WarmUp();
    const int warm_and_coarse =
        (o_.warm_start ? std::min(o_.warm_cycles, o_.block_cycles) : 0) + coarse_left_ * o_.block_cycles;
    int fine_cycles = 0;
    while (true) {
      Chain::Result block = chain_.Run(s1_, s2_, block_s_, o_.average_cycles * period_, kSave);
      Account(block, o_.block_cycles);
      const double from = block_s_ - o_.average_cycles * period_;
      r_.block_out_mean_v = block.reading_v;
      r_.block_env_mean_v = spice::TimeAverage(Time(block), block.tran.at(o_.envelope_vector).real, from, block_s_);
      const StartErrors e = BlockStartErrors(block.tran, from);
      std::map<std::string, double> next = FinalState(block.tran);
      if (coarse_) {
        EndCoarseBlock(block, e, next);
        continue;
      }
      fine_cycles += o_.block_cycles;
      EndFineBlock(block, e);
      if (r_.error_estimate_v <= o_.settle_tol_v) {
        r_.settled = true;
        break;
      }
      // The cap counts fine blocks only: the warm-up and coarse blocks are
      // a fixed overhead, whatever the block length.
      if (fine_cycles + o_.block_cycles > std::max(o_.max_cycles - warm_and_coarse, 2 * o_.block_cycles)) break;
      SetSlowModes(next, r_.last_tran);
      chain_.SetInitialConditions(next);
    }
    r_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return std::move(r_);
  }

 private:
  // The remaining errors of a block's start state, V: the coupling
  // capacitor's effect on the envelope's mean (corrected for) and the other
  // residuals (hold capacitor, bias reference; only estimated).
  struct StartErrors {
    double correction = 0.0;
    double residual = 0.0;
  };

  inline static const std::vector<std::string> kSave = {"all"};

  static const std::vector<double>& Time(const Chain::Result& run) { return run.tran.at("time").real; }

  void Account(const Chain::Result& run, int cycles) {
    ++r_.runs;
    r_.cycles_simulated += cycles;
    r_.time_points += run.time_points;
  }

  // Coarse accuracy only with coarse blocks to hand back from: the first
  // fine block is what restores the chain's own accuracy. Without coarse
  // blocks the chain runs at its own accuracy from the start, warm-up included
  // (a coarse warm-up with nothing after it to restore fine accuracy once left
  // every block coarse).
  void EnterCoarseAccuracy() {
    const bool coarse_runs = o_.coarse_factor > 1.0 && o_.coarse_blocks > 0;
    if (coarse_runs)
      chain_.SetAccuracy({std::min(1e-2, fine_.reltol * o_.coarse_factor), fine_.external_step_rel_tol * o_.coarse_factor,
                          std::max(fine_.max_step_s, o_.coarse_max_step_s)});
    coarse_left_ = coarse_runs ? o_.coarse_blocks : 0;
    coarse_ = coarse_left_ > 0;
  }

  // What drives the coupling capacitor: v(input) - v(virtual ground).
  std::vector<double> CouplingDrive(const spice::AnalysisResult& tran) const {
    const auto& vin = tran.at(V(o_.coupling_input)).real;
    const auto& vnm = tran.at(V(o_.coupling_ref)).real;
    std::vector<double> u(vin.size());
    for (std::size_t i = 0; i < u.size(); ++i) u[i] = vin[i] - vnm[i];
    return u;
  }

  // Sets the slow modes of `state` (a run's final state) to their periodic
  // values computed from that run's waveforms.
  void SetSlowModes(std::map<std::string, double>& state, const spice::AnalysisResult& tran) const {
    const auto& t = tran.at("time").real;
    if (coupling_) {
      const double cap_v = FirstOrderPeriodicStart(t, CouplingDrive(tran), tau_c_);  // v(input) - v(node)
      state[o_.coupling_node] = state[o_.coupling_input] - cap_v;
    }
    state[o_.slow_node] = FirstOrderPeriodicStart(t, tran.at(o_.envelope_vector).real, tau_r_);
  }

  // The block's predecessor in the periodic state is its own tail.
  void WarmUp() {
    const int w = std::min(o_.warm_cycles, o_.block_cycles);
    spice::Waveform t1 = s1_, t2 = s2_;
    t1.t0_s -= (o_.block_cycles - w) * period_;
    t2.t0_s -= (o_.block_cycles - w) * period_;
    Chain::Result warm = chain_.Run(t1, t2, w * period_, period_, kSave);
    Account(warm, w);
    std::map<std::string, double> state = FinalState(warm.tran);
    SetSlowModes(state, warm.tran);  // the tail taken as periodic: a first estimate
    chain_.SetInitialConditions(state);
  }

  StartErrors BlockStartErrors(const spice::AnalysisResult& tran, double from) const {
    StartErrors e;
    if (coupling_) {
      const auto& vin = tran.at(V(o_.coupling_input)).real;
      const auto& vnode = tran.at(V(o_.coupling_node)).real;
      const double cap_star = FirstOrderPeriodicStart(tran.at("time").real, CouplingDrive(tran), tau_c_);
      const double e0 = (vin.front() - vnode.front()) - cap_star;  // start error of the capacitor voltage
      // A capacitor voltage too high by e0 lowers the bias stage's input by
      // e0 e^{-t/tau}; the inverting stage lifts its output, and so the
      // envelope, by gain·e0·e^{-t/tau}: the envelope's mean over the
      // averaging window is too high by this much.
      const double window = o_.average_cycles * period_;
      e.correction = gain_c_ * e0 * tau_c_ / window * (std::exp(-from / tau_c_) - std::exp(-block_s_ / tau_c_));
    }
    if (!o_.envelope_hold_node.empty()) {
      // A hold capacitor that starts off its periodic value is refreshed at
      // the next peak: at most one cycle of the window is affected.
      const auto& h = tran.at(V(o_.envelope_hold_node)).real;
      e.residual += std::fabs(h.back() - h.front()) / o_.average_cycles;
    }
    if (!o_.bias_ref_node.empty() && tran.has(V(o_.bias_ref_node))) {
      const auto& vr = tran.at(V(o_.bias_ref_node)).real;
      e.residual += std::fabs(vr.back() - vr.front());
    }
    return e;
  }

  // Hands the first fine block fast states at fine accuracy: replays the
  // coarse block's last cycles at fine accuracy from the coarse state at their
  // start (the block's predecessor in the periodic state is its own tail).
  // Returns the replay's final state.
  std::map<std::string, double> FineTail(const Chain::Result& block) {
    const auto& t = Time(block);
    const int w = std::min(o_.fine_tail_cycles, o_.block_cycles - 1);
    std::size_t k = 0;
    while (k + 1 < t.size() && t[k] < block_s_ - w * period_) ++k;
    const double tail_s = block_s_ - t[k];
    chain_.SetInitialConditions(StateAt(block.tran, k));
    spice::Waveform t1 = s1_, t2 = s2_;
    t1.t0_s -= t[k];
    t2.t0_s -= t[k];
    Chain::Result tail = chain_.Run(t1, t2, tail_s, std::min(period_, tail_s), kSave);
    Account(tail, w);
    if (log::Enabled(log::Level::kDebug))
      log::Debug(base::Format("shooting fine tail: %d cycles from t = %.6f s (%ld points, %.4f s)", w, t[k],
                              tail.time_points, tail.wall_s));
    return FinalState(tail.tran);
  }

  // A coarse block only places the slow modes for the first fine one.
  void EndCoarseBlock(const Chain::Result& block, const StartErrors& e, std::map<std::string, double>& next) {
    coarse_ = --coarse_left_ > 0;
    if (!coarse_) chain_.SetAccuracy(fine_);
    if (!coarse_ && o_.fine_tail_cycles > 0) next = FineTail(block);
    SetSlowModes(next, block.tran);
    chain_.SetInitialConditions(next);
    if (log::Enabled(log::Level::kDebug))
      log::Debug(base::Format("shooting coarse block: env %.7f corr %.3g resid %.3g (%ld points, %.4f s)",
                              r_.block_env_mean_v, e.correction, e.residual, block.time_points, block.wall_s));
  }

  // A fine block gives the reading and its error estimate; keeps its waveforms.
  void EndFineBlock(Chain::Result& block, const StartErrors& e) {
    r_.coupling_correction_v = e.correction;
    // The correction is first order in e0 and assumes the envelope follows
    // a slow shift of its input at once; measured against converged blocks
    // it is right to within about half of itself, which is taken as its
    // uncertainty.
    r_.error_estimate_v = 0.5 * std::fabs(e.correction) + e.residual;
    r_.reading_v = r_.block_env_mean_v - e.correction;
    r_.cycle_means_v = CycleMeans(Time(block), block.tran.at(chain_.options().output_vector).real, o_.freq_hz);
    if (log::Enabled(log::Level::kDebug))
      log::Debug(base::Format("shooting block %d: env %.7f out %.7f corr %.3g est %.3g -> %.7f V (%ld points, %.4f s)",
                              r_.runs, r_.block_env_mean_v, r_.block_out_mean_v, e.correction, r_.error_estimate_v,
                              r_.reading_v, block.time_points, block.wall_s) +
                 CycleMeansTrace(block.tran,
                                 {"v(out_env)", "v(xchain.xenv.h)", "v(xchain.xbias.n1)", "v(out_lpf)", "v(xchain.vref)"},
                                 o_.freq_hz, 7));
    r_.last_tran = std::move(block.tran);
  }

  Chain& chain_;
  const spice::Waveform& s1_;
  const spice::Waveform& s2_;
  const ReadingOptions& o_;
  const double period_;
  const double block_s_;
  const bool coupling_;
  const Chain::Accuracy fine_;  // the chain's own accuracy
  double tau_c_ = 0.0, gain_c_ = 0.0, tau_r_ = 0.0;  // s, V/V, s
  int coarse_left_ = 0;                              // coarse blocks still to run
  bool coarse_ = false;                              // the next block is coarse
  ReadingResult r_;
};

ReadingResult MeasureShooting(Chain& chain, const spice::Waveform& s1, const spice::Waveform& s2,
                              const ReadingOptions& o) {
  return Shooting(chain, s1, s2, o).Run();
}

ReadingResult MeasureFixedPoint(Chain& chain, const spice::Waveform& s1, const spice::Waveform& s2,
                                const ReadingOptions& o, const std::vector<std::string>& extra_vectors) {
  const auto start = std::chrono::steady_clock::now();
  const double period = 1.0 / o.freq_hz;
  const std::string out = chain.options().output_vector;
  auto v = [](const std::string& node) { return "v(" + node + ")"; };

  const bool coupling = !o.coupling_node.empty();
  // Blocks save every node: their final voltages are the circuit's complete
  // state (capacitor charges follow from node voltages), handed to the next
  // block as `.ic`, so a block continues the previous one exactly instead of
  // restarting the fast stages from a DC operating point.
  const std::vector<std::string> save = {"all"};
  ReadingResult r;
  // Initial conditions for the next run: the run's final state (every node
  // voltage), with the slow modes pushed to where their steady state says
  // they belong (`jump`):
  //  - the RC output: in steady state its mean equals its input's mean (no DC
  //    load), so it is shifted by mean(env) - mean(out) over the last cycle;
  //  - the coupling capacitor: no DC flows into the virtual ground, so the
  //    coupling node is shifted by mean(ref) - mean(node);
  //  - the peak detector's hold capacitor, if it holds a stale higher peak,
  //    is lowered by how much its last-cycle maximum exceeds its input's.
  // Each shift removes the slow mode's remaining error at once instead of
  // waiting for its time constant (0.2 s, 0.2 s and 1 s).
  auto next_state = [&](const spice::AnalysisResult& tran, double t_end, bool jump) {
    std::map<std::string, double> ic;
    for (const auto& vec : tran.vectors) {
      if (vec.unit != "V" || vec.is_complex || vec.real.empty()) continue;
      ic[vec.name] = vec.real.back();
    }
    if (!jump) return ic;
    const auto& t = tran.at("time").real;
    auto last_mean = [&](const std::string& vec) {
      return spice::TimeAverage(t, tran.at(vec).real, t_end - period, t_end);
    };
    ic[o.slow_node] += last_mean(o.envelope_vector) - last_mean(v(o.slow_node));
    if (coupling) ic[o.coupling_node] += last_mean(v(o.coupling_ref)) - last_mean(v(o.coupling_node));
    if (!o.envelope_hold_node.empty()) {
      auto last_cycle_max = [&](const std::vector<double>& y) {
        double m = -1e300;
        for (std::size_t i = 0; i < t.size(); ++i)
          if (t[i] >= t_end - period) m = std::max(m, y[i]);
        return m;
      };
      const double stale = last_cycle_max(tran.at(v(o.envelope_hold_node)).real) -
                           last_cycle_max(tran.at(v(o.envelope_input)).real);
      if (stale > 0) ic[o.envelope_hold_node] -= stale;
    }
    return ic;
  };
  auto account = [&](const Chain::Result& run, int cycles) {
    ++r.runs;
    r.cycles_simulated += cycles;
    r.time_points += run.time_points;
  };

  chain.SetInitialConditions({});
  if (o.warm_start) {
    for (int pass = 0; pass < o.warm_passes; ++pass) {
      Chain::Result warm = chain.Run(s1, s2, o.warm_cycles * period, period, save);
      account(warm, o.warm_cycles);
      chain.SetInitialConditions(next_state(warm.tran, o.warm_cycles * period, true));
    }
  }
  std::vector<double> readings;
  while (true) {
    Chain::Result block = chain.Run(s1, s2, o.block_cycles * period, o.average_cycles * period, save);
    account(block, o.block_cycles);
    readings.push_back(block.reading_v);
    if (log::Enabled(log::Level::kDebug))
      log::Debug(base::Format("reading block %zu: %.7f V (%ld points, %.4f s)", readings.size(), block.reading_v,
                              block.time_points, block.wall_s) +
                 CycleMeansTrace(block.tran,
                                 {"v(out)", "v(out_env)", "v(out_bias)", "v(xchain.xenv.h)", "v(xchain.xbias.n1)", "v(out_lpf)"},
                                 o.freq_hz, 5));
    r.cycle_means_v = CycleMeans(block.tran.at("time").real, block.tran.at(out).real, o.freq_hz);
    r.reading_v = block.reading_v;
    r.last_tran = std::move(block.tran);
    // Every block replays the same input from phase 0 and starts from the
    // previous block's final state, so the readings converge geometrically
    // to the periodic steady state whatever the cycle-to-cycle scatter of the
    // input. The remaining error after block k is about d_k q / (1 - q), with
    // d_k the last change and q the ratio of successive changes.
    const std::size_t n = readings.size();
    if (n >= 2) {
      const double d = readings[n - 1] - readings[n - 2];
      double q = 0.5;  // conservative until a ratio can be measured
      if (n >= 3 && readings[n - 2] != readings[n - 3])
        q = std::clamp(std::fabs(d / (readings[n - 2] - readings[n - 3])), 0.0, 0.5);
      const double remaining = d * q / (1.0 - q);
      if (std::fabs(d) < o.settle_tol_v && std::fabs(remaining) < o.settle_tol_v) {
        r.reading_v += remaining;
        r.settled = true;
        break;
      }
      // The simulator's own block-to-block noise (different step sequences
      // from slightly different states, ~5e-5 V here) sets a floor: once the
      // changes stop shrinking geometrically and are within 3 tolerances,
      // the settled reading is the mean of the last two blocks.
      if (n >= 3 && std::fabs(d) < 3 * o.settle_tol_v &&
          std::fabs(d) > 0.5 * std::fabs(readings[n - 2] - readings[n - 3])) {
        r.reading_v = 0.5 * (readings[n - 1] + readings[n - 2]);
        r.settled = true;
        break;
      }
    }
    if (r.cycles_simulated + o.block_cycles > o.max_cycles) break;
    chain.SetInitialConditions(next_state(r.last_tran, o.block_cycles * period, o.warm_start));
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace

ReadingResult MeasureReading(Chain& chain, const spice::Waveform& s1, const spice::Waveform& s2,
                             const ReadingOptions& o, const std::vector<std::string>& extra_vectors) {
  CheckOptions(o);
  if (o.method == ReadingOptions::Method::kShooting) return MeasureShooting(chain, s1, s2, o);
  return MeasureFixedPoint(chain, s1, s2, o, extra_vectors);
}

}  // namespace seedsim::circuit
