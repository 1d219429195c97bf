#include "pipeline/stage_inputs.h"

#include <set>

#include "dem/force_cache.h"

namespace seedsim::pipeline {

dem::ForceRequest BuildForceRequest(const ForceSettings& f) {
  dem::ForceRequest r;
  r.seed_type = f.seed_type;
  r.freq_hz = f.freq_hz;
  r.amp_m = f.amp_mm * 1e-3;
  r.sma_g_cm2 = f.sma_g_cm2;
  r.duration_s = f.duration_s;
  r.seed = f.seed;
  r.patch_m = f.patch_mm * 1e-3;
  r.sample_hz = f.sample_hz;
  r.spheres_per_seed = f.spheres_per_seed;
  r.threads = f.threads;
  r.dt_fraction = f.dt_fraction;
  r.warmup_cycles = f.warmup_cycles;
  for (int k = 0; k < 3; ++k) r.direction[k] = f.direction[std::size_t(k)];
  return r;
}

dem::ForceRequest ForceInputs::Request() const {
  dem::ForceRequest r = BuildForceRequest(settings);
  // The reduced model's expected force: no width scatter, no landing
  // jitter. A fixed-mode reading is the expected reading; what the bed's
  // fluctuation adds is the pilot's business (fluctuating).
  // Except the momentum transfer between landings (thick beds at high Γ
  // only, models/reduced/README.md): the envelope detector holds the hard
  // landings that follow a skipped one, so the bed's mean reading there
  // is not the reading of its mean force; the record carries it.
  r.width_scatter = false;
  r.stored_momentum = false;
  r.momentum_transfer = true;
  if (fluctuating) {
    // The reduced model with the bed's fluctuation as fitted to the full DEM:
    // the impact's width scatter and the stored momentum (landing jitter),
    // written from the flight phase, so that the model's balance holds for
    // every whole cycle of the block (ReadingBlock then reads it from its
    // start): with the landings jittered, a window from phase 0 would cut a
    // varying share of its end landings, and the balance over that window
    // would scale every impulse of the block (8-cycle readings at 13 Hz /
    // 5 mm, κ 1.0, scattered 3.5 % from that alone). The expected force is
    // periodic, so its record stays at phase 0.
    r.width_scatter = true;
    r.stored_momentum = true;
    r.window_in_flight = true;
  }
  return r;
}

std::string ForceInputs::Key() const { return dem::ForceCache::KeyFor(Request(), model, model_id); }

sensors::SensorPairOptions SensorInputs::PairOptions() const {
  // The sensors at the circuit temperature (unchanged at 27 °C).
  const sensors::SensorParams at_t = sensors::AtTemperature(sensor, sensitivity_tc_per_k, temperature_c);
  sensors::SensorPairOptions o = sensors::MismatchedPair(at_t, mismatch_sensitivity_rel, mismatch_mass_rel,
                                                         mismatch_natural_freq_rel, mismatch_phase_deg, freq_hz);
  o.noise_bandwidth_hz = noise_bandwidth_hz;
  o.noise_seed = noise_seed;
  o.frontend_bandwidth_hz = frontend_bandwidth_hz;
  o.rail_low_v = rail_low_v;
  o.rail_high_v = rail_high_v;
  o.sensor2.noise_v_per_sqrt_hz = sensor.noise_v_per_sqrt_hz;
  o.preroll_s = 1.0 / freq_hz;  // the tray has been vibrating before the record
  return o;
}

std::string CircuitInputs::KeyText() const {
  KeyBuilder k;
  AddFields(k, *this);
  return k.Text();
}

ForceSettings ForceSettingsOf(const scene::Scene& s, double sma_g_cm2, double duration_s) {
  ForceSettings f;
  f.seed_type = s.seed_type;
  f.freq_hz = s.freq_hz;
  f.amp_mm = s.amp_mm;
  f.direction = s.direction;
  f.sma_g_cm2 = sma_g_cm2;
  f.patch_mm = s.patch_mm;
  f.duration_s = duration_s;
  f.sample_hz = s.sample_hz;
  f.seed = s.force_seed;
  f.spheres_per_seed = s.spheres_per_seed;
  f.threads = s.dem_threads;
  f.warmup_cycles = s.warmup_cycles;
  return f;
}

SensorInputs SensorInputsOf(const scene::Scene& s) {
  SensorInputs in;
  in.sensor = s.sensor;
  in.mismatch_sensitivity_rel = s.mismatch_sensitivity_rel;
  in.mismatch_mass_rel = s.mismatch_mass_rel;
  in.mismatch_natural_freq_rel = s.mismatch_natural_freq_rel;
  in.mismatch_phase_deg = s.mismatch_phase_deg;
  in.noise_bandwidth_hz = s.noise_bandwidth_hz;
  in.noise_seed = s.noise_seed;
  in.frontend_bandwidth_hz = s.frontend_bandwidth_hz;
  in.rail_low_v = s.rail_low_v;
  in.rail_high_v = s.rail_high_v;
  in.freq_hz = s.freq_hz;
  in.amp_mm = s.amp_mm;
  in.direction_z = s.direction[2];
  in.sensor_area_cm2 = s.sensor_area_cm2;
  in.patch_mm = s.patch_mm;
  in.sensitivity_tc_per_k = s.sensitivity_tc_per_k;
  in.temperature_c = s.temperature_c;
  return in;
}

ChainSettings ChainSettingsOf(const scene::Scene& s) {
  return {s.reltol, s.step_rel_tol, s.tmax_s, s.limiter_tau_s, s.method, s.temperature_c};
}

CircuitInputs CircuitInputsOf(const scene::Scene& s, std::string force_key, std::string files_digest,
                              bool auto_averaging) {
  CircuitInputs in;
  in.force_key = std::move(force_key);
  in.files_digest = std::move(files_digest);
  in.bench_netlist = s.bench_netlist;
  in.sensors = SensorInputsOf(s);
  in.chain = ChainSettingsOf(s);
  in.reading_method = s.reading_method;
  if (s.reading_method == "split") {
    in.split_fine_step_s = s.split_fine_step_s;
    in.split_coarse_step_s = s.split_coarse_step_s;
    in.split_ac_points_per_decade = s.split_ac_points_per_decade;
    in.split_rail_margin_v = s.split_rail_margin_v;
  }
  in.coarse_factor = s.coarse_factor;
  in.warm_cycles = s.warm_cycles;
  in.fine_tail_cycles = s.fine_tail_cycles;
  in.coarse_blocks = s.coarse_blocks;
  in.warm_start = s.warm_start;
  in.settle_max_cycles = s.settle_max_cycles;
  in.average_cycles = s.average_cycles;
  in.settle_tol_v = s.settle_tol_v;
  if (auto_averaging) {
    in.averaging = s.averaging;
    in.auto_averaging_version = kAutoAveragingVersion;
    in.scatter_budget_rel = s.scatter_budget_rel;
    in.max_average_cycles = s.max_average_cycles;
    in.scatter_pilot_cycles = s.scatter_pilot_cycles;
  }
  in.params = s.params;
  in.node_waveforms = s.node_waveforms;
  in.want_spectra = s.want_spectra;
  return in;
}

const std::map<std::string, std::string>& KeysNotAffectingResults() {
  static const std::map<std::string, std::string> keys = {
      {"scene.name", "names the output folder and the warnings"},
      {"outputs.reading", "whether the measurement stage runs (the cached circuit result is the same)"},
      {"outputs.force_csv", "whether force.csv is written (from the force stage's record)"},
      {"outputs.sensor_csv", "whether sensors.csv is written (from the sensor stage's signals)"},
      {"cache.max_mb", "the cache folder's size cap"},
      {"calibration.seed_types", "read by `seedsim calibrate`, which sets each reading's seed.type"},
      {"calibration.freqs_hz", "read by `seedsim calibrate`, which sets each reading's vibration.freq_hz"},
      {"calibration.amps_mm", "read by `seedsim calibrate`, which sets each reading's vibration.amp_mm"},
      {"calibration.repeats", "read by `seedsim calibrate` (how many readings per point)"},
      {"calibration.fit_repeats", "read by `seedsim calibrate` (which readings are fitted)"},
      {"calibration.master_seed", "read by `seedsim calibrate`, which sets each reading's force.seed and sensors.noise_seed"},
      {"calibration.offgrid_freqs_hz", "read by `seedsim calibrate`, which sets each reading's vibration.freq_hz"},
      {"calibration.offgrid_amps_mm", "read by `seedsim calibrate`, which sets each reading's vibration.amp_mm"},
  };
  return keys;
}

const std::map<std::string, std::string>& KeysActingThrough() {
  static const std::map<std::string, std::string> keys = {
      {"circuit.skipping_bed_average_cycles",
       "circuit.average_cycles (a point where the bed skips landings averages at least this many cycles) and "
       "force.duration_s (its record's length)"},
  };
  return keys;
}

namespace {
struct NameVisitor {
  std::set<std::string>& names;
  template <class T>
  void Field(const std::string& name, const T&) {
    names.insert(name);
  }
  template <class T>
  void Nested(const T& t) {
    VisitFields(*this, t);
  }
};
}  // namespace

std::vector<std::string> StageInputNames() {
  std::set<std::string> names;
  NameVisitor v{names};
  VisitFields(v, ForceInputs{});
  VisitFields(v, CircuitInputs{});  // the sensors' and the chain's inputs inside
  return {names.begin(), names.end()};
}

std::vector<std::string> UncoveredSceneKeys(const std::vector<std::string>& keys) {
  const std::vector<std::string> read = StageInputNames();
  const std::set<std::string> covered(read.begin(), read.end());
  std::vector<std::string> out;
  for (const auto& k : keys)
    if (!covered.count(k) && !KeysNotAffectingResults().count(k) && !KeysActingThrough().count(k)) out.push_back(k);
  return out;
}

}  // namespace seedsim::pipeline
