// seedsim::pipeline stage inputs: what each stage of a point reads, as one
// struct per stage, and the cache key derived from it.
//
// Every struct lists each of its members once, in Fields(), under the name of
// the scene key it comes from (scenes/README.md); the key text of a cached
// stage is the canonical serialisation of that list (KeyBuilder: numbers with
// 17 significant digits, strings length-prefixed), so a member added to a
// struct and to Fields() is keyed by construction, and the stage_inputs test
// checks that every member is in Fields() (by counting the aggregate's
// members) and that every scene key is read by a stage or listed in
// KeysNotAffectingResults().
//
// Internal header (not installed). Plain values; thread-safe to share.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dem/force_model.h"
#include "pipeline/content_cache.h"
#include "scene/scene.h"
#include "sensors/sensor_pair.h"

namespace seedsim::pipeline {

// Version of the circuit-stage cache layout and of the reading procedure:
// bump when MeasureReading or the stored fields change.
// 2: force figures stored with the result; 3: shooting reading; 4: the block
// starts in the flight phase, and the stored scatter comes from the
// chain-filtered trough series (analysis/scatter.h); 5: the block is cut from
// the sensors' outputs over the whole record.
// 6: the split reading (circuit.reading_method = "split", the default) and
// the path a reading took.
// 7: the key is the serialisation of CircuitInputs and the entry that of
// CircuitResult (pipeline/stage_results.h).
constexpr int kCircuitStageVersion = 7;
// Version of the auto-averaging choice (pilot record, cycle rule), keyed in auto mode only.
// 2: the pilot and the reading carry the fitted fluctuation; 3: the cycles
// follow the trough series' scatter.
constexpr int kAutoAveragingVersion = 3;

// A force record's settings in the units of the scene and of `seedsim
// force` (Hz, mm, s, g/cm²). BuildForceRequest is the one place a
// dem::ForceRequest is filled from them (the pipeline and `seedsim force`).
struct ForceSettings {
  int seed_type = 1;
  double freq_hz = 11.0;
  double amp_mm = 4.0;
  std::array<double, 3> direction{0, 0, 1};  // unit vector of the tray motion
  double sma_g_cm2 = 1.0;
  double patch_mm = 20.0;
  double duration_s = 0.5;        // the record's vibrated time (resolved: > 0), s
  double sample_hz = 50'000.0;
  std::uint64_t seed = 1;
  int spheres_per_seed = 5;
  int threads = 1;                // results do not depend on it
  int warmup_cycles = dem::kWarmupUntilStationary;
  double dt_fraction = 0.2;       // full DEM time step over the Rayleigh time (not a scene key)

  template <class V>
  void Fields(V& v) const {
    v.Field("seed.type", seed_type);
    v.Field("vibration.freq_hz", freq_hz);
    v.Field("vibration.amp_mm", amp_mm);
    v.Field("vibration.direction", direction);
    v.Field("bed.sma_g_cm2", sma_g_cm2);
    v.Field("bed.patch_mm", patch_mm);
    v.Field("force.duration_s", duration_s);
    v.Field("force.sample_hz", sample_hz);
    v.Field("force.seed", seed);
    v.Field("force.spheres_per_seed", spheres_per_seed);
    v.Field("force.threads", threads);
    v.Field("force.warmup_cycles", warmup_cycles);
    v.Field("dt_fraction", dt_fraction);
  }
};

// The request of `f` (SI units); the reduced model's switches keep
// dem::ForceRequest's defaults.
dem::ForceRequest BuildForceRequest(const ForceSettings& f);

// The force stage: a record of the scene's force model. Its key is
// dem::ForceCache::KeyFor of Request() (the force cache's own layout).
struct ForceInputs {
  ForceSettings settings;
  std::string model;     // "full" or "reduced" (force.model; "cached" resolves to "reduced")
  std::string model_id;  // the model's version / parameter file digest
  // The reduced model with the bed's fluctuation (width scatter, stored
  // momentum, window in flight: auto-averaging pilots and their readings);
  // false: the expected force (with the momentum transfer).
  bool fluctuating = false;

  template <class V>
  void Fields(V& v) const {
    v.Nested(settings);
    v.Field("force.model", model);
    v.Field("force.model_id", model_id);
    v.Field("force.fluctuating", fluctuating);
  }
  dem::ForceRequest Request() const;
  std::string Key() const;  // dem::ForceCache::KeyFor(Request(), model, model_id)
};

// The sensor stage: the two sensors, their mismatch, noise and front end,
// the tray's motion as they see it, and the area scaling from the force
// patch to the tray area sensor 1 carries.
struct SensorInputs {
  sensors::SensorParams sensor;  // nominal; sensor 2 = nominal with mismatch
  double mismatch_sensitivity_rel = 0.0;
  double mismatch_mass_rel = 0.0;
  double mismatch_natural_freq_rel = 0.0;
  double mismatch_phase_deg = 0.0;
  double noise_bandwidth_hz = 2000.0;
  std::uint64_t noise_seed = 1;
  double frontend_bandwidth_hz = 200.0;
  double rail_low_v = 0.05;
  double rail_high_v = 4.95;
  double freq_hz = 11.0;
  double amp_mm = 4.0;
  double direction_z = 1.0;      // the tray motion's component along the sensing axis
  double sensor_area_cm2 = 100.0;
  double patch_mm = 20.0;
  // The sensors at the circuit temperature: sensitivity drift per kelvin
  // from 27 °C (sensors.sensitivity_tc_per_k, circuit.temperature_c).
  double sensitivity_tc_per_k = 5e-5;
  double temperature_c = 27.0;

  template <class V>
  void Fields(V& v) const {
    v.Nested(sensor);
    v.Field("sensors.mismatch.sensitivity_rel", mismatch_sensitivity_rel);
    v.Field("sensors.mismatch.mass_rel", mismatch_mass_rel);
    v.Field("sensors.mismatch.natural_freq_rel", mismatch_natural_freq_rel);
    v.Field("sensors.mismatch.phase_deg", mismatch_phase_deg);
    v.Field("sensors.noise_bandwidth_hz", noise_bandwidth_hz);
    v.Field("sensors.noise_seed", noise_seed);
    v.Field("sensors.frontend_bandwidth_hz", frontend_bandwidth_hz);
    v.Field("sensors.rail_low_v", rail_low_v);
    v.Field("sensors.rail_high_v", rail_high_v);
    v.Field("vibration.freq_hz", freq_hz);
    v.Field("vibration.amp_mm", amp_mm);
    v.Field("vibration.direction", direction_z);
    v.Field("bed.sensor_area_cm2", sensor_area_cm2);
    v.Field("bed.patch_mm", patch_mm);
    v.Field("sensors.sensitivity_tc_per_k", sensitivity_tc_per_k);
    v.Field("circuit.temperature_c", temperature_c);
  }
  // Patch force -> force on the tray area carried by sensor 1.
  double AreaScale() const { return (sensor_area_cm2 * 1e-4) / (patch_mm * patch_mm * 1e-6); }
  sensors::SensorPairOptions PairOptions() const;
};

template <class V>
void VisitFields(V& v, const sensors::SensorParams& p) {
  v.Field("sensors.sensitivity_v_per_n", p.sensitivity_v_per_n);
  v.Field("sensors.tray_mass_kg", p.carried_mass_kg);
  v.Field("sensors.natural_freq_hz", p.natural_freq_hz);
  v.Field("sensors.damping_ratio", p.damping_ratio);
  v.Field("sensors.delay_s", p.delay_s);  // not a scene key (programs may set it)
  v.Field("sensors.output_bias_v", p.output_bias_v);
  v.Field("sensors.output_impedance_ohm", p.output_impedance_ohm);
  v.Field("sensors.noise_v_per_sqrt_hz", p.noise_v_per_sqrt_hz);
}
template <class V, class T>
  requires requires(const T& t, V& v) { t.Fields(v); }
void VisitFields(V& v, const T& t) {
  t.Fields(v);
}

// ngspice's settings for the bench (what a loaded chain depends on besides the netlist).
struct ChainSettings {
  double reltol = 1e-4;
  double step_rel_tol = 1e-4;
  double tmax_s = 0.25e-3;
  double limiter_tau_s = 0.0;
  std::string method = "trap";
  double temperature_c = 27.0;  // ngspice's circuit temperature, °C (circuit/temperature.h)

  template <class V>
  void Fields(V& v) const {
    v.Field("circuit.reltol", reltol);
    v.Field("circuit.step_rel_tol", step_rel_tol);
    v.Field("circuit.tmax_s", tmax_s);
    v.Field("circuit.limiter_tau_s", limiter_tau_s);
    v.Field("circuit.method", method);
    v.Field("circuit.temperature_c", temperature_c);
  }
};

// The circuit stage (and the measurement and the figures stored with it):
// every input its cached result depends on.
struct CircuitInputs {
  int version = kCircuitStageVersion;
  // The force stage's key: the reading's record (fixed averaging) or the
  // auto-averaging pilot's (which then chooses the cycles and the record).
  std::string force_key;
  std::string files_digest;   // netlists/, models/ and the bench's includes (names and BLAKE2b-256)
  std::string bench_netlist;
  SensorInputs sensors;
  ChainSettings chain;
  std::string reading_method = "split";
  // Split readings only (0 otherwise, so other readings do not depend on them).
  double split_fine_step_s = 0.0;
  double split_coarse_step_s = 0.0;
  int split_ac_points_per_decade = 0;
  double split_rail_margin_v = 0.0;
  double coarse_factor = 10.0;
  int warm_cycles = 2;
  int fine_tail_cycles = 1;
  int coarse_blocks = 2;
  bool warm_start = true;
  int settle_max_cycles = 60;
  int average_cycles = 4;     // the point's (after the skipping-bed rule); auto: the least it averages
  double settle_tol_v = 1e-4;
  // Auto averaging only ("" and 0 with fixed averaging).
  std::string averaging;
  int auto_averaging_version = 0;
  double scatter_budget_rel = 0.0;
  int max_average_cycles = 0;
  int scatter_pilot_cycles = 0;
  std::map<std::string, double> params;
  std::vector<std::string> node_waveforms;
  bool want_spectra = false;

  template <class V>
  void Fields(V& v) const {
    v.Field("version", version);
    v.Field("force_key", force_key);
    v.Field("files_digest", files_digest);
    v.Field("circuit.bench_netlist", bench_netlist);
    v.Nested(sensors);
    v.Nested(chain);
    v.Field("circuit.reading_method", reading_method);
    v.Field("circuit.split_fine_step_s", split_fine_step_s);
    v.Field("circuit.split_coarse_step_s", split_coarse_step_s);
    v.Field("circuit.split_ac_points_per_decade", split_ac_points_per_decade);
    v.Field("circuit.split_rail_margin_v", split_rail_margin_v);
    v.Field("circuit.coarse_factor", coarse_factor);
    v.Field("circuit.warm_cycles", warm_cycles);
    v.Field("circuit.fine_tail_cycles", fine_tail_cycles);
    v.Field("circuit.coarse_blocks", coarse_blocks);
    v.Field("circuit.warm_start", warm_start);
    v.Field("circuit.settle_max_cycles", settle_max_cycles);
    v.Field("circuit.average_cycles", average_cycles);
    v.Field("circuit.settle_tol_v", settle_tol_v);
    v.Field("circuit.averaging", averaging);
    v.Field("auto_averaging_version", auto_averaging_version);
    v.Field("circuit.scatter_budget_rel", scatter_budget_rel);
    v.Field("circuit.max_average_cycles", max_average_cycles);
    v.Field("circuit.scatter_pilot_cycles", scatter_pilot_cycles);
    v.Field("circuit.params", params);
    v.Field("outputs.node_waveforms", node_waveforms);
    v.Field("outputs.spectra", want_spectra);
  }
  // The key text (every input, what the cache stores and checks; KeyBuilder::Text).
  std::string KeyText() const;
};

// From a point's scene (after the skipping-bed rule, pipeline.cc ForReading).
ForceSettings ForceSettingsOf(const scene::Scene& s, double sma_g_cm2, double duration_s);
SensorInputs SensorInputsOf(const scene::Scene& s);
ChainSettings ChainSettingsOf(const scene::Scene& s);
// force_key and files_digest as computed by the caller; auto_averaging: the
// scene averages by circuit.averaging = "auto" (and needs the circuit).
CircuitInputs CircuitInputsOf(const scene::Scene& s, std::string force_key, std::string files_digest,
                              bool auto_averaging);

// The serialisation of `inputs`' Fields() into `k`, in order.
template <class T>
void AddFields(KeyBuilder& k, const T& inputs);

// Scene keys read by no stage's inputs struct, with the reason (the output
// folder's name, what is written, settings of other commands).
const std::map<std::string, std::string>& KeysNotAffectingResults();
// Scene keys a point's scene resolves into another stage input before any
// stage reads it (key -> the input it acts through, and how).
const std::map<std::string, std::string>& KeysActingThrough();
// The names under which the stage inputs structs list their members.
std::vector<std::string> StageInputNames();
// Of `keys` (scene keys, e.g. scene::SceneKeys()), those neither read by a
// stage's inputs nor listed in KeysNotAffectingResults / KeysActingThrough:
// a key here may change a result without changing its cache key.
std::vector<std::string> UncoveredSceneKeys(const std::vector<std::string>& keys);

// --- implementation of AddFields -------------------------------------------
namespace detail {
struct KeyVisitor {
  KeyBuilder& k;
  void Field(const std::string& name, double v) { k.Add(name, v); }
  void Field(const std::string& name, int v) { k.Add(name, double(v)); }
  void Field(const std::string& name, bool v) { k.Add(name, v ? 1.0 : 0.0); }
  void Field(const std::string& name, std::uint64_t v) { k.Add(name, std::to_string(v)); }
  void Field(const std::string& name, const std::string& v) { k.Add(name, v); }
  void Field(const std::string& name, const std::array<double, 3>& v) { k.Add(name, std::vector<double>(v.begin(), v.end())); }
  void Field(const std::string& name, const std::map<std::string, double>& m) {
    k.Add(name, double(m.size()));
    for (const auto& [key, v] : m) k.Add(name + "." + key, v);
  }
  void Field(const std::string& name, const std::vector<std::string>& list) {
    k.Add(name, double(list.size()));
    for (const auto& v : list) k.Add(name + "[]", v);
  }
  template <class T>
  void Nested(const T& t) {
    VisitFields(*this, t);
  }
};
}  // namespace detail

template <class T>
void AddFields(KeyBuilder& k, const T& inputs) {
  detail::KeyVisitor v{k};
  VisitFields(v, inputs);
}

}  // namespace seedsim::pipeline
