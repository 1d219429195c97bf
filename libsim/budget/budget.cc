#include "budget/budget.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <gsl/gsl_cdf.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "calibration/fit.h"
#include "calibration/interp.h"
#include "circuit/data_dir.h"
#include "montecarlo/gum_repeatability.h"
#include "pipeline/pipeline.h"

namespace seedsim::budget {

namespace {

namespace fs = std::filesystem;
using scene::SceneError;

constexpr int kModes = 2;  // 0 factory, 1 nominal
const char* const kModeNames[kModes] = {"factory", "nominal"};
constexpr int kMaxSearchCycles = 4096;

int ModeIndex(const std::string& m) { return m == "factory" ? 0 : 1; }

// The [budget] table's keys, read with their lines for errors.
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
  static bool AsNumber(const toml::node& n, double* v) {
    if (auto f = n.value_exact<double>()) return *v = *f, true;
    if (auto i = n.value_exact<int64_t>()) return *v = double(*i), true;
    return false;
  }
  void CheckRange(const toml::node* n, const std::string& key, double v, double lo, double hi) const {
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream s;
      s << "value " << v << " out of range [" << lo << ", " << hi << "]";
      Fail(n, key, s.str());
    }
  }
  double Number(const toml::table& t, const std::string& prefix, const char* key, double def, double lo, double hi) const {
    const toml::node* n = t.get(key);
    if (!n) return def;
    double v = 0;
    if (!AsNumber(*n, &v)) Fail(n, prefix + key, "expected a number");
    CheckRange(n, prefix + key, v, lo, hi);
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
      double v = 0;
      if (!AsNumber(e, &v)) Fail(&e, prefix + key, "expected a number");
      CheckRange(&e, prefix + key, v, lo, hi);
      out.push_back(v);
    }
    return out;
  }

 private:
  std::string file_;
};

std::string Resolve(const std::string& p) { return p.empty() || p[0] == '/' ? p : circuit::DataPath(p); }

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// Seeds of task i (force) and its readings j (noise), from the plan's seed.
std::uint64_t Mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

bool Same(double a, double b) { return std::fabs(a - b) < 1e-9; }

}  // namespace

std::vector<Setting> BudgetPlan::Settings(const calibration::CommittedCalibration& cal) const {
  std::vector<int> types = seed_types;
  std::vector<double> fs_hz = freqs_hz, as_mm = amps_mm;
  auto add = [](auto& v, auto x) {
    for (auto y : v)
      if (std::fabs(double(y) - double(x)) < 1e-9) return;
    v.push_back(x);
  };
  for (const auto& c : cal.curves) {
    if (seed_types.empty()) add(types, c.seed_type);
    if (freqs_hz.empty()) add(fs_hz, c.f_hz);
    if (amps_mm.empty()) add(as_mm, c.amp_mm);
  }
  std::sort(types.begin(), types.end());
  std::vector<Setting> out;
  for (int t : types)
    for (double a : as_mm)
      for (double f : fs_hz) out.push_back({t, f, a});
  return out;
}

BudgetPlan LoadBudgetPlan(const std::string& path) {
  BudgetPlan p;
  p.base = scene::LoadScene(path);  // checks everything but [budget]
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw SceneError(path, int(e.source().begin.line), "", std::string(e.description()));
  }
  const toml::table* b = root.get_as<toml::table>("budget");
  if (!b) throw SceneError(path, 0, "budget", "a budget scene needs a [budget] table (see scenes/README.md)");
  const Reader r(path);
  const std::string pre = "budget.";
  r.Allow(*b, pre,
          {"calibration", "averaging", "fit_repeats", "seed_types", "freqs_hz", "amps_mm", "kappas", "averaging_time_s",
           "spec_pct", "noise_repeats", "force_seed", "modes", "montecarlo", "tolerance_source", "numerical_error_v",
           "numerical_source", "supply", "temperature"});
  p.calibration_label = r.String(*b, pre, "calibration", "reports/calibration");
  p.calibration_dir = Resolve(p.calibration_label);
  for (const char* f : {"readings.csv", "calibration.csv", "global.csv"})
    if (!fs::is_regular_file(fs::path(p.calibration_dir) / f))
      r.Fail(b->get("calibration"), pre + "calibration",
             std::string("no ") + f + " in " + p.calibration_dir + " (a calibration report folder: seedsim calibrate --out)");
  p.averaging_csv = Resolve(r.String(*b, pre, "averaging", p.calibration_label + "/averaging.csv"));
  if (b->get("averaging") && !fs::is_regular_file(p.averaging_csv))
    r.Fail(b->get("averaging"), pre + "averaging", "not a file: " + p.averaging_csv);
  p.fit_repeats = int(r.Integer(*b, pre, "fit_repeats", p.fit_repeats, 1, 100));
  for (double t : r.Numbers(*b, pre, "seed_types", {}, 1, 2)) {
    if (t != std::floor(t)) r.Fail(b->get("seed_types"), pre + "seed_types", "seed types are 1 or 2");
    p.seed_types.push_back(int(t));
  }
  p.freqs_hz = r.Numbers(*b, pre, "freqs_hz", {}, 1, 100);
  p.amps_mm = r.Numbers(*b, pre, "amps_mm", {}, 0.1, 20);
  p.kappas = r.Numbers(*b, pre, "kappas", p.kappas, 0.01, 3.0);
  p.averaging_time_s = r.Number(*b, pre, "averaging_time_s", p.averaging_time_s, 0.01, 1000);
  p.spec_pct = r.Number(*b, pre, "spec_pct", p.spec_pct, 1e-3, 100);
  p.noise_repeats = int(r.Integer(*b, pre, "noise_repeats", p.noise_repeats, 2, 64));
  p.force_seed = std::uint64_t(r.Integer(*b, pre, "force_seed", int64_t(p.force_seed), 0, INT64_MAX));
  if (const toml::node* n = b->get("modes")) {
    const toml::array* a = n->as_array();
    if (!a || a->empty()) r.Fail(n, pre + "modes", "expected a non-empty array of \"factory\" / \"nominal\"");
    p.modes.clear();
    for (const toml::node& e : *a) {
      auto s = e.value_exact<std::string>();
      if (!s || (*s != "factory" && *s != "nominal"))
        r.Fail(&e, pre + "modes", "allowed values: \"factory\", \"nominal\"");
      if (std::find(p.modes.begin(), p.modes.end(), *s) == p.modes.end()) p.modes.push_back(*s);
    }
  }
  p.montecarlo_label = r.String(*b, pre, "montecarlo", "");
  p.montecarlo_summary = Resolve(p.montecarlo_label);
  if (!p.montecarlo_label.empty() && !fs::is_regular_file(p.montecarlo_summary))
    r.Fail(b->get("montecarlo"), pre + "montecarlo", "not a file: " + p.montecarlo_summary + " (a Monte Carlo summary.json)");
  p.tolerance_source = r.String(*b, pre, "tolerance_source", p.tolerance_source, {"monte_carlo", "gum"});
  p.numerical_error_v = r.Number(*b, pre, "numerical_error_v", 0.0, 0.0, 1.0);
  p.numerical_source = r.String(*b, pre, "numerical_source", "");
  if (p.numerical_error_v > 0 && p.numerical_source.empty())
    r.Fail(b->get("numerical_error_v"), pre + "numerical_source", "a numerical error needs its source (numerical_source)");
  if (const toml::node* n = b->get("supply")) {
    const toml::table* t = n->as_table();
    if (!t) r.Fail(n, pre + "supply", "expected a table [budget.supply]");
    const std::string sp = pre + "supply.";
    r.Allow(*t, sp, {"element", "nominal_v", "tolerance_rel", "factory_tolerance_rel", "dist", "source", "step_rel"});
    SupplyInput& s = p.supply;
    s.given = true;
    s.element = r.String(*t, sp, "element", s.element);
    std::string lower = s.element;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (lower.empty() || lower[0] != 'v' || lower.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_.") != std::string::npos)
      r.Fail(t->get("element"), sp + "element", "must name a voltage source of the bench (v..., letters, digits, _ and .)");
    s.element = lower;
    s.nominal_v = r.Number(*t, sp, "nominal_v", s.nominal_v, 0.1, 100);
    if (!t->get("tolerance_rel")) r.Fail(n, sp + "tolerance_rel", "the supply's tolerance is required");
    s.tolerance_rel = r.Number(*t, sp, "tolerance_rel", 0.0, 0.0, 0.5);
    s.factory_tolerance_rel = r.Number(*t, sp, "factory_tolerance_rel", 0.0, 0.0, 0.5);
    s.dist = r.String(*t, sp, "dist", s.dist, {"uniform", "normal"});
    s.step_rel = r.Number(*t, sp, "step_rel", 0.0, 0.0, 0.5);
    s.source = r.String(*t, sp, "source", "");
    if (s.source.empty()) r.Fail(n, sp + "source", "say where the supply's tolerance comes from (source = \"...\")");
    if (!(std::max(s.step_rel, s.tolerance_rel) > 0))
      r.Fail(t->get("tolerance_rel"), sp + "tolerance_rel", "> 0 needed (or step_rel > 0) for the sensitivity runs");
  }
  if (const toml::node* n = b->get("temperature")) {
    const toml::table* t = n->as_table();
    if (!t) r.Fail(n, pre + "temperature", "expected a table [budget.temperature]");
    const std::string tp = pre + "temperature.";
    r.Allow(*t, tp, {"min_c", "max_c", "source"});
    p.temperature.given = true;
    p.temperature.min_c = r.Number(*t, tp, "min_c", p.temperature.min_c, -55, 150);
    p.temperature.max_c = r.Number(*t, tp, "max_c", p.temperature.max_c, -55, 150);
    if (!(p.temperature.max_c > p.temperature.min_c)) r.Fail(t->get("max_c"), tp + "max_c", "must be above min_c");
    p.temperature.source = r.String(*t, tp, "source", "");
  }
  return p;
}

double CoverageFactor(double nu_eff) {
  // p = 95.45 %: k = 2 for ν = ∞ (JCGM 100 Table G.2).
  constexpr double p = 0.954499736103642;
  if (!std::isfinite(nu_eff) || nu_eff > 1e7) return gsl_cdf_ugaussian_Pinv(0.5 + p / 2);
  return gsl_cdf_tdist_Pinv(0.5 + p / 2, std::max(nu_eff, 1.0));
}

Combined Combine(const std::vector<Row>& rows) {
  Combined c;
  double ss = 0, biggest = -1;
  std::vector<std::pair<double, double>> finite;
  for (const Row& r : rows) {
    if (!r.evaluated) continue;
    ss += r.contribution_pct * r.contribution_pct;
    finite.emplace_back(r.contribution_pct, r.dof);
    if (r.contribution_pct > biggest) biggest = r.contribution_pct, c.dominant = r.key;
  }
  c.u_c_pct = std::sqrt(ss);
  c.nu_eff = c.u_c_pct > 0 ? montecarlo::WelchSatterthwaite(c.u_c_pct, finite) : std::numeric_limits<double>::infinity();
  c.k = CoverageFactor(c.nu_eff);
  c.U_pct = c.k * c.u_c_pct;
  return c;
}

std::vector<Row> RowsAt(const PointInputs& in, int cycles, int mode) {
  std::vector<Row> rows;
  const double to_pct = in.slope_v_per_kappa != 0 ? 100.0 / (in.slope_v_per_kappa * in.kappa_bed) : 0.0;  // % of κ per V
  auto reading_row = [&](const char* key, const char* input, double u_v, double dof, const std::string& note) {
    Row r;
    r.key = key;
    r.input = input;
    r.u = u_v;
    r.u_unit = "V";
    r.c = to_pct;
    r.c_unit = "% of kappa per V";
    r.contribution_pct = std::fabs(r.c) * r.u;
    r.dof = dof;
    r.note = note;
    return r;
  };
  const double inf = std::numeric_limits<double>::infinity();
  if (in.on_grid)
    rows.push_back(reading_row("curve", "calibration curve (prediction band)", in.curve_u_v, in.curve_dof,
                               "the setting's fitted curve, 95 % prediction band / t(nu)"));
  else
    rows.push_back({"curve", "calibration curve (prediction band)", false, 0, "V", 0, "", 0, inf,
                    "off grid: the interpolated curve; its error is the interpolation row"});
  if (!in.on_grid) {
    Row r{"interp", "interpolation off grid (kriging estimate)", true, in.interp_pct, "% of kappa", 1.0, "1", in.interp_pct,
          in.interp_dof, "CurveInterpolator::ErrorEstimatePct (1 sd, leave-one-out calibrated)"};
    rows.push_back(r);
  } else {
    rows.push_back({"interp", "interpolation off grid (kriging estimate)", true, 0, "% of kappa", 1.0, "1", 0, inf,
                    "on grid: the setting's own curve"});
  }
  const double scale = cycles > 0 && in.cycles > 0 ? std::sqrt(double(in.cycles) / cycles) : 1.0;
  rows.push_back(reading_row("noise", "sensor noise (repeatability)", in.noise_u_v * scale, in.noise_dof,
                             cycles == in.cycles ? "sd of readings differing only in their noise seed"
                                                 : "measured at " + std::to_string(in.cycles) + " cycles, scaled by sqrt(cycles)"));
  if (in.have_averaging) {
    const double rel = in.averaging.RelativeScatter(std::max(cycles, 1));
    const double dof = std::max(1.0, double(in.averaging.pilot_records) * (in.averaging.pilot_cycles - 1));
    rows.push_back(reading_row("bed", "bed cycle-to-cycle fluctuation", rel * in.seed_signal_v, dof,
                               "averaging study" +
                                   (in.on_grid ? std::string()
                                               : " (nearest calibrated setting " + Num(in.averaging.f_hz) + " Hz / " +
                                                     Num(in.averaging.amp_mm) + " mm)") +
                                   ": " + Num(rel * 100) + " % of the seed signal at " + std::to_string(cycles) + " cycles"));
  } else {
    rows.push_back({"bed", "bed cycle-to-cycle fluctuation", false, 0, "V", 0, "", 0, inf,
                    "not evaluated (no averaging study row for this setting)"});
  }
  {
    Row r{"tolerance", "part tolerances", in.tolerance_evaluated[mode], in.tolerance_pct[mode], "% of kappa", 1.0, "1",
          in.tolerance_pct[mode], in.tolerance_dof[mode], in.tolerance_note[mode]};
    r.input = mode == 0 ? "part tolerances (after factory calibration)" : "part tolerances (nominal tables)";
    if (!r.evaluated) r.contribution_pct = 0;
    rows.push_back(r);
  }
  if (in.supply_evaluated) {
    Row r;
    r.key = "supply";
    r.input = "supply (VDD tolerance)";
    r.u = in.supply_u_v[mode];
    r.u_unit = "V";
    r.c = in.supply_c_v_per_v * to_pct;
    r.c_unit = "% of kappa per V";
    r.contribution_pct = std::fabs(r.c) * r.u;
    r.dof = inf;
    r.note = in.supply_note;
    rows.push_back(r);
  } else {
    rows.push_back({"supply", "supply (VDD tolerance)", false, 0, "V", 0, "", 0, inf, in.supply_note});
  }
  if (in.temperature_evaluated) {
    Row r;
    r.key = "temperature";
    r.input = "temperature (operating range)";
    r.u = in.temperature_u_k;
    r.u_unit = "K";
    r.c = in.temperature_c_v_per_k * to_pct;
    r.c_unit = "% of kappa per K";
    r.contribution_pct = std::fabs(r.c) * r.u;
    r.dof = inf;
    r.note = in.temperature_note;
    rows.push_back(r);
  } else {
    rows.push_back({"temperature", "temperature (operating range)", false, 0, "K", 0, "", 0, inf, in.temperature_note});
  }
  if (in.numerical_u_v > 0)
    rows.push_back(reading_row("numerical", "simulator numerical error", in.numerical_u_v, inf, in.numerical_note));
  else
    rows.push_back({"numerical", "simulator numerical error", false, 0, "V", 0, "", 0, inf,
                    "not evaluated (no budget.numerical_error_v)"});
  return rows;
}

ToleranceFigure ToleranceFromSummary(const std::string& text, const std::string& name, const std::string& mode,
                                     const std::string& source, const std::vector<std::string>& counted_elsewhere) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw calibration::TableError(name, 0, "", std::string("not JSON: ") + e.what());
  }
  auto number = [&](const nlohmann::json& o, const std::string& path) {
    const nlohmann::json* cur = &o;
    std::string at;
    std::istringstream s(path);
    for (std::string part; std::getline(s, part, '.');) {
      at += (at.empty() ? "" : ".") + part;
      if (!cur->is_object() || !cur->contains(part)) throw calibration::TableError(name, 0, at, "missing");
      cur = &(*cur)[part];
    }
    if (!cur->is_number() || !std::isfinite(cur->get<double>()) || cur->get<double>() < 0)
      throw calibration::TableError(name, 0, path, "expected a finite number >= 0");
    return cur->get<double>();
  };
  ToleranceFigure t;
  const std::string g = "gum." + mode;
  if (!j.is_object() || !j.contains("gum") || !j["gum"].is_object() || !j["gum"].contains(mode)) {
    t.note = "not evaluated (the Monte Carlo summary has no GUM figures for mode " + mode + ")";
    return t;
  }
  const double u_a = number(j, g + ".type_a.u_pct");
  // The GUM rows of inputs the budget counts in rows of its own.
  auto elsewhere = [&](const nlohmann::json& row) {
    if (!row.is_object() || !row.contains("input") || !row["input"].is_string()) return false;
    const std::string in = row["input"].get<std::string>();
    return std::find(counted_elsewhere.begin(), counted_elsewhere.end(), in) != counted_elsewhere.end();
  };
  const nlohmann::json rows = j["gum"][mode].contains("budget") ? j["gum"][mode]["budget"] : nlohmann::json::array();
  if (!rows.is_array()) throw calibration::TableError(name, 0, g + ".budget", "expected an array");
  double ss_elsewhere = 0;
  std::string names_elsewhere;
  for (const auto& row : rows)
    if (elsewhere(row)) {
      const double u = number(row, "u_y_pct");
      ss_elsewhere += u * u;
      names_elsewhere += (names_elsewhere.empty() ? "" : ", ") + row["input"].get<std::string>();
    }
  const std::string less_elsewhere =
      names_elsewhere.empty() ? "" : "; less the GUM rows of " + names_elsewhere + " (rows of their own here)";
  if (source == "gum") {
    double ss = 0;
    int n = 0;
    for (const auto& row : rows) {
      if (elsewhere(row)) continue;
      const double u = number(row, "u_y_pct");
      ss += u * u;
      ++n;
    }
    t.u_pct = std::sqrt(ss);
    t.dof = std::numeric_limits<double>::infinity();
    t.note = "GUM Type B rows of the Monte Carlo's GUM point (" + std::to_string(n) + " inputs, root sum of squares" +
             less_elsewhere + ")";
  } else {
    const double sd = number(j, g + ".mc_sd_pct");
    const double samples = number(j, "modes." + mode + ".evaluated");
    // Every Monte Carlo sample reads with its own noise seed: its sensor-noise
    // repeatability (the GUM's Type A row) is taken out, the noise row counts it.
    t.u_pct = std::sqrt(std::max(0.0, sd * sd - u_a * u_a - ss_elsewhere));
    t.dof = std::max(1.0, samples - 1);
    t.note = "Monte Carlo sd of the signed error at its GUM point (" + Num(sd) + " %, " + Num(samples) +
             " samples) less its noise repeatability (" + Num(u_a) + " %) in quadrature" + less_elsewhere;
  }
  t.evaluated = true;
  return t;
}

BudgetResult ComputeBudget(const BudgetPlan& plan, const BudgetOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string& dir = plan.calibration_dir;
  const calibration::CommittedCalibration cal = calibration::LoadCommittedCalibration(dir);
  const std::string readings_path = dir + "/readings.csv";
  const std::vector<calibration::Reading> readings =
      calibration::ParseReadingsCsv(calibration::ReadTableFile(readings_path), readings_path);
  std::vector<calibration::SettingAveraging> averaging;
  if (fs::is_regular_file(plan.averaging_csv))
    averaging = calibration::ParseAveragingCsv(calibration::ReadTableFile(plan.averaging_csv), plan.averaging_csv);
  ToleranceFigure tol[kModes];
  for (int m = 0; m < kModes; ++m) {
    if (plan.montecarlo_summary.empty()) {
      tol[m].note = "not evaluated (no budget.montecarlo summary)";
      continue;
    }
    tol[m] = ToleranceFromSummary(calibration::ReadTableFile(plan.montecarlo_summary), plan.montecarlo_summary,
                                  kModeNames[m], plan.tolerance_source,
                                  plan.supply.given ? std::vector<std::string>{plan.supply.element} : std::vector<std::string>{});
  }
  const std::vector<Setting> settings = plan.Settings(cal);

  // The nominal curve of each setting.
  struct Curve {
    calibration::PolyFit fit;
    bool on_grid = true;
    const calibration::CurveInterpolator* interp = nullptr;
  };
  std::vector<Curve> curves;
  for (const Setting& s : settings) {
    Curve c;
    const calibration::CommittedCalibration::Curve* committed = nullptr;
    for (const auto& cv : cal.curves)
      if (cv.seed_type == s.seed_type && Same(cv.f_hz, s.f_hz) && Same(cv.amp_mm, s.amp_mm)) committed = &cv;
    c.on_grid = committed != nullptr;
    if (c.on_grid) {
      int n = 0;
      for (const auto& r : readings)
        if (r.seed_type == s.seed_type && r.f_hz == s.f_hz && r.amp_mm == s.amp_mm && !r.offgrid && r.repeat < plan.fit_repeats) ++n;
      if (n < 4)
        throw calibration::TableError(readings_path, 0, "repeat",
                                      "setting seed type " + std::to_string(s.seed_type) + ", " + Num(s.f_hz) + " Hz, " +
                                          Num(s.amp_mm) + " mm has " + std::to_string(n) + " fitting readings (repeat < " +
                                          std::to_string(plan.fit_repeats) + "); at least 4 needed");
      c.fit = calibration::FitSetting(readings, s.seed_type, s.f_hz, s.amp_mm, plan.fit_repeats).chosen();
      // The refit must be the committed curve: the readings are the calibration's.
      bool same = c.fit.degree == committed->degree;
      for (std::size_t k = 0; same && k < committed->coef.size(); ++k)
        same = std::fabs(c.fit.coef[k] - committed->coef[k]) <= 1e-6 * std::fabs(committed->coef[k]) + 1e-9;
      if (!same)
        throw calibration::TableError(dir + "/calibration.csv", 0, "c0_v",
                                      "the curve of seed type " + std::to_string(s.seed_type) + ", " + Num(s.f_hz) + " Hz, " +
                                          Num(s.amp_mm) + " mm differs from the fit of " + readings_path +
                                          " (tables and readings of different calibrations?)");
    } else {
      for (const auto& [t, ip] : cal.interp)
        if (t == s.seed_type) c.interp = &ip;
      if (!c.interp)
        throw SceneError(plan.base.path, plan.base.LineOf("budget"), "budget.freqs_hz",
                         "setting " + Num(s.f_hz) + " Hz, " + Num(s.amp_mm) + " mm of seed type " + std::to_string(s.seed_type) +
                             " is off the calibration grid and " + dir + " has no interpolation.csv for it");
      const calibration::CurvePrediction pr = c.interp->Predict(s.f_hz, s.amp_mm);
      c.fit.degree = 2;
      c.fit.coef = {pr.coef[0], pr.coef[1], pr.coef[2]};
    }
    curves.push_back(c);
  }

  // Readings: per (setting, κ) noise repeats and the supply steps.
  struct Task {
    std::size_t setting;
    double kappa;
    std::vector<scene::Scene> scenes;  // noise repeats, then supply − / +
    std::vector<pipeline::PointResult> results;
  };
  const int n_noise = plan.noise_repeats;
  const bool supply = plan.supply.given;
  const double step = plan.supply.step_rel > 0 ? plan.supply.step_rel : plan.supply.tolerance_rel;
  const bool temperature = plan.temperature.given;
  const std::size_t first_temperature = std::size_t(n_noise) + (supply ? 2 : 0);
  std::vector<Task> tasks;
  for (std::size_t si = 0; si < settings.size(); ++si)
    for (double kappa : plan.kappas) {
      Task t{si, kappa, {}, {}};
      const Setting& s = settings[si];
      const std::uint64_t id = tasks.size();
      calibration::Reading r{s.seed_type, s.f_hz, s.amp_mm, kappa, 0, !curves[si].on_grid, Mix(plan.force_seed ^ (2 * id + 1)), 0};
      const int cycles = std::max(1, int(std::ceil(plan.averaging_time_s * s.f_hz - 1e-9)));
      for (int j = 0; j < n_noise; ++j) {
        r.noise_seed = Mix(plan.force_seed ^ (2 * id + 2) ^ (std::uint64_t(j) << 40));
        scene::Scene sc = calibration::ReadingScene(plan.base, r);
        sc.averaging = "fixed";
        sc.average_cycles = cycles;
        t.scenes.push_back(sc);
      }
      if (supply)
        for (int sign : {-1, 1}) {
          scene::Scene sc = t.scenes[0];
          sc.params[plan.supply.element] = plan.supply.nominal_v * (1 + sign * step);
          t.scenes.push_back(sc);
        }
      if (temperature)
        for (double tc : {plan.temperature.min_c, plan.temperature.max_c}) {
          scene::Scene sc = t.scenes[0];
          sc.temperature_c = tc;
          t.scenes.push_back(sc);
        }
      t.results.resize(t.scenes.size());
      tasks.push_back(std::move(t));
    }
  if (supply && !tasks.empty()) {
    pipeline::Pipeline::Options po;
    po.cache_dir = "";
    po.out_dir = "";
    pipeline::Pipeline probe(po);
    const std::set<std::string> names = probe.AlterableInstances(plan.base);
    if (!names.count(plan.supply.element))
      throw SceneError(plan.base.path, plan.base.LineOf("budget"), "budget.supply.element",
                       "\"" + plan.supply.element + "\" is not a voltage source of the bench " + plan.base.bench_netlist);
  }
  std::vector<std::pair<std::size_t, std::size_t>> work;  // (task, scene)
  for (std::size_t i = 0; i < tasks.size(); ++i)
    for (std::size_t j = 0; j < tasks[i].scenes.size(); ++j) work.emplace_back(i, j);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::exception_ptr failure;
  std::mutex mu;
  progress::Reporter progress(options.on_progress, "budget", double(work.size()), "readings");
  auto worker = [&] {
    try {
      pipeline::Pipeline::Options po;
      po.cache_dir = options.cache_dir;
      po.cache_max_mb = options.cache_max_mb;
      po.out_dir = "";
      po.on_warning = [](const std::string&) {};  // a doubtful reading is flagged in its PointResult
      pipeline::Pipeline pipe(po);
      for (std::size_t w; !stop && (w = next.fetch_add(1)) < work.size();) {
        auto [i, j] = work[w];
        pipeline::RunResult rr = pipe.Run(tasks[i].scenes[j]);
        tasks[i].results[j] = rr.points.at(0);
        progress.Advance();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
  };
  std::vector<std::thread> threads;
  for (int k = 0; k < std::max(1, options.jobs); ++k) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
  progress.Finish();

  BudgetResult res;
  res.readings = int(work.size());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<PointInputs> inputs;
  for (const Task& t : tasks) {
    const Setting& s = settings[t.setting];
    const Curve& c = curves[t.setting];
    PointInputs in;
    in.setting = s;
    in.on_grid = c.on_grid;
    in.kappa = t.kappa;
    const pipeline::PointResult& p0 = t.results[0];
    in.kappa_bed = p0.sma_bed_g_cm2 > 0 ? p0.sma_bed_g_cm2 : t.kappa;
    in.cycles = p0.average_cycles;
    in.slope_v_per_kappa = c.fit.Slope(in.kappa_bed);
    in.seed_signal_v = c.fit.Eval(in.kappa_bed) - c.fit.Eval(0.0);
    if (c.on_grid) {
      const double dof = double(c.fit.n - c.fit.degree - 1);
      in.curve_dof = dof;
      in.curve_u_v = c.fit.PredictionHalfWidth(in.kappa_bed, 0.95) / gsl_cdf_tdist_Pinv(0.975, dof);
    } else {
      in.interp_pct = c.interp->ErrorEstimatePct(s.f_hz, s.amp_mm, {in.kappa_bed});
      in.interp_dof = std::max(1.0, double(c.interp->nodes.size()) - 1);
    }
    std::vector<double> y;
    for (int j = 0; j < n_noise; ++j) y.push_back(t.results[std::size_t(j)].reading_v);
    const montecarlo::TypeA a = montecarlo::RepeatabilityFromOutputs(y);
    in.noise_u_v = a.u;
    in.noise_dof = a.dof;
    // The averaging study's row of the setting; off grid, of the nearest
    // calibrated setting of the seed type (distance in Γ and f, each over its span).
    double best = std::numeric_limits<double>::infinity();
    for (const auto& av : averaging) {
      if (av.seed_type != s.seed_type) continue;
      const double dg = (calibration::PeakAcceleration(av.f_hz, av.amp_mm) - calibration::PeakAcceleration(s.f_hz, s.amp_mm)) /
                        std::max(1e-9, calibration::PeakAcceleration(cal.f_max, cal.a_max) - calibration::PeakAcceleration(cal.f_min, cal.a_min));
      const double df = (av.f_hz - s.f_hz) / std::max(1e-9, cal.f_max - cal.f_min);
      const double d = std::hypot(dg, df);
      if (d < best) {
        best = d;
        in.have_averaging = c.on_grid ? d < 1e-9 : true;
        in.averaging = av;
      }
    }
    if (supply) {
      const double lo = t.results[std::size_t(n_noise)].reading_v, hi = t.results[std::size_t(n_noise) + 1].reading_v;
      in.supply_c_v_per_v = (hi - lo) / (2 * step * plan.supply.nominal_v);
      const double div = plan.supply.dist == "uniform" ? std::sqrt(3.0) : 2.0;
      in.supply_u_v[0] = plan.supply.factory_tolerance_rel * plan.supply.nominal_v / div;
      in.supply_u_v[1] = plan.supply.tolerance_rel * plan.supply.nominal_v / div;
      in.supply_evaluated = true;
      in.supply_note = "element " + plan.supply.element + " " + Num(plan.supply.nominal_v) + " V; +-" +
                       Num(plan.supply.tolerance_rel * 100) + " % nominal tables, +-" +
                       Num(plan.supply.factory_tolerance_rel * 100) + " % after factory calibration (" + plan.supply.dist +
                       "); sensitivity by +-" + Num(step * 100) + " % steps; " + plan.supply.source;
    } else {
      in.supply_note = "not evaluated (no [budget.supply])";
    }
    for (int m = 0; m < kModes; ++m) {
      in.tolerance_pct[m] = tol[m].u_pct;
      in.tolerance_dof[m] = tol[m].evaluated ? tol[m].dof : inf;
      in.tolerance_evaluated[m] = tol[m].evaluated;
      in.tolerance_note[m] = tol[m].note;
    }
    in.numerical_u_v = plan.numerical_error_v / std::sqrt(3.0);
    in.numerical_note = "+-" + Num(plan.numerical_error_v * 1e6) + " uV (rectangular): " + plan.numerical_source;
    if (temperature) {
      const double lo = t.results[first_temperature].reading_v, hi = t.results[first_temperature + 1].reading_v;
      const double a = plan.temperature.min_c - plan.base.temperature_c, b = plan.temperature.max_c - plan.base.temperature_c;
      in.temperature_evaluated = true;
      in.temperature_c_v_per_k = (hi - lo) / (plan.temperature.max_c - plan.temperature.min_c);
      in.temperature_u_k = std::sqrt((a * a + a * b + b * b) / 3.0);
      in.temperature_note = "readings at " + Num(plan.temperature.min_c) + " and " + Num(plan.temperature.max_c) +
                            " C (circuit.temperature_c: the parts' temperature models in the netlists), uniform over "
                            "the range, RMS deviation from the calibration's " + Num(plan.base.temperature_c) + " C" +
                            (plan.temperature.source.empty() ? std::string() : "; " + plan.temperature.source);
    } else {
      in.temperature_note = "not evaluated (no [budget.temperature] range)";
    }
    inputs.push_back(in);
  }

  for (const std::string& mode : plan.modes) {
    const int m = ModeIndex(mode);
    for (std::size_t si = 0; si < settings.size(); ++si) {
      SettingBudget sb;
      sb.setting = settings[si];
      sb.on_grid = curves[si].on_grid;
      sb.mode = mode;
      sb.worst_U_pct = -1;
      std::vector<const PointInputs*> pts;
      for (const PointInputs& in : inputs)
        if (Same(in.setting.f_hz, sb.setting.f_hz) && Same(in.setting.amp_mm, sb.setting.amp_mm) &&
            in.setting.seed_type == sb.setting.seed_type)
          pts.push_back(&in);
      for (const PointInputs* in : pts) {
        PointBudget pb;
        pb.inputs = *in;
        pb.mode = mode;
        pb.rows = RowsAt(*in, in->cycles, m);
        pb.combined = Combine(pb.rows);
        sb.cycles = in->cycles;
        if (pb.combined.U_pct > sb.worst_U_pct) {
          sb.worst_U_pct = pb.combined.U_pct;
          sb.worst_kappa = in->kappa;
          sb.dominant = pb.combined.dominant;
        }
        sb.points.push_back(std::move(pb));
      }
      // The averaging time meeting the spec at every κ: the noise and bed
      // rows change with the cycles averaged; the others do not.
      auto worst_at = [&](int n) {
        double w = 0;
        for (const PointInputs* in : pts) w = std::max(w, Combine(RowsAt(*in, n, m)).U_pct);
        return w;
      };
      sb.floor_U_pct = worst_at(kMaxSearchCycles);
      sb.cycles_for_spec = 0;
      sb.time_for_spec_s = std::numeric_limits<double>::quiet_NaN();
      if (sb.floor_U_pct <= plan.spec_pct)
        for (int n = 1; n <= kMaxSearchCycles; ++n)
          if (worst_at(n) <= plan.spec_pct) {
            sb.cycles_for_spec = n;
            sb.time_for_spec_s = n / sb.setting.f_hz;
            break;
          }
      res.worst_U_pct[m] = std::max(res.worst_U_pct[m], sb.worst_U_pct);
      res.settings.push_back(std::move(sb));
    }
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace seedsim::budget
