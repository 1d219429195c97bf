// `seedsim chain`: the five-stage chain driven by a synthetic impulse-train
// force through two sensors, for a list of bed weights. Until the scene
// pipeline exists this is the end-to-end job: force -> sensors -> ngspice ->
// reading, with a Markdown report.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "seedsim/output.h"

#include "circuit/chain.h"
#include "circuit/test_signals.h"
#include "pipeline/pipeline.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"

namespace seedsim::app {
namespace {

namespace fs = std::filesystem;

struct ChainArgs {
  double freq_hz = 11.0;
  double amp_mm = 4.0;
  std::vector<double> weights_n = {0.0, 0.2, 0.6, 1.0, 1.4, 1.8};
  double duration_s = 2.0;
  double average_s = 0.0;  // 0: the last whole cycles covering half the run
  double sensitivity_v_per_n = 0.02;
  double sensor_bias_v = 0.0;  // the bench netlist adds the 2.5 V front-end bias
  double tray_mass_kg = 0.1;
  double inertia_phase_rad = 0.6;
  std::string out_dir;
  bool json = false;
};

void RunChain(const ChainArgs& a) {
  // The same ranges as the scene keys (vibration.freq_hz, vibration.amp_mm,
  // force.duration_s); every number finite, so nothing reaches the impulse
  // train or ngspice that they would refuse as an internal error.
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(a.freq_hz, 5.0, 20.0)) throw UsageError("--freq-hz must be in 5..20 Hz");
  if (!in(a.amp_mm, 0.0, 10.0)) throw UsageError("--amp-mm must be in 0..10 mm");
  if (!in(a.duration_s, 0.05, 60.0)) throw UsageError("--duration-s must be in 0.05..60 s");
  if (!in(a.average_s, 0.0, 60.0)) throw UsageError("--average-s must be in 0..60 s (0: half the run)");
  if (!in(a.sensitivity_v_per_n, 1e-6, 10.0)) throw UsageError("--sensitivity-v-per-n must be in 1e-6..10 V/N");
  if (!in(a.sensor_bias_v, -5.0, 5.0)) throw UsageError("--sensor-bias-v must be in -5..5 V");
  if (a.weights_n.empty()) throw UsageError("--weights-n must not be empty");
  for (double w : a.weights_n)
    if (!in(w, 0.0, 100.0)) throw UsageError("--weights-n: weights must be in 0..100 N");
  const double period = 1.0 / a.freq_hz;
  double average_s = a.average_s;
  if (average_s <= 0) average_s = period * std::floor(0.5 * a.duration_s / period);
  if (average_s <= 0 || average_s > a.duration_s)
    throw UsageError("--average-s must be in (0, --duration-s]");

  circuit::Chain chain;
  const double omega = 2 * std::numbers::pi * a.freq_hz;
  const double inertia_amp_n = a.tray_mass_kg * a.amp_mm * 1e-3 * omega * omega;
  nlohmann::json points = nlohmann::json::array();
  std::ostringstream table;
  table << "| weight (N) | reading (V) | time points | wall (s) |\n|---:|---:|---:|---:|\n";
  const auto start = std::chrono::steady_clock::now();
  for (double weight : a.weights_n) {
    circuit::ImpulseTrainOptions o;
    o.weight_n = weight;
    o.freq_hz = a.freq_hz;
    o.duration_s = a.duration_s;
    spice::Waveform force = circuit::ImpulseTrainForce(o);
    // Sensor 1 carries the tray's inertia force and the seeds' force, sensor 2
    // the inertia force only (a stand-in for the sensor model of issue 4).
    spice::Waveform s1 = force, s2 = force;
    for (std::size_t i = 0; i < force.values.size(); ++i) {
      const double t = double(i) * force.dt_s;
      const double inertia = inertia_amp_n * std::sin(omega * t + a.inertia_phase_rad);
      s1.values[i] = a.sensor_bias_v + a.sensitivity_v_per_n * (inertia + force.values[i]);
      s2.values[i] = a.sensor_bias_v + a.sensitivity_v_per_n * inertia;
    }
    circuit::Chain::Result r = chain.Run(s1, s2, a.duration_s, average_s);
    std::fprintf(ResultStream(a.json), "seedsim chain: weight %.3f N -> reading %.6f V (%ld points, %.3f s)\n", weight,
                 r.reading_v, r.time_points, r.wall_s);
    points.push_back({{"weight_n", weight}, {"reading_v", r.reading_v},
                      {"time_points", r.time_points}, {"wall_s", r.wall_s}});
    char row[200];
    std::snprintf(row, sizeof row, "| %.3f | %.6f | %ld | %.3f |\n", weight, r.reading_v,
                  r.time_points, r.wall_s);
    table << row;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::json summary = {{"freq_hz", a.freq_hz},       {"amp_mm", a.amp_mm},
                            {"duration_s", a.duration_s}, {"average_s", average_s},
                            {"points", points},           {"wall_s", wall}};
  AddVersionKeys(summary);
  if (!a.out_dir.empty()) {
    std::ostringstream md;
    md << "# seedsim chain report\n\n"
       << "Synthetic impulse-train force (0.5 ms half-sine impacts, 80 % of the mean force) at f = "
       << a.freq_hz << " Hz; tray inertia force amplitude " << inertia_amp_n << " N (tray mass "
       << a.tray_mass_kg << " kg, A = " << a.amp_mm << " mm) on both sensors; sensitivity "
       << a.sensitivity_v_per_n << " V/N. Reading = mean chain output over the last " << average_s
       << " s of a " << a.duration_s << " s transient (libngspice, EXTERNAL sources).\n\n"
       << table.str() << "\nTotal wall time: " << wall << " s.\n";
    pipeline::WriteFileAtomically((fs::path(a.out_dir) / "report.md").string(), md.str());
    pipeline::WriteFileAtomically((fs::path(a.out_dir) / "summary.json").string(), summary.dump(2) + "\n");
    std::fprintf(stderr, "seedsim chain: report written to %s\n", (fs::path(a.out_dir) / "report.md").c_str());
  }
  if (a.json) std::printf("%s\n", summary.dump().c_str());
}

}  // namespace

void AddChainCommand(CLI::App& app) {
  auto args = std::make_shared<ChainArgs>();
  CLI::App* cmd = app.add_subcommand("chain", "Run the five-stage chain on a synthetic impulse train");
  cmd->add_option("--freq-hz", args->freq_hz, "vibration frequency, Hz")->capture_default_str();
  cmd->add_option("--amp-mm", args->amp_mm, "vibration amplitude, mm (sets the inertia force)")->capture_default_str();
  cmd->add_option("--weights-n", args->weights_n, "bed weights to simulate, N")->delimiter(',')->capture_default_str();
  cmd->add_option("--duration-s", args->duration_s, "simulated time per run, s")->capture_default_str();
  cmd->add_option("--average-s", args->average_s, "averaging window at the end, s (0: half the run in whole cycles)");
  cmd->add_option("--sensitivity-v-per-n", args->sensitivity_v_per_n, "sensor sensitivity, V/N")->capture_default_str();
  cmd->add_option("--sensor-bias-v", args->sensor_bias_v, "sensor output bias, V")->capture_default_str();
  cmd->add_option("--out", args->out_dir, "write report.md and summary.json into this folder");
  cmd->add_flag("--json", args->json, "print one JSON summary on standard output");
  cmd->callback([args] { RunChain(*args); });
}

}  // namespace seedsim::app
