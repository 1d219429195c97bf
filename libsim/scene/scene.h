// seedsim::scene — one declared job: what to simulate and what to output.
//
// A scene is a TOML file. Every key, its unit and default are documented in
// scenes/README.md; LoadScene checks types, ranges and unknown keys and
// throws SceneError naming the file, line, key and the allowed values.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <seedsim/sensors/sensor_pair.h>

namespace seedsim::scene {

class SceneError : public std::runtime_error {
 public:
  SceneError(const std::string& file, int line, const std::string& key, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
};

struct Scene {
  std::string path;  // the file it was read from
  std::string name;  // a name, not a path: [A-Za-z0-9._-]+, not "." or ".."
  // Line of every key present in the file ("circuit.params.<name>" for each
  // parameter), for errors found after parsing. 0 / absent: not in the file.
  std::map<std::string, int> key_lines;
  int LineOf(const std::string& key) const {
    auto it = key_lines.find(key);
    return it == key_lines.end() ? 0 : it->second;
  }

  // [seed] / [vibration] / [bed]
  int seed_type = 1;                           // 1 or 2 (Table 1 of the seed paper)
  double freq_hz = 11.0;                       // vibration frequency, Hz
  double amp_mm = 4.0;                         // single amplitude, mm
  std::array<double, 3> direction{0, 0, 1};    // unit vector of tray motion
  std::vector<double> sma_g_cm2 = {1.0};       // κ values (one run each), g/cm²
  double patch_mm = 20.0;                      // DEM patch side, mm
  double sensor_area_cm2 = 100.0;              // tray area carried by sensor 1, cm²

  // [force]
  std::string force_model = "reduced";         // "full", "reduced" or "cached" (cache only)
  double duration_s = 0.0;                     // vibrated time; 0 = chosen from the circuit needs
  double sample_hz = 50'000.0;                 // force sample rate, Hz
  std::uint64_t force_seed = 1;
  int spheres_per_seed = 5;
  int dem_threads = 1;
  // Full DEM: vibrated cycles before the written window; -1 = until the bed
  // is stationary (dem/force_model.h), which is the default.
  int warmup_cycles = -1;

  // [sensors], [sensors.mismatch]
  sensors::SensorParams sensor;                // nominal; sensor 2 = nominal with mismatch
  double mismatch_sensitivity_rel = 0.0;
  double mismatch_mass_rel = 0.0;
  double mismatch_natural_freq_rel = 0.0;
  double mismatch_phase_deg = 0.0;
  double noise_bandwidth_hz = 2000.0;
  std::uint64_t noise_seed = 1;
  // The bridge amplifier (front-end) of each sensor: its bandwidth (2nd-order
  // Butterworth, Hz; 0 = unlimited) and output swing limits on its 5 V
  // supply (V); see sensors/sensor_pair.h.
  double frontend_bandwidth_hz = 200.0;
  double rail_low_v = 0.05;
  double rail_high_v = 4.95;

  // [circuit]
  std::string bench_netlist = "netlists/chain_bench.cir";
  double reltol = 1e-4;
  // Circuit temperature, °C (ngspice's .temp; circuit/temperature.h): at the
  // default, ngspice's nominal 27 °C, no card is written.
  double temperature_c = 27.0;
  double step_rel_tol = 1e-4;
  double tmax_s = 0.25e-3;                     // ngspice's largest time step, s
  double limiter_tau_s = 0.0;                  // step limiter: 0 peak mode, > 0 filtered mode (s)
  std::string method = "trap";                 // ngspice integration method: "trap" or "gear"
  // How a reading is computed: "split" (stages 1-3 by .ac + FFT, 4-5 in a
  // transient; circuit/split_reading.h), "shooting" or "fixed_point" (the
  // whole chain in one transient; circuit/reading.h).
  std::string reading_method = "split";
  double split_fine_step_s = 0.5e-3;           // split: largest step in the detector's conduction windows
  double split_coarse_step_s = 5e-3;           // split: largest step elsewhere
  int split_ac_points_per_decade = 40;         // split: .ac points per decade (0: every harmonic)
  double split_rail_margin_v = 0.1;            // split: linearity guard's least margin to the rails
  double coarse_factor = 10.0;                 // shooting: looser accuracy of the warm-up and first block
  int warm_cycles = 2;                         // cycles of the warm-up
  int coarse_blocks = 2;                       // shooting: coarse blocks before the first fine one
  int fine_tail_cycles = 1;                    // shooting: fine replay of the last coarse block's tail
  bool warm_start = true;
  int average_cycles = 4;                      // cycles per block; the reading averages a block
  int settle_max_cycles = 60;                  // give up detecting settling after this many cycles
  double scatter_budget_rel = 0.003;           // reading scatter (1 σ, of the seed signal) an averaging time must meet
  // "fixed": the reading averages average_cycles. "auto": the pipeline
  // estimates the scatter from a pilot force record of scatter_pilot_cycles
  // and averages the fewest cycles meeting scatter_budget_rel, within
  // [average_cycles, max_average_cycles] (pipeline/pipeline.h).
  std::string averaging = "fixed";
  int max_average_cycles = 256;
  // Fixed averaging where the bed skips landings (the reduced model's
  // momentum transfer is non-zero at the reading's setting: thick beds at
  // high Γ, models/reduced/README.md): the reading averages at least this
  // many cycles (0: no such rule). Over 8 cycles the skipped and hard
  // landings scatter a reading there by about ±2 % of κ.
  int skipping_bed_average_cycles = 64;
  int scatter_pilot_cycles = 128;
  double settle_tol_v = 1e-4;                  // settled when the reading's estimated remaining error is below this, V
  std::map<std::string, double> params;        // instance/model parameter overrides (alter)

  // [outputs]
  bool want_reading = true;
  bool want_force_csv = false;
  bool want_sensor_csv = false;
  bool want_spectra = false;
  std::vector<std::string> node_waveforms;     // e.g. ["v(out)"]: written to nodes.csv

  // [cache]
  double cache_max_mb = -1;                    // size cap of the cache folder, MB; 0 = none; -1 = not given

  // [calibration] (used by `seedsim calibrate`; ignored by `seedsim run`)
  bool has_calibration = false;
  std::vector<int> cal_seed_types = {1, 2};
  std::vector<double> cal_freqs_hz = {9, 10, 11, 12, 13};
  std::vector<double> cal_amps_mm = {3, 4, 5};
  int cal_repeats = 3;
  int cal_fit_repeats = 2;
  std::uint64_t cal_master_seed = 20261212;
  std::vector<double> cal_offgrid_freqs_hz = {9.5, 12.5};
  std::vector<double> cal_offgrid_amps_mm = {3.5, 4.5};
};

// Parses and validates a scene file. Throws SceneError. The file must be a
// regular file of at most kMaxSceneBytes (FIFOs, devices and directories are
// refused before they are opened for reading).
Scene LoadScene(const std::string& path);
// The same on scene text already in memory; `path` names it in errors and
// is the folder relative netlist paths may also resolve against.
Scene ParseScene(const std::string& text, const std::string& path);
constexpr std::size_t kMaxSceneBytes = 1 << 20;

// Empty when `name` is a valid scene name (see Scene::name), else the reason.
std::string SceneNameProblem(const std::string& name);

// The documented keys (table.key -> "type, unit, default, range"): used for
// error messages and checked against scenes/README.md by a test.
const std::map<std::string, std::string>& SceneKeys();

}  // namespace seedsim::scene
