#include "circuit/reading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

namespace seedsim::circuit {

std::vector<double> CycleMeans(const std::vector<double>& t, const std::vector<double>& y, double freq_hz) {
  const double period = 1.0 / freq_hz;
  const int cycles = int(std::floor(t.back() / period + 1e-9));
  std::vector<double> means;
  for (int k = 0; k < cycles; ++k) means.push_back(spice::TimeAverage(t, y, k * period, (k + 1) * period));
  return means;
}

ReadingResult MeasureReading(Chain& chain, const spice::Waveform& s1, const spice::Waveform& s2,
                             const ReadingOptions& o, const std::vector<std::string>& extra_vectors) {
  if (!(o.freq_hz > 0) || o.block_cycles < 2 || o.average_cycles < 1 || o.average_cycles > o.block_cycles ||
      o.warm_cycles < 1 || o.warm_passes < 1)
    throw spice::SpiceError(spice::ErrorKind::kUsage, "bad reading options", "", {});
  const auto start = std::chrono::steady_clock::now();
  const double period = 1.0 / o.freq_hz;
  const std::string out = chain.options().output_vector;
  const bool debug = std::getenv("SEEDSIM_DEBUG_READING") != nullptr;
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
    if (debug) {
      std::fprintf(stderr, "reading block %zu: %.7f V (%ld points, %.4f s)\n  out:", readings.size(), block.reading_v, block.time_points, block.wall_s);
      for (const char* vec : {"v(out)", "v(out_env)", "v(out_bias)", "v(xchain.xenv.h)", "v(xchain.xbias.n1)", "v(out_lpf)"}) {
        std::fprintf(stderr, "\n  %s:", vec);
        for (double m : CycleMeans(block.tran.at("time").real, block.tran.at(vec).real, o.freq_hz)) std::fprintf(stderr, " %.5f", m);
      }
      std::fprintf(stderr, "\n");
    }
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

}  // namespace seedsim::circuit
