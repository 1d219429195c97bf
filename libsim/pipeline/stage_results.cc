#include "pipeline/stage_results.h"

#include <set>
#include <type_traits>

namespace seedsim::pipeline {

namespace {

// The one list of CircuitResult's stored fields, for writing (R const) and
// reading (R mutable). Names are the entry's; keep them when fields move.
template <class A, class R>
void Schema(A& a, R& r) {
  a.Num("reading_v", r.reading_v);
  a.Num("settled", r.settled);
  a.Num("cycles_simulated", r.cycles_simulated);
  a.Num("time_points", r.time_points);
  a.Num("ac_points", r.ac_points);
  a.Num("circuit_wall_s", r.circuit_wall_s);
  a.Num("error_estimate_v", r.error_estimate_v);
  a.Num("recovery_rung", r.recovery_rung);
  a.Text("reading_path", r.reading_path);
  a.Text("reading_path_note", r.reading_path_note);
  a.OptNum("guard_margin_v", r.guard_margin_v);
  a.OptNum("guard_slew_fraction", r.guard_slew_fraction);
  a.Swings("stage_min_v:", "stage_max_v:", r.stage_swing_v);
  a.Array("time", r.node_time_s);
  a.Arrays("node:", r.node_values);
  a.Spectra(r.spectra);
  a.Num("force_in_validated_range", r.force_in_validated_range);
  a.Text("force_range_note", r.force_range_note);
  a.Num("weight_n", r.weight_n);
  a.Num("mean_force_n", r.mean_force_n);
  a.Num("seed_count", r.seed_count);
  a.OptNum("averaged_cycles", r.averaged_cycles);
  a.Num("scatter_cycles", r.scatter_cycles);
  a.Num("cycle_scatter_rel", r.cycle_scatter_rel);
  a.Num("scatter_lag1", r.scatter_lag1);
  a.Num("sensor1_min_v", r.sensor1_min_v);
  a.Num("sensor1_max_v", r.sensor1_max_v);
  a.Num("sensor2_min_v", r.sensor2_min_v);
  a.Num("sensor2_max_v", r.sensor2_max_v);
  a.Num("sensor_clipped_samples", r.sensor_clipped_samples);
}

template <class A, class S>
void SpectraSchema(A& a, S& s) {
  a.Array("spectrum:freq_hz", s.freq_hz);
  a.Arrays("spectrum_amplitude:", s.amplitude);
  a.Num("psi_deg", s.psi_deg);
  a.Num("residual_inertia_v", s.residual_inertia_v);
  a.Num("seed_signal_v", s.seed_signal_v);
}

constexpr const char* kSchemaField = "circuit_result_schema";
constexpr const char* kHasSpectraField = "has_spectra";

struct Writer {
  Blob b;
  template <class T>
  void Num(const std::string& name, const T& v) {
    b.scalars[name] = double(v);
  }
  void Text(const std::string& name, const std::string& v) { b.strings[name] = v; }
  template <class T>
  void OptNum(const std::string& name, const std::optional<T>& v) {
    if (v) b.scalars[name] = double(*v);
  }
  void Array(const std::string& name, const std::vector<double>& v) { b.arrays[name] = v; }
  void Arrays(const std::string& prefix, const std::map<std::string, std::vector<double>>& m) {
    for (const auto& [name, v] : m) b.arrays[prefix + name] = v;
  }
  void Swings(const std::string& lo, const std::string& hi, const std::map<std::string, std::pair<double, double>>& m) {
    for (const auto& [node, mm] : m) {
      b.scalars[lo + node] = mm.first;
      b.scalars[hi + node] = mm.second;
    }
  }
  void Spectra(const std::optional<CircuitSpectra>& s) {
    b.scalars[kHasSpectraField] = s ? 1.0 : 0.0;
    if (s) SpectraSchema(*this, *s);
  }
};

// Reads every field the schema names and remembers which it used; a field
// missing, or one left over, makes the entry unusable.
struct Reader {
  const Blob& b;
  std::string problem;
  std::set<std::string> used;  // "s:", "t:", "a:" + name

  bool Take(const char* kind, const std::string& name, bool present) {
    if (!present) {
      if (problem.empty()) problem = std::string("has no field '") + name + "'";
      return false;
    }
    used.insert(kind + name);
    return true;
  }
  template <class T>
  void Num(const std::string& name, T& v) {
    const auto it = b.scalars.find(name);
    if (!Take("s:", name, it != b.scalars.end())) return;
    if constexpr (std::is_same_v<T, bool>)
      v = it->second != 0.0;
    else
      v = T(it->second);
  }
  void Text(const std::string& name, std::string& v) {
    const auto it = b.strings.find(name);
    if (Take("t:", name, it != b.strings.end())) v = it->second;
  }
  template <class T>
  void OptNum(const std::string& name, std::optional<T>& v) {
    v.reset();
    const auto it = b.scalars.find(name);
    if (it == b.scalars.end()) return;
    used.insert("s:" + name);
    v = T(it->second);
  }
  void Array(const std::string& name, std::vector<double>& v) {
    const auto it = b.arrays.find(name);
    if (Take("a:", name, it != b.arrays.end())) v = it->second;
  }
  void Arrays(const std::string& prefix, std::map<std::string, std::vector<double>>& m) {
    m.clear();
    for (const auto& [name, v] : b.arrays)
      if (name.rfind(prefix, 0) == 0) {
        m[name.substr(prefix.size())] = v;
        used.insert("a:" + name);
      }
  }
  void Swings(const std::string& lo, const std::string& hi, std::map<std::string, std::pair<double, double>>& m) {
    m.clear();
    for (const auto& [name, v] : b.scalars) {
      if (name.rfind(lo, 0) != 0) continue;
      const std::string node = name.substr(lo.size());
      const auto max_it = b.scalars.find(hi + node);
      if (!Take("s:", hi + node, max_it != b.scalars.end())) return;
      used.insert("s:" + name);
      m[node] = {v, max_it->second};
    }
  }
  void Spectra(std::optional<CircuitSpectra>& s) {
    bool has = false;
    Num(kHasSpectraField, has);
    s.reset();
    if (!has) return;
    s.emplace();
    SpectraSchema(*this, *s);
  }
  std::string Leftover() const {
    for (const auto& [name, v] : b.scalars)
      if (!used.count("s:" + name)) return name;
    for (const auto& [name, v] : b.strings)
      if (!used.count("t:" + name)) return name;
    for (const auto& [name, v] : b.arrays)
      if (!used.count("a:" + name)) return name;
    return "";
  }
};

// Counts the schema's entries (one per member).
struct Counter {
  std::size_t n = 0;
  template <class... T>
  void Num(const T&...) { ++n; }
  template <class... T>
  void Text(const T&...) { ++n; }
  template <class... T>
  void OptNum(const T&...) { ++n; }
  template <class... T>
  void Array(const T&...) { ++n; }
  template <class... T>
  void Arrays(const T&...) { ++n; }
  template <class... T>
  void Swings(const T&...) { ++n; }
  template <class... T>
  void Spectra(const T&...) { ++n; }
};

}  // namespace

std::size_t CircuitResultSchemaMembers() {
  Counter c;
  const CircuitResult r;
  Schema(c, r);
  return c.n;
}
std::size_t CircuitSpectraSchemaMembers() {
  Counter c;
  const CircuitSpectra s;
  SpectraSchema(c, s);
  return c.n;
}

Blob EncodeCircuitResult(const CircuitResult& r) {
  Writer w;
  w.b.scalars[kSchemaField] = kCircuitResultSchema;
  Schema(w, r);
  return std::move(w.b);
}

std::optional<CircuitResult> DecodeCircuitResult(const Blob& b, std::string* why) {
  auto fail = [&](const std::string& reason) -> std::optional<CircuitResult> {
    if (why) *why = reason;
    return std::nullopt;
  };
  const auto schema = b.scalars.find(kSchemaField);
  if (schema == b.scalars.end() || schema->second != kCircuitResultSchema)
    return fail("is not a circuit result of schema " + std::to_string(kCircuitResultSchema));
  CircuitResult r;
  Reader rd{b, {}, {"s:" + std::string(kSchemaField)}};
  Schema(rd, r);
  if (!rd.problem.empty()) return fail(rd.problem);
  if (const std::string extra = rd.Leftover(); !extra.empty()) return fail("has an unknown field '" + extra + "'");
  return r;
}

}  // namespace seedsim::pipeline
