#include "scene/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <sys/stat.h>

#include <toml++/toml.h>

#include "scene/param_name.h"

namespace seedsim::scene {

namespace {

std::string Where(const std::string& file, int line) {
  return line > 0 ? file + ":" + std::to_string(line) : file;
}

}  // namespace

SceneError::SceneError(const std::string& file, int line, const std::string& key, const std::string& message)
    : std::runtime_error(Where(file, line) + ": " + (key.empty() ? "" : "key '" + key + "': ") + message),
      file_(file),
      line_(line),
      key_(key) {}

namespace {

// The schema: one entry per key, with its documentation.
const std::map<std::string, std::string> kKeys = {
    {"scene.name", "string; default: the file name"},
    {"seed.type", "integer; 1 or 2; default 1"},
    {"vibration.freq_hz", "number, Hz; 5..20; default 11"},
    {"vibration.amp_mm", "number, mm; 0..10; default 4"},
    {"vibration.direction", "array of 3 numbers (unit vector, normalised); default [0, 0, 1]"},
    {"bed.sma_g_cm2", "number or array of numbers, g/cm²; 0..3; default 1.0"},
    {"bed.patch_mm", "number, mm; 5..200; default 20 (full DEM: thick beds at high Gamma need 60, dem::SmallPatchNote)"},
    {"bed.sensor_area_cm2", "number, cm²; 1..2000; default 100"},
    {"force.model", "string; \"full\", \"reduced\" or \"cached\"; default \"reduced\""},
    {"force.duration_s", "number, s; 0 (auto) or 0.05..60; default 0"},
    {"force.sample_hz", "number, Hz; 5000..200000; default 50000"},
    {"force.seed", "integer >= 0; default 1"},
    {"force.spheres_per_seed", "integer; 1..20; default 5"},
    {"force.threads", "integer; 1..2; default 1"},
    {"force.warmup_cycles", "integer; -1..64; default -1 (full DEM: cycles before the written window; -1 until the bed is stationary)"},
    {"sensors.sensitivity_v_per_n", "number, V/N; 1e-4..10; default 0.02 (20 mV/N, netlists/README.md)"},
    {"sensors.tray_mass_kg", "number, kg; 0..10; default 0.1"},
    {"sensors.natural_freq_hz", "number, Hz; 50..20000; default 800"},
    {"sensors.damping_ratio", "number; 0.001..2; default 0.05"},
    {"sensors.output_bias_v", "number, V; -10..10; default 2.5"},
    {"sensors.output_impedance_ohm", "number, Ω; 0..1e6; default 1000"},
    {"sensors.sensitivity_tc_per_k", "number, 1/K; -0.01..0.01; default 5e-5 (0.05 %/10 K: a compensated strain-gauge force transducer's temperature coefficient of sensitivity, TKC; applied at circuit.temperature_c against 27 °C)"},
    {"sensors.noise_v_per_sqrt_hz", "number, V/√Hz; 0..1e-3; default 0"},
    {"sensors.noise_bandwidth_hz", "number, Hz; 10..20000; default 2000"},
    {"sensors.noise_seed", "integer >= 0; default 1"},
    {"sensors.frontend_bandwidth_hz", "number, Hz; 0 (unlimited) or 20..20000; default 200"},
    {"sensors.rail_low_v", "number, V; -15..15; default 0.05"},
    {"sensors.rail_high_v", "number, V; -15..15; default 4.95"},
    {"sensors.mismatch.sensitivity_rel", "number; -0.5..0.5; default 0"},
    {"sensors.mismatch.mass_rel", "number; -0.5..0.5; default 0"},
    {"sensors.mismatch.natural_freq_rel", "number; -0.5..0.5; default 0"},
    {"sensors.mismatch.phase_deg", "number, degrees; -45..45; default 0"},
    {"circuit.bench_netlist", "string, path relative to the data dir; default \"netlists/chain_bench.cir\""},
    {"circuit.reltol", "number; 1e-8..1e-2; default 1e-4"},
    {"circuit.temperature_c", "number, °C; -40..125; default 27 (ngspice's nominal; the circuit temperature every model's tempco is evaluated at, set by seedsim with a .temp card)"},
    {"circuit.step_rel_tol", "number; 1e-8..1e-1; default 1e-4"},
    {"circuit.limiter_tau_s", "number, s; 0 or 1e-5..1; default 0 (step limiter: 0 bounds each step's chord deviation; > 0 the chord error seen through a low-pass of this time constant)"},
    {"circuit.tmax_s", "number, s; 1e-7..0.01; default 2.5e-4 (ngspice's largest time step)"},
    {"circuit.reading_method", "string; \"split\", \"shooting\" or \"fixed_point\"; default \"split\" (split: stages 1-3 by ngspice .ac and FFT, stages 4-5 in one transient, libsim/circuit/split_reading.h; it falls back to shooting by itself where the front end is not linear; shooting and fixed_point: the whole chain in one transient, libsim/circuit/reading.h)"},
    {"circuit.split_fine_step_s", "number, s; 1e-6..0.01; default 5e-4 (split: the back end's largest step in the envelope detector's conduction windows)"},
    {"circuit.split_coarse_step_s", "number, s; 1e-5..0.05, >= split_fine_step_s; default 5e-3 (split: the back end's largest step elsewhere)"},
    {"circuit.split_ac_points_per_decade", "integer; 0..1000; default 40 (split: .ac points per decade, interpolated to every harmonic of the block; 0: .ac at every harmonic, the slow reference)"},
    {"circuit.split_rail_margin_v", "number, V; 0..2.5; default 0.1 (split: a stage 1-3 op-amp output closer than this to a rail makes the reading fall back to shooting)"},
    {"circuit.coarse_factor", "number; 1..1000; default 10 (shooting: the warm-up and first block run this much looser; 1: none)"},
    {"circuit.warm_cycles", "integer; 1..64; default 2 (cycles of the warm-up)"},
    {"circuit.scatter_budget_rel", "number; 1e-5..0.5; default 0.003 (reading scatter an averaging time must meet, for average_cycles_for_budget)"},
    {"circuit.averaging", "string; \"fixed\" or \"auto\"; default \"fixed\" (auto: the reading averages the fewest cycles, at least average_cycles and at most max_average_cycles, whose scatter meets scatter_budget_rel, estimated from a pilot force record)"},
    {"circuit.skipping_bed_average_cycles", "integer; 0..64; default 64 (fixed averaging: the fewest cycles a reading averages where the bed skips landings, i.e. where the reduced model's momentum transfer is non-zero at the setting: thick beds at high Gamma; 0: no such rule)"},
    {"circuit.max_average_cycles", "integer; 2..4096, >= average_cycles; default 256 (auto averaging: the most cycles a reading averages)"},
    {"circuit.scatter_pilot_cycles", "integer; 16..4096; default 128 (auto averaging: whole cycles of the pilot force record the scatter is estimated from)"},
    {"circuit.coarse_blocks", "integer; 0..8; default 2 (shooting: coarse blocks before the first fine one)"},
    {"circuit.fine_tail_cycles", "integer; 0..64; default 1 (shooting: cycles replayed at fine accuracy before the first fine block)"},
    {"circuit.method", "string; \"trap\" or \"gear\"; default \"trap\" (ngspice integration method)"},
    {"circuit.warm_start", "boolean; default true"},
    {"circuit.average_cycles", "integer; 2..64; default 4 (cycles per settling block; the reading is a block's mean)"},
    {"circuit.settle_max_cycles", "integer; 3..1000; default 60"},
    {"circuit.settle_tol_v", "number, V; 1e-9..1; default 1e-4"},
    {"circuit.params", "table of name = number (SI): `alter` overrides, e.g. \"r.xchain.xdiff.r1\" = 10e3"},
    {"outputs.reading", "boolean; default true"},
    {"outputs.force_csv", "boolean; default false"},
    {"outputs.sensor_csv", "boolean; default false"},
    {"outputs.spectra", "boolean; default false"},
    {"outputs.node_waveforms", "array of strings (ngspice vectors, e.g. \"v(out)\"); default []"},
    {"cache.max_mb", "number, MB; 0..1e7, 0 = none; evicts only this run's entries (the command's --cache-max-mb wins)"},
    {"calibration.seed_types", "array of integers 1 or 2; default [1, 2]"},
    {"calibration.freqs_hz", "array of numbers, Hz; 5..20; default [9, 10, 11, 12, 13]"},
    {"calibration.amps_mm", "array of numbers, mm; 0.5..10; default [3, 4, 5]"},
    {"calibration.repeats", "integer; 2..20; default 3 (independent force and noise seeds per point)"},
    {"calibration.fit_repeats", "integer; 1..repeats-1; default 2 (the other repeats are held out for the errors)"},
    {"calibration.master_seed", "integer >= 0; default 20261212 (every reading's seeds derive from it)"},
    {"calibration.offgrid_freqs_hz", "array of numbers, Hz; default [9.5, 12.5] (paired with offgrid_amps_mm)"},
    {"calibration.offgrid_amps_mm", "array of numbers, mm; default [3.5, 4.5]"},
};

class Reader {
 public:
  Reader(std::string file, toml::table& root) : file_(std::move(file)), root_(root) {}

  int LineOf(const toml::node* n) const { return n ? int(n->source().begin.line) : 0; }

  [[noreturn]] void Fail(const toml::node* n, const std::string& key, const std::string& msg) const {
    throw SceneError(file_, LineOf(n), key, msg);
  }

  const toml::node* Get(const std::string& dotted) {
    used_.insert(dotted);
    const toml::node* n = root_.at_path(dotted).node();
    if (n && lines_) (*lines_)[dotted] = LineOf(n);
    return n;
  }
  void RecordLines(std::map<std::string, int>* lines) { lines_ = lines; }

  std::string Doc(const std::string& key) const {
    auto it = kKeys.find(key);
    return it == kKeys.end() ? "" : " (expected " + it->second + ")";
  }

  double Number(const std::string& key, double def, double lo, double hi) {
    const toml::node* n = Get(key);
    if (!n) return def;
    double v;
    if (auto f = n->value_exact<double>()) v = *f;
    else if (auto i = n->value_exact<int64_t>()) v = double(*i);
    else Fail(n, key, std::string("wrong type ") + TypeName(*n) + Doc(key));
    CheckRange(n, key, v, lo, hi);
    return v;
  }

  void CheckRange(const toml::node* n, const std::string& key, double v, double lo, double hi) {
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream s;
      s << "value " << v << " out of range [" << lo << ", " << hi << "]" << Doc(key);
      Fail(n, key, s.str());
    }
  }

  int64_t Integer(const std::string& key, int64_t def, int64_t lo, int64_t hi) {
    const toml::node* n = Get(key);
    if (!n) return def;
    auto i = n->value_exact<int64_t>();
    if (!i) Fail(n, key, std::string("wrong type ") + TypeName(*n) + Doc(key));
    if (*i < lo || *i > hi)
      Fail(n, key, "value " + std::to_string(*i) + " out of range [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]" + Doc(key));
    return *i;
  }

  bool Bool(const std::string& key, bool def) {
    const toml::node* n = Get(key);
    if (!n) return def;
    auto b = n->value_exact<bool>();
    if (!b) Fail(n, key, std::string("wrong type ") + TypeName(*n) + Doc(key));
    return *b;
  }

  std::string String(const std::string& key, const std::string& def, const std::vector<std::string>& allowed = {}) {
    const toml::node* n = Get(key);
    if (!n) return def;
    auto s = n->value_exact<std::string>();
    if (!s) Fail(n, key, std::string("wrong type ") + TypeName(*n) + Doc(key));
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), *s) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + ("\"" + a + "\"");
      Fail(n, key, "value \"" + *s + "\" not allowed; allowed values: " + list);
    }
    return *s;
  }

  std::vector<double> Numbers(const std::string& key, std::vector<double> def, double lo, double hi,
                              bool scalar_ok) {
    const toml::node* n = Get(key);
    if (!n) return def;
    if (scalar_ok && (n->is_floating_point() || n->is_integer())) {
      used_.erase(key);
      return {Number(key, 0, lo, hi)};
    }
    const toml::array* a = n->as_array();
    if (!a || a->empty()) Fail(n, key, "expected a non-empty array of numbers" + Doc(key));
    std::vector<double> out;
    for (const toml::node& e : *a) {
      double v;
      if (auto f = e.value_exact<double>()) v = *f;
      else if (auto i = e.value_exact<int64_t>()) v = double(*i);
      else Fail(&e, key, std::string("array element of wrong type ") + TypeName(e) + Doc(key));
      CheckRange(&e, key, v, lo, hi);
      out.push_back(v);
    }
    return out;
  }

  std::vector<std::string> Strings(const std::string& key) {
    const toml::node* n = Get(key);
    if (!n) return {};
    const toml::array* a = n->as_array();
    if (!a) Fail(n, key, "expected an array of strings" + Doc(key));
    std::vector<std::string> out;
    for (const toml::node& e : *a) {
      auto s = e.value_exact<std::string>();
      if (!s) Fail(&e, key, std::string("array element of wrong type ") + TypeName(e) + Doc(key));
      out.push_back(*s);
    }
    return out;
  }

  std::map<std::string, double> NumberTable(const std::string& key) {
    const toml::node* n = Get(key);
    std::map<std::string, double> out;
    if (!n) return out;
    const toml::table* t = n->as_table();
    if (!t) Fail(n, key, "expected a table" + Doc(key));
    for (const auto& [k, v] : *t) {
      const std::string name(k.str());
      const std::string where = key + "." + Printable(name);
      const std::string problem = ParamNameProblem(name);
      if (!problem.empty())
        Fail(&v, where, "not a circuit instance name: " + problem +
                            " (expected e.g. \"r.xchain.xdiff.r1\" or \"rsens1\", see netlists/README.md)");
      double x;
      if (auto f = v.value_exact<double>()) x = *f;
      else if (auto i = v.value_exact<int64_t>()) x = double(*i);
      else Fail(&v, where, std::string("wrong type ") + TypeName(v) + ", expected a number");
      if (!std::isfinite(x)) Fail(&v, where, "value must be a finite number");
      out[name] = x;
      if (lines_) (*lines_)[key + "." + name] = LineOf(&v);
    }
    return out;
  }

  // Top-level tables read by other loaders, which check their own keys:
  // [montecarlo], [[tolerance]] and [[variant]] (libsim/montecarlo/tolerance.h), [budget] (libsim/budget/budget.h).
  static bool OtherLoaderTable(const std::string& key) {
    return key == "montecarlo" || key == "tolerance" || key == "variant" || key == "budget";
  }

  // Every key in the file must be one the schema knows.
  void RejectUnknown() {
    std::function<void(const toml::table&, const std::string&)> walk = [&](const toml::table& t,
                                                                          const std::string& prefix) {
      for (const auto& [k, v] : t) {
        const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
        if (kKeys.count(key)) continue;  // a known leaf (or a free-form table like circuit.params)
        if (prefix.empty() && OtherLoaderTable(key)) continue;
        if (const toml::table* sub = v.as_table()) {
          bool is_prefix = false;
          for (const auto& [known, doc] : kKeys)
            if (known.rfind(key + ".", 0) == 0) is_prefix = true;
          if (is_prefix) {
            walk(*sub, key);
            continue;
          }
        }
        std::string allowed;
        const std::string table = prefix;
        for (const auto& [known, doc] : kKeys) {
          const auto dot = known.rfind('.');
          if (known.substr(0, dot == std::string::npos ? 0 : dot) == table)
            allowed += (allowed.empty() ? "" : ", ") + known.substr(dot == std::string::npos ? 0 : dot + 1);
        }
        if (allowed.empty()) {
          std::set<std::string> tables;
          for (const auto& [known, doc] : kKeys) tables.insert(known.substr(0, known.find('.')));
          for (const auto& s : tables) allowed += (allowed.empty() ? "" : ", ") + s;
        }
        Fail(&v, key, "unknown key; allowed here: " + allowed);
      }
    };
    walk(root_, "");
  }

  static const char* TypeName(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string: return "string";
      case toml::node_type::integer: return "integer";
      case toml::node_type::floating_point: return "float";
      case toml::node_type::boolean: return "boolean";
      case toml::node_type::array: return "array";
      case toml::node_type::table: return "table";
      default: return "date/time";
    }
  }

 private:
  std::string file_;
  toml::table& root_;
  std::set<std::string> used_;
  std::map<std::string, int>* lines_ = nullptr;
};

}  // namespace

const std::map<std::string, std::string>& SceneKeys() { return kKeys; }

std::string SceneNameProblem(const std::string& name) {
  if (name.empty()) return "empty name";
  if (name == "." || name == "..") return "\"" + name + "\" is not a name";
  if (name.size() > 100) return "longer than 100 characters";
  for (std::size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-'))
      return "character '" + Printable(std::string_view(&name[i], 1)) + "' not allowed";
  }
  return "";
}

Scene LoadScene(const std::string& path) {
  // stat, not open: opening a FIFO for reading would block until a writer comes.
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw SceneError(path, 0, "", "scene file not found");
  if (S_ISDIR(st.st_mode)) throw SceneError(path, 0, "", "is a directory, not a scene file");
  if (!S_ISREG(st.st_mode)) throw SceneError(path, 0, "", "not a regular file (FIFO, device or socket): refused");
  if (std::size_t(st.st_size) > kMaxSceneBytes)
    throw SceneError(path, 0, "", "scene file of " + std::to_string(st.st_size) + " bytes exceeds the limit of " +
                                      std::to_string(kMaxSceneBytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path, 0, "", "cannot read the scene file");
  std::string text;
  text.resize(kMaxSceneBytes + 1);
  in.read(text.data(), std::streamsize(text.size()));
  text.resize(std::size_t(in.gcount()));
  if (text.size() > kMaxSceneBytes) throw SceneError(path, 0, "", "scene file exceeds the size limit");
  return ParseScene(text, path);
}

Scene ParseScene(const std::string& text, const std::string& path) {
  toml::table root;
  try {
    root = toml::parse(std::string_view(text), std::string_view(path));
  } catch (const toml::parse_error& e) {
    throw SceneError(path, int(e.source().begin.line), "", std::string("TOML syntax error: ") + std::string(e.description()));
  }
  Reader r(path, root);
  Scene s;
  r.RecordLines(&s.key_lines);
  r.RejectUnknown();
  s.path = path;
  // Default: the file name, with characters a name may not hold replaced by '_'.
  std::string stem = std::filesystem::path(path).stem().string();
  for (char& c : stem)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-'))
      c = '_';
  if (stem.empty() || stem == "." || stem == "..") stem = "scene";
  s.name = r.String("scene.name", stem.substr(0, 100));
  if (const std::string why = SceneNameProblem(s.name); !why.empty()) {
    r.Fail(root.at_path("scene.name").node(), "scene.name",
           "a name, not a path: " + why + " (allowed: letters, digits, '.', '_', '-'; not \".\" or \"..\")");
  }
  s.seed_type = int(r.Integer("seed.type", 1, 1, 2));
  s.freq_hz = r.Number("vibration.freq_hz", 11.0, 5.0, 20.0);
  s.amp_mm = r.Number("vibration.amp_mm", 4.0, 0.0, 10.0);
  {
    std::vector<double> d = r.Numbers("vibration.direction", {0, 0, 1}, -1e9, 1e9, false);
    const toml::node* n = root.at_path("vibration.direction").node();
    if (d.size() != 3) r.Fail(n, "vibration.direction", "expected 3 components, got " + std::to_string(d.size()));
    const double norm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(norm > 0)) r.Fail(n, "vibration.direction", "must not be the zero vector");
    s.direction = {d[0] / norm, d[1] / norm, d[2] / norm};
  }
  s.sma_g_cm2 = r.Numbers("bed.sma_g_cm2", {1.0}, 0.0, 3.0, true);
  s.patch_mm = r.Number("bed.patch_mm", 20.0, 5.0, 200.0);
  s.sensor_area_cm2 = r.Number("bed.sensor_area_cm2", 100.0, 1.0, 2000.0);
  s.force_model = r.String("force.model", "reduced", {"full", "reduced", "cached"});
  s.duration_s = r.Number("force.duration_s", 0.0, 0.0, 60.0);
  if (s.duration_s != 0.0 && s.duration_s < 0.05)
    r.Fail(root.at_path("force.duration_s").node(), "force.duration_s", "must be 0 (auto) or >= 0.05 s");
  s.sample_hz = r.Number("force.sample_hz", 50'000.0, 5'000.0, 200'000.0);
  s.force_seed = std::uint64_t(r.Integer("force.seed", 1, 0, INT64_MAX));
  s.spheres_per_seed = int(r.Integer("force.spheres_per_seed", 5, 1, 20));
  s.dem_threads = int(r.Integer("force.threads", 1, 1, 2));
  s.warmup_cycles = int(r.Integer("force.warmup_cycles", -1, -1, 64));
  s.sensor.sensitivity_v_per_n = r.Number("sensors.sensitivity_v_per_n", s.sensor.sensitivity_v_per_n, 1e-4, 10);
  s.sensor.carried_mass_kg = r.Number("sensors.tray_mass_kg", s.sensor.carried_mass_kg, 0.0, 10.0);
  s.sensor.natural_freq_hz = r.Number("sensors.natural_freq_hz", s.sensor.natural_freq_hz, 50, 20000);
  s.sensor.damping_ratio = r.Number("sensors.damping_ratio", s.sensor.damping_ratio, 0.001, 2);
  s.sensor.output_bias_v = r.Number("sensors.output_bias_v", s.sensor.output_bias_v, -10, 10);
  s.sensor.output_impedance_ohm = r.Number("sensors.output_impedance_ohm", s.sensor.output_impedance_ohm, 0, 1e6);
  s.sensitivity_tc_per_k = r.Number("sensors.sensitivity_tc_per_k", s.sensitivity_tc_per_k, -0.01, 0.01);
  s.sensor.noise_v_per_sqrt_hz = r.Number("sensors.noise_v_per_sqrt_hz", 0.0, 0.0, 1e-3);
  s.noise_bandwidth_hz = r.Number("sensors.noise_bandwidth_hz", 2000.0, 10, 20000);
  s.noise_seed = std::uint64_t(r.Integer("sensors.noise_seed", 1, 0, INT64_MAX));
  s.frontend_bandwidth_hz = r.Number("sensors.frontend_bandwidth_hz", s.frontend_bandwidth_hz, 0, 20000);
  if (s.frontend_bandwidth_hz != 0.0 && s.frontend_bandwidth_hz < 20.0)
    r.Fail(root.at_path("sensors.frontend_bandwidth_hz").node(), "sensors.frontend_bandwidth_hz",
           "must be 0 (unlimited) or >= 20 Hz");
  s.rail_low_v = r.Number("sensors.rail_low_v", s.rail_low_v, -15, 15);
  s.rail_high_v = r.Number("sensors.rail_high_v", s.rail_high_v, -15, 15);
  if (!(s.rail_low_v < s.rail_high_v))
    r.Fail(root.at_path("sensors.rail_high_v").node(), "sensors.rail_high_v", "must be above sensors.rail_low_v");
  s.mismatch_sensitivity_rel = r.Number("sensors.mismatch.sensitivity_rel", 0, -0.5, 0.5);
  s.mismatch_mass_rel = r.Number("sensors.mismatch.mass_rel", 0, -0.5, 0.5);
  s.mismatch_natural_freq_rel = r.Number("sensors.mismatch.natural_freq_rel", 0, -0.5, 0.5);
  s.mismatch_phase_deg = r.Number("sensors.mismatch.phase_deg", 0, -45, 45);
  // Each in range, but the sensor model's filters need their corners below
  // the force record's Nyquist frequency (sample_hz / 2).
  {
    const double nyquist_hz = 0.5 * s.sample_hz;
    auto node = [&](const char* a, const char* b) {
      const toml::node* n = root.at_path(a).node();
      return n ? n : root.at_path(b).node();
    };
    auto nyq = [&](double f_hz, const char* key, const std::string& what) {
      if (f_hz < nyquist_hz) return;
      char msg[256];
      std::snprintf(msg, sizeof msg, "%s %g Hz must be below half of force.sample_hz (%g Hz)", what.c_str(), f_hz,
                    nyquist_hz);
      r.Fail(node(key, "force.sample_hz"), key, msg);
    };
    nyq(s.sensor.natural_freq_hz * (1.0 + std::max(0.0, s.mismatch_natural_freq_rel)), "sensors.natural_freq_hz",
        s.mismatch_natural_freq_rel > 0 ? "the sensors' natural frequency (sensor 2's, with sensors.mismatch.natural_freq_rel)"
                                        : "the sensors' natural frequency");
    if (s.sensor.noise_v_per_sqrt_hz > 0) nyq(s.noise_bandwidth_hz, "sensors.noise_bandwidth_hz", "the noise bandwidth");
    if (s.frontend_bandwidth_hz > 0) nyq(s.frontend_bandwidth_hz, "sensors.frontend_bandwidth_hz", "the front-end bandwidth");
  }
  s.bench_netlist = r.String("circuit.bench_netlist", s.bench_netlist);
  s.reltol = r.Number("circuit.reltol", 1e-4, 1e-8, 1e-2);
  s.temperature_c = r.Number("circuit.temperature_c", 27.0, -40.0, 125.0);  // circuit/temperature.h's range
  s.step_rel_tol = r.Number("circuit.step_rel_tol", 1e-4, 1e-8, 1e-1);
  s.tmax_s = r.Number("circuit.tmax_s", 0.25e-3, 1e-7, 0.01);
  s.limiter_tau_s = r.Number("circuit.limiter_tau_s", 0.0, 0.0, 1.0);
  s.method = r.String("circuit.method", "trap", {"trap", "gear"});
  s.reading_method = r.String("circuit.reading_method", "split", {"split", "shooting", "fixed_point"});
  s.split_fine_step_s = r.Number("circuit.split_fine_step_s", s.split_fine_step_s, 1e-6, 0.01);
  s.split_coarse_step_s = r.Number("circuit.split_coarse_step_s", s.split_coarse_step_s, 1e-5, 0.05);
  if (s.split_coarse_step_s < s.split_fine_step_s)
    r.Fail(root.at_path("circuit.split_coarse_step_s").node(), "circuit.split_coarse_step_s",
           "must be >= circuit.split_fine_step_s");
  s.split_ac_points_per_decade = int(r.Integer("circuit.split_ac_points_per_decade", s.split_ac_points_per_decade, 0, 1000));
  s.split_rail_margin_v = r.Number("circuit.split_rail_margin_v", s.split_rail_margin_v, 0.0, 2.5);
  s.coarse_factor = r.Number("circuit.coarse_factor", 10.0, 1.0, 1000.0);
  s.warm_cycles = int(r.Integer("circuit.warm_cycles", 2, 1, 64));
  s.scatter_budget_rel = r.Number("circuit.scatter_budget_rel", s.scatter_budget_rel, 1e-5, 0.5);
  s.coarse_blocks = int(r.Integer("circuit.coarse_blocks", s.coarse_blocks, 0, 8));
  s.fine_tail_cycles = int(r.Integer("circuit.fine_tail_cycles", s.fine_tail_cycles, 0, 64));
  s.warm_start = r.Bool("circuit.warm_start", true);
  s.average_cycles = int(r.Integer("circuit.average_cycles", 4, 2, 64));
  s.settle_max_cycles = int(r.Integer("circuit.settle_max_cycles", 60, 3, 1000));
  s.averaging = r.String("circuit.averaging", s.averaging, {"fixed", "auto"});
  s.max_average_cycles = int(r.Integer("circuit.max_average_cycles", s.max_average_cycles, 2, 4096));
  if (s.max_average_cycles < s.average_cycles)
    r.Fail(root.at_path("circuit.max_average_cycles").node(), "circuit.max_average_cycles",  // the default is >= 64
           "value (" + std::to_string(s.max_average_cycles) +
               ") must be at least circuit.average_cycles (" + std::to_string(s.average_cycles) + ")");
  s.scatter_pilot_cycles = int(r.Integer("circuit.scatter_pilot_cycles", s.scatter_pilot_cycles, 16, 4096));
  s.skipping_bed_average_cycles =
      int(r.Integer("circuit.skipping_bed_average_cycles", s.skipping_bed_average_cycles, 0, 64));
  s.settle_tol_v = r.Number("circuit.settle_tol_v", 1e-4, 1e-9, 1.0);
  s.params = r.NumberTable("circuit.params");
  s.want_reading = r.Bool("outputs.reading", true);
  s.want_force_csv = r.Bool("outputs.force_csv", false);
  s.want_sensor_csv = r.Bool("outputs.sensor_csv", false);
  s.want_spectra = r.Bool("outputs.spectra", false);
  s.node_waveforms = r.Strings("outputs.node_waveforms");
  s.cache_max_mb = r.Number("cache.max_mb", -1, 0, 1e7);
  // These names reach ngspice's `save` command: vector names only.
  for (std::size_t i = 0; i < s.node_waveforms.size(); ++i)
    if (const std::string why = VectorNameProblem(s.node_waveforms[i]); !why.empty())
      r.Fail(root.at_path("outputs.node_waveforms").as_array()->get(i), "outputs.node_waveforms",
             "\"" + Printable(s.node_waveforms[i]) + "\" is not a vector name: " + why +
                 " (expected e.g. \"v(out)\", \"v(xchain.vref)\", \"i(vdd)\")");
  s.has_calibration = root.contains("calibration");
  {
    const std::vector<double> types = r.Numbers("calibration.seed_types", {1, 2}, 1, 2, false);
    s.cal_seed_types.clear();
    for (double t : types) {
      if (t != std::floor(t))
        r.Fail(root.at_path("calibration.seed_types").node(), "calibration.seed_types", "seed types are 1 or 2");
      s.cal_seed_types.push_back(int(t));
    }
  }
  s.cal_freqs_hz = r.Numbers("calibration.freqs_hz", s.cal_freqs_hz, 5, 20, false);
  s.cal_amps_mm = r.Numbers("calibration.amps_mm", s.cal_amps_mm, 0.5, 10, false);
  s.cal_repeats = int(r.Integer("calibration.repeats", 3, 2, 20));
  s.cal_fit_repeats = int(r.Integer("calibration.fit_repeats", 2, 1, s.cal_repeats - 1));
  s.cal_master_seed = std::uint64_t(r.Integer("calibration.master_seed", 20261212, 0, INT64_MAX));
  s.cal_offgrid_freqs_hz = r.Numbers("calibration.offgrid_freqs_hz", s.cal_offgrid_freqs_hz, 5, 20, false);
  s.cal_offgrid_amps_mm = r.Numbers("calibration.offgrid_amps_mm", s.cal_offgrid_amps_mm, 0.5, 10, false);
  if (s.cal_offgrid_freqs_hz.size() != s.cal_offgrid_amps_mm.size())
    r.Fail(root.at_path("calibration.offgrid_amps_mm").node(), "calibration.offgrid_amps_mm",
           "must have as many entries as calibration.offgrid_freqs_hz");
  return s;
}

}  // namespace seedsim::scene
