#include "montecarlo/tolerance.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "circuit/data_dir.h"
#include "montecarlo/decorrelated_lhs.h"

namespace seedsim::montecarlo {

namespace {

using scene::SceneError;

const std::vector<std::string> kSpecial = {
    "sensors.sensitivity_v_per_n", "sensors.tray_mass_kg", "sensors.natural_freq_hz", "sensors.damping_ratio",
    "sensors.noise_v_per_sqrt_hz", "sensors.mismatch.sensitivity_rel", "sensors.mismatch.mass_rel",
    "sensors.mismatch.natural_freq_rel", "sensors.mismatch.phase_deg", "vibration.freq_hz", "vibration.amp_mm",
    "opamp.gbw", "diode.is"};

// Nominal values of the op-amp and diode model parameters (models/opamp.lib, models/diode.lib).
constexpr double kOpampGbwHz = 1e6;
constexpr double kDiodeIsA = 1e-8;

std::string Hex(std::uint64_t v) {
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  int Line(const toml::node* n) const { return n ? int(n->source().begin.line) : 0; }
  [[noreturn]] void Fail(const toml::node* n, const std::string& key, const std::string& msg) const {
    throw SceneError(file_, Line(n), key, msg);
  }
  void Allow(const toml::table& t, const std::string& prefix, const std::set<std::string>& keys) const {
    for (const auto& [k, v] : t)
      if (!keys.count(std::string(k.str()))) {
        std::string allowed;
        for (const auto& a : keys) allowed += (allowed.empty() ? "" : ", ") + a;
        Fail(&v, prefix + std::string(k.str()), "unknown key; allowed here: " + allowed);
      }
  }
  double Number(const toml::table& t, const std::string& prefix, const char* key, double def, double lo, double hi) const {
    const toml::node* n = t.get(key);
    if (!n) return def;
    double v;
    if (auto f = n->value_exact<double>()) v = *f;
    else if (auto i = n->value_exact<int64_t>()) v = double(*i);
    else Fail(n, prefix + key, "expected a number");
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream s;
      s << "value " << v << " out of range [" << lo << ", " << hi << "]";
      Fail(n, prefix + key, s.str());
    }
    return v;
  }
  int64_t Integer(const toml::table& t, const std::string& prefix, const char* key, int64_t def, int64_t lo, int64_t hi) const {
    const toml::node* n = t.get(key);
    if (!n) return def;
    auto i = n->value_exact<int64_t>();
    if (!i) Fail(n, prefix + key, "expected an integer");
    if (*i < lo || *i > hi)
      Fail(n, prefix + key, "value " + std::to_string(*i) + " out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return *i;
  }
  bool Bool(const toml::table& t, const std::string& prefix, const char* key, bool def) const {
    const toml::node* n = t.get(key);
    if (!n) return def;
    auto b = n->value_exact<bool>();
    if (!b) Fail(n, prefix + key, "expected a boolean");
    return *b;
  }
  std::string String(const toml::table& t, const std::string& prefix, const char* key, const std::string& def,
                     const std::vector<std::string>& allowed = {}) const {
    const toml::node* n = t.get(key);
    if (!n) return def;
    auto s = n->value_exact<std::string>();
    if (!s) Fail(n, prefix + key, "expected a string");
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), *s) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + ("\"" + a + "\"");
      Fail(n, prefix + key, "value \"" + *s + "\" not allowed; allowed values: " + list);
    }
    return *s;
  }
  std::vector<double> Numbers(const toml::table& t, const std::string& prefix, const char* key, std::vector<double> def,
                              double lo, double hi) const {
    const toml::node* n = t.get(key);
    if (!n) return def;
    const toml::array* a = n->as_array();
    if (!a || a->empty()) Fail(n, prefix + key, "expected a non-empty array of numbers");
    std::vector<double> out;
    for (const toml::node& e : *a) {
      double v;
      if (auto f = e.value_exact<double>()) v = *f;
      else if (auto i = e.value_exact<int64_t>()) v = double(*i);
      else Fail(&e, prefix + key, "expected a number");
      if (!std::isfinite(v) || v < lo || v > hi) {
        std::ostringstream s;
        s << "value " << v << " out of range [" << lo << ", " << hi << "]";
        Fail(&e, prefix + key, s.str());
      }
      out.push_back(v);
    }
    return out;
  }
  Deviation ReadDeviation(const toml::table& t, const std::string& prefix, bool relative) const {
    Deviation d;
    const std::string dist = String(t, prefix, "dist", "uniform", {"uniform", "normal", "truncnormal"});
    d.dist = dist == "uniform" ? Dist::kUniform : dist == "normal" ? Dist::kNormal : Dist::kTruncNormal;
    const double big = relative ? 0.5 : 1e30;
    d.tol = Number(t, prefix, "tol", 0.0, 0.0, big);
    d.sigma = Number(t, prefix, "sigma", d.tol / 3.0, 0.0, big);
    if (d.dist != Dist::kNormal && !(d.tol > 0)) Fail(t.get("tol"), prefix + "tol", "a " + dist + " deviation needs tol > 0");
    if (d.dist != Dist::kUniform && !(d.sigma > 0)) Fail(t.get("sigma"), prefix + "sigma", "a normal deviation needs sigma > 0 (or tol, giving sigma = tol/3)");
    return d;
  }

 private:
  std::string file_;
};

bool ValidName(const std::string& s) {
  if (s.empty() || s.size() > 100) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_')) return false;
  return true;
}

double SceneNominal(const scene::Scene& s, const std::string& t) {
  if (t == "sensors.sensitivity_v_per_n") return s.sensor.sensitivity_v_per_n;
  if (t == "sensors.tray_mass_kg") return s.sensor.carried_mass_kg;
  if (t == "sensors.natural_freq_hz") return s.sensor.natural_freq_hz;
  if (t == "sensors.damping_ratio") return s.sensor.damping_ratio;
  if (t == "sensors.noise_v_per_sqrt_hz") return s.sensor.noise_v_per_sqrt_hz;
  if (t == "sensors.mismatch.sensitivity_rel") return s.mismatch_sensitivity_rel;
  if (t == "sensors.mismatch.mass_rel") return s.mismatch_mass_rel;
  if (t == "sensors.mismatch.natural_freq_rel") return s.mismatch_natural_freq_rel;
  if (t == "sensors.mismatch.phase_deg") return s.mismatch_phase_deg;
  if (t == "opamp.gbw") return kOpampGbwHz;
  if (t == "diode.is") return kDiodeIsA;
  return NAN;
}

}  // namespace

double Deviation::FromUniform(double u) const {
  switch (dist) {
    case Dist::kUniform: return tol * (2.0 * u - 1.0);
    case Dist::kNormal: return sigma * NormalQuantile(u);
    case Dist::kTruncNormal: {
      const double a = NormalCdf(-tol / sigma), b = NormalCdf(tol / sigma);
      return std::clamp(sigma * NormalQuantile(a + u * (b - a)), -tol, tol);
    }
  }
  return 0.0;
}

double Deviation::StandardUncertainty() const {
  switch (dist) {
    case Dist::kUniform: return tol / std::sqrt(3.0);
    case Dist::kNormal: return sigma;
    case Dist::kTruncNormal: {
      const double k = tol / sigma;
      const double phi = std::exp(-k * k / 2) / std::sqrt(2 * M_PI);
      const double mass = 2 * NormalCdf(k) - 1;
      return sigma * std::sqrt(1 - 2 * k * phi / mass);
    }
  }
  return 0.0;
}

double Deviation::Limit() const { return dist == Dist::kNormal ? 3 * sigma : tol; }

double Tolerance::StandardUncertaintySi(const std::map<std::string, Deviation>& lots) const {
  double u = instance.StandardUncertainty();
  if (!lot.empty()) u = std::hypot(u, lots.at(lot).StandardUncertainty());
  return relative ? u * std::fabs(nominal) : u;
}

bool MonteCarloPlan::HasMode(const std::string& m) const {
  return std::find(modes.begin(), modes.end(), m) != modes.end();
}

const std::vector<std::string>& SpecialTargets() { return kSpecial; }

MonteCarloPlan LoadMonteCarloPlan(const std::string& path) {
  MonteCarloPlan p;
  p.base = scene::LoadScene(path);  // checks everything but [montecarlo] and [[tolerance]]
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw SceneError(path, int(e.source().begin.line), "", std::string("TOML syntax error: ") + std::string(e.description()));
  }
  {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    p.scene_text_hash = Hex(NameId(bytes));
  }
  Reader r(path);
  const toml::table* mc = root.get_as<toml::table>("montecarlo");
  if (!mc) throw SceneError(path, 0, "montecarlo", "a Monte Carlo scene needs a [montecarlo] table (see scenes/README.md)");
  const std::string pre = "montecarlo.";
  r.Allow(*mc, pre, {"seed_types", "freqs_hz", "amps_mm", "kappas", "factory_kappas", "modes", "tables", "spec_pct",
                     "sampling", "recycle_every", "sample_timeout_s", "gum", "gum_point", "corners", "force_seed",
                     "lots", "groups"});
  {
    const auto types = r.Numbers(*mc, pre, "seed_types", {1, 2}, 1, 2);
    p.seed_types.clear();
    for (double t : types) {
      if (t != std::floor(t)) r.Fail(mc->get("seed_types"), pre + "seed_types", "seed types are 1 or 2");
      p.seed_types.push_back(int(t));
    }
  }
  p.freqs_hz = r.Numbers(*mc, pre, "freqs_hz", p.freqs_hz, 5, 20);
  p.amps_mm = r.Numbers(*mc, pre, "amps_mm", p.amps_mm, 0.5, 10);
  if (p.freqs_hz.size() != p.amps_mm.size())
    r.Fail(mc->get("amps_mm"), pre + "amps_mm", "must have as many entries as montecarlo.freqs_hz (paired settings)");
  p.kappas = r.Numbers(*mc, pre, "kappas", p.kappas, 0.05, 3);
  p.factory_kappas = r.Numbers(*mc, pre, "factory_kappas", p.factory_kappas, 0.05, 3);
  if (const toml::node* n = mc->get("modes")) {
    const toml::array* a = n->as_array();
    if (!a || a->empty()) r.Fail(n, pre + "modes", "expected a non-empty array of \"nominal\" / \"factory\"");
    p.modes.clear();
    for (const toml::node& e : *a) {
      auto s = e.value_exact<std::string>();
      if (!s || (*s != "nominal" && *s != "factory"))
        r.Fail(&e, pre + "modes", "allowed values: \"nominal\", \"factory\"");
      p.modes.push_back(*s);
    }
  }
  if (p.HasMode("factory") && p.factory_kappas.size() < 2)
    r.Fail(mc->get("factory_kappas"), pre + "factory_kappas", "the factory calibration needs at least 2 reference loads");
  p.tables_dir = r.String(*mc, pre, "tables", p.tables_dir);
  p.tables_label = p.tables_dir;
  if (!p.tables_dir.empty() && p.tables_dir[0] != '/') p.tables_dir = circuit::DataPath(p.tables_dir);
  if (p.HasMode("nominal") && !std::filesystem::exists(std::filesystem::path(p.tables_dir) / "calibration.csv"))
    r.Fail(mc->get("tables"), pre + "tables", "no calibration.csv in " + p.tables_dir + " (the nominal calibration tables)");
  p.spec_pct = r.Number(*mc, pre, "spec_pct", p.spec_pct, 0.001, 100);
  {
    const std::string sm = r.String(*mc, pre, "sampling", "lhs", {"lhs", "lhs_ic", "mc"});
    p.sampling = sm == "lhs" ? Sampling::kLatinHypercube : sm == "lhs_ic" ? Sampling::kLatinHypercubeIc : Sampling::kPlain;
  }
  p.recycle_every = int(r.Integer(*mc, pre, "recycle_every", p.recycle_every, 1, 1000000));
  p.sample_timeout_s = r.Number(*mc, pre, "sample_timeout_s", p.sample_timeout_s, 1, 1e6);
  p.gum = r.Bool(*mc, pre, "gum", p.gum);
  p.corners = int(r.Integer(*mc, pre, "corners", p.corners, 0, 100));
  p.force_seed = std::uint64_t(r.Integer(*mc, pre, "force_seed", int64_t(p.force_seed), 0, INT64_MAX));
  if (const toml::table* lots = mc->get_as<toml::table>("lots"))
    for (const auto& [k, v] : *lots) {
      const std::string lp = pre + "lots." + std::string(k.str()) + ".";
      const toml::table* t = v.as_table();
      if (!t) r.Fail(&v, lp, "expected a table {dist, tol, sigma}");
      r.Allow(*t, lp, {"dist", "tol", "sigma"});
      p.lots[std::string(k.str())] = r.ReadDeviation(*t, lp, true);
    }
  if (const toml::table* groups = mc->get_as<toml::table>("groups"))
    for (const auto& [k, v] : *groups) {
      const std::string gp = pre + "groups." + std::string(k.str()) + ".";
      const toml::table* t = v.as_table();
      if (!t) r.Fail(&v, gp, "expected a table {rho}");
      r.Allow(*t, gp, {"rho"});
      p.groups[std::string(k.str())] = r.Number(*t, gp, "rho", 0.5, 0.0, 1.0);
    }

  const toml::node* tn = root.get("tolerance");
  const toml::array* arr = tn ? tn->as_array() : nullptr;
  if (tn && !arr) r.Fail(tn, "tolerance", "expected [[tolerance]] entries (an array of tables)");
  std::set<std::string> seen;
  if (arr)
    for (const toml::node& e : *arr) {
      const toml::table* t = e.as_table();
      if (!t) r.Fail(&e, "tolerance", "expected a table");
      Tolerance tol;
      tol.line = r.Line(t);
      r.Allow(*t, "tolerance.", {"target", "nominal", "kind", "dist", "tol", "sigma", "lot", "group"});
      tol.target = r.String(*t, "tolerance.", "target", "");
      if (!ValidName(tol.target))
        r.Fail(t->get("target") ? t->get("target") : t, "tolerance.target",
               "needs a target: a circuit.params name (letters, digits, '.', '_') or one of sensors.*, vibration.*, opamp.gbw, diode.is (see scenes/README.md)");
      if (!seen.insert(tol.target).second) r.Fail(t->get("target"), "tolerance.target", "duplicate target '" + tol.target + "'");
      tol.relative = r.String(*t, "tolerance.", "kind", "relative", {"relative", "absolute"}) == "relative";
      const bool special = std::find(kSpecial.begin(), kSpecial.end(), tol.target) != kSpecial.end();
      const bool vibration = tol.target.rfind("vibration.", 0) == 0;
      if (!special && (tol.target.rfind("sensors.", 0) == 0 || vibration || tol.target.rfind("opamp.", 0) == 0 ||
                       tol.target.rfind("diode.", 0) == 0))
        r.Fail(t->get("target"), "tolerance.target", "unknown target '" + tol.target + "'; allowed sensors./vibration./opamp./diode. targets: " +
               [] { std::string s; for (const auto& k : kSpecial) s += (s.empty() ? "" : ", ") + k; return s; }());
      double nominal = vibration ? (tol.relative ? 1.0 : 0.0) : special ? SceneNominal(p.base, tol.target) : NAN;
      if (!special && p.base.params.count(tol.target)) nominal = p.base.params.at(tol.target);
      if (t->get("nominal")) {
        if (special) r.Fail(t->get("nominal"), "tolerance.nominal", "the nominal of '" + tol.target + "' comes from the scene or the model; do not give it here");
        nominal = r.Number(*t, "tolerance.", "nominal", 0, -1e30, 1e30);
      }
      if (std::isnan(nominal))
        r.Fail(t, "tolerance.nominal", "circuit parameter '" + tol.target + "' needs a nominal value (SI) here or in [circuit.params]");
      tol.nominal = nominal;
      if (tol.relative && nominal == 0.0)
        r.Fail(t, "tolerance.kind", "a relative tolerance on '" + tol.target + "', whose nominal is 0: use kind = \"absolute\"");
      tol.instance = r.ReadDeviation(*t, "tolerance.", tol.relative);
      tol.lot = r.String(*t, "tolerance.", "lot", "");
      if (!tol.lot.empty() && !p.lots.count(tol.lot))
        r.Fail(t->get("lot"), "tolerance.lot", "no [montecarlo.lots." + tol.lot + "] table");
      if (!tol.lot.empty() && !tol.relative)
        r.Fail(t->get("lot"), "tolerance.lot", "lots are relative deviations; use them with kind = \"relative\"");
      tol.group = r.String(*t, "tolerance.", "group", "");
      if (!tol.group.empty() && !p.groups.count(tol.group))
        r.Fail(t->get("group"), "tolerance.group", "no [montecarlo.groups." + tol.group + "] table");
      p.tolerances.push_back(tol);
    }
  if (p.tolerances.empty()) throw SceneError(path, 0, "tolerance", "no [[tolerance]] entries: nothing varies");

  // [[variant]]: benches compared side by side (two or more, or none).
  const toml::node* vn = root.get("variant");
  const toml::array* varr = vn ? vn->as_array() : nullptr;
  if (vn && !varr) r.Fail(vn, "variant", "expected [[variant]] entries (an array of tables)");
  if (varr) {
    std::set<std::string> names;
    for (const toml::node& e : *varr) {
      const toml::table* t = e.as_table();
      if (!t) r.Fail(&e, "variant", "expected a table");
      Variant v;
      v.line = r.Line(t);
      r.Allow(*t, "variant.", {"name", "bench", "tables"});
      v.name = r.String(*t, "variant.", "name", "");
      const bool name_ok = !v.name.empty() && v.name.size() <= 40 &&
                           std::all_of(v.name.begin(), v.name.end(), [](char c) {
                             return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
                           });
      if (!name_ok)
        r.Fail(t->get("name") ? t->get("name") : t, "variant.name",
               "needs a name of 1..40 letters, digits, '_' or '-' (it names the variant's results folder)");
      if (!names.insert(v.name).second) r.Fail(t->get("name"), "variant.name", "duplicate variant '" + v.name + "'");
      v.bench_netlist = r.String(*t, "variant.", "bench", "");
      if (v.bench_netlist.empty())
        r.Fail(t->get("bench") ? t->get("bench") : t, "variant.bench",
               "needs a bench netlist (as circuit.bench_netlist, e.g. \"netlists/chain_bench_ref.cir\")");
      v.tables_label = r.String(*t, "variant.", "tables", p.tables_label);
      v.tables_dir = v.tables_label == p.tables_label ? p.tables_dir
                     : v.tables_label[0] == '/'        ? v.tables_label
                                                       : circuit::DataPath(v.tables_label);
      if (p.HasMode("nominal") && !std::filesystem::exists(std::filesystem::path(v.tables_dir) / "calibration.csv"))
        r.Fail(t->get("tables"), "variant.tables", "no calibration.csv in " + v.tables_dir + " (the nominal calibration tables)");
      p.variants.push_back(v);
    }
    if (p.variants.size() < 2)
      r.Fail(vn, "variant", "name two or more [[variant]] benches to compare (or none)");
  }

  // The readings of one sample.
  int setting = 0;
  for (int type : p.seed_types)
    for (std::size_t j = 0; j < p.freqs_hz.size(); ++j, ++setting) {
      for (double k : p.kappas) p.points.push_back({type, p.freqs_hz[j], p.amps_mm[j], k, false, setting});
      if (p.HasMode("factory"))
        for (double k : p.factory_kappas) p.points.push_back({type, p.freqs_hz[j], p.amps_mm[j], k, true, setting});
    }
  int validation = 0;
  for (const auto& pt : p.points) validation += pt.factory_reference ? 0 : 1;
  p.gum_point = int(r.Integer(*mc, pre, "gum_point", -1, -1, validation - 1));
  if (p.gum_point < 0) {
    // The middle validation point (by order).
    int want = validation / 2, i = 0;
    for (std::size_t k = 0; k < p.points.size(); ++k)
      if (!p.points[k].factory_reference && i++ == want) p.gum_point = int(k);
  } else {
    int i = 0;
    for (std::size_t k = 0; k < p.points.size(); ++k)
      if (!p.points[k].factory_reference && i++ == p.gum_point) { p.gum_point = int(k); break; }
  }
  return p;
}

std::vector<double> DrawSample(const MonteCarloPlan& plan, std::uint64_t seed, std::uint64_t index, std::uint64_t n) {
  // lhs_ic: the strata of all the run's independent draws (lots, groups,
  // instances, in this order) are chosen together (decorrelated_lhs.h).
  std::shared_ptr<const Strata> ic;
  std::size_t col = 0;
  if (plan.sampling == Sampling::kLatinHypercubeIc) {
    std::vector<std::uint64_t> ids;
    for (const auto& [name, dev] : plan.lots) ids.push_back(NameId("lot:" + name));
    for (const auto& [name, rho] : plan.groups) ids.push_back(NameId("group:" + name));
    for (const Tolerance& t : plan.tolerances) ids.push_back(NameId("instance:" + t.target));
    ic = CachedDecorrelatedStrata(seed, n, ids);
  }
  auto uniform = [&](std::uint64_t id) {
    if (!ic) return SampleUniform(plan.sampling, seed, index, n, id);
    const std::uint32_t stratum = (*ic)[col++].at(index);
    return (double(stratum) + CounterUniform(seed, index, id)) / double(n);
  };
  std::map<std::string, double> lot_draw, group_z;
  for (const auto& [name, dev] : plan.lots) lot_draw[name] = dev.FromUniform(uniform(NameId("lot:" + name)));
  for (const auto& [name, rho] : plan.groups) group_z[name] = NormalQuantile(uniform(NameId("group:" + name)));
  std::vector<double> v;
  for (const Tolerance& t : plan.tolerances) {
    double u = uniform(NameId("instance:" + t.target));
    if (!t.group.empty()) {
      const double rho = plan.groups.at(t.group);
      u = NormalCdf(std::sqrt(rho) * group_z.at(t.group) + std::sqrt(1 - rho) * NormalQuantile(u));
      u = std::clamp(u, 1e-16, 1 - 1e-16);
    }
    double d = t.instance.FromUniform(u);
    if (!t.lot.empty()) d += lot_draw.at(t.lot);
    v.push_back(t.relative ? t.nominal * (1.0 + d) : t.nominal + d);
  }
  return v;
}

scene::Scene InstrumentScene(const MonteCarloPlan& plan, const std::vector<double>& values, const ValidationPoint& p,
                             std::uint64_t force_seed, std::uint64_t noise_seed) {
  scene::Scene s = plan.base;
  s.name = "reading";
  s.seed_type = p.seed_type;
  s.freq_hz = p.f_hz;
  s.amp_mm = p.amp_mm;
  s.sma_g_cm2 = {p.kappa};
  s.force_seed = force_seed;
  s.noise_seed = noise_seed;
  s.want_reading = true;
  s.want_force_csv = s.want_sensor_csv = s.want_spectra = false;
  s.node_waveforms.clear();
  for (std::size_t i = 0; i < plan.tolerances.size(); ++i) {
    const Tolerance& t = plan.tolerances[i];
    const double x = values.at(i);
    const std::string& g = t.target;
    if (g == "sensors.sensitivity_v_per_n") s.sensor.sensitivity_v_per_n = x;
    else if (g == "sensors.tray_mass_kg") s.sensor.carried_mass_kg = x;
    else if (g == "sensors.natural_freq_hz") s.sensor.natural_freq_hz = x;
    else if (g == "sensors.damping_ratio") s.sensor.damping_ratio = x;
    else if (g == "sensors.noise_v_per_sqrt_hz") s.sensor.noise_v_per_sqrt_hz = std::max(0.0, x);
    else if (g == "sensors.mismatch.sensitivity_rel") s.mismatch_sensitivity_rel = x;
    else if (g == "sensors.mismatch.mass_rel") s.mismatch_mass_rel = x;
    else if (g == "sensors.mismatch.natural_freq_rel") s.mismatch_natural_freq_rel = x;
    else if (g == "sensors.mismatch.phase_deg") s.mismatch_phase_deg = x;
    else if (g == "vibration.freq_hz") s.freq_hz = t.relative ? p.f_hz * x : p.f_hz + x;
    else if (g == "vibration.amp_mm") s.amp_mm = t.relative ? p.amp_mm * x : p.amp_mm + x;
    else if (g == "opamp.gbw") s.params["param:opamp gbw"] = x;
    else if (g == "diode.is") s.params["model:d1n4148:is"] = x;
    else s.params[g] = x;
  }
  return s;
}

}  // namespace seedsim::montecarlo

namespace seedsim::montecarlo {

std::string NonPhysicalDraw(const MonteCarloPlan& plan, const std::vector<double>& values) {
  auto fmt = [](double x) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.4g", x);
    return std::string(buf);
  };
  for (std::size_t i = 0; i < plan.tolerances.size() && i < values.size(); ++i) {
    const Tolerance& t = plan.tolerances[i];
    const double x = values[i];
    const std::string& g = t.target;
    std::string need;  // what the value must be, when it is not
    if (g == "sensors.damping_ratio") {
      if (!(x >= 0)) need = "a damping ratio must be >= 0";
    } else if (g == "sensors.tray_mass_kg" || g == "sensors.natural_freq_hz" || g == "opamp.gbw" || g == "diode.is") {
      if (!(x > 0)) need = "must be > 0";
    } else if (g == "vibration.freq_hz" || g == "vibration.amp_mm") {
      for (const ValidationPoint& p : plan.points) {
        const double base = g == "vibration.freq_hz" ? p.f_hz : p.amp_mm;
        if (!((t.relative ? base * x : base + x) > 0)) need = "the vibration " + std::string(g == "vibration.freq_hz" ? "frequency" : "amplitude") + " must be > 0";
      }
    } else if (std::find(kSpecial.begin(), kSpecial.end(), g) == kSpecial.end() && !g.empty()) {
      const char letter = char(std::tolower(static_cast<unsigned char>(g[0])));
      if (!(x > 0)) {
        if (letter == 'r') need = "a resistance must be > 0 ohm";
        else if (letter == 'c') need = "a capacitance must be > 0 F";
        else if (letter == 'l') need = "an inductance must be > 0 H";
      }
    }
    if (!need.empty()) return "non-physical draw: " + g + " = " + fmt(x) + " (" + need + ")";
  }
  return "";
}

MonteCarloPlan VariantPlan(const MonteCarloPlan& plan, const Variant& v, const std::set<std::string>& instances,
                           std::vector<std::string>* skipped) {
  MonteCarloPlan p = plan;
  p.variants.clear();
  p.base.bench_netlist = v.bench_netlist;
  p.tables_dir = v.tables_dir;
  p.tables_label = v.tables_label;
  p.tolerances.clear();
  for (const Tolerance& t : plan.tolerances) {
    std::string lower = t.target;
    for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
    const bool special = std::find(kSpecial.begin(), kSpecial.end(), t.target) != kSpecial.end();
    if (special || instances.count(lower)) p.tolerances.push_back(t);
    else if (skipped) skipped->push_back(t.target);
  }
  return p;
}

void CheckCircuitTargets(const MonteCarloPlan& plan, const std::set<std::string>& instances) {
  for (const Tolerance& t : plan.tolerances) {
    if (std::find(kSpecial.begin(), kSpecial.end(), t.target) != kSpecial.end()) continue;
    std::string lower = t.target;
    for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (instances.count(lower)) continue;
    throw scene::SceneError(plan.base.path, t.line, "tolerance.target",
                            "unknown target '" + t.target + "': no instance of that name in the bench netlist " +
                                plan.base.bench_netlist + " (nor one of " + [] {
                                  std::string s;
                                  for (const auto& k : kSpecial) s += (s.empty() ? "" : ", ") + k;
                                  return s;
                                }() + "); see netlists/README.md");
  }
}

}  // namespace seedsim::montecarlo
