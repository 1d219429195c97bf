#include "budget/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pipeline/pipeline.h"
#include "plot/svg_chart.h"
#include "seedsim/version.h"

namespace seedsim::budget {

namespace {

namespace fs = std::filesystem;

std::string G(double v) {
  if (std::isnan(v)) return "";
  if (std::isinf(v)) return "inf";
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
std::string P(double v, int digits = 3) {  // for the report text
  if (std::isnan(v)) return "—";
  if (std::isinf(v)) return "∞";
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}
std::string Csv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// The stacking order and colours of the rows (bottom to top).
const std::vector<std::string> kKeys = {"tolerance", "supply", "curve", "interp", "noise", "bed", "numerical", "temperature"};
std::string KeyColour(const std::string& key) {
  const auto it = std::find(kKeys.begin(), kKeys.end(), key);
  return plot::Colour(int(it - kKeys.begin()));
}
std::string KeyLabel(const std::string& key) {
  static const std::map<std::string, std::string> m = {
      {"tolerance", "part tolerances"}, {"supply", "supply (VDD)"},     {"curve", "calibration curve"},
      {"interp", "interpolation"},      {"noise", "sensor noise"},      {"bed", "bed fluctuation"},
      {"numerical", "numerical error"}, {"temperature", "temperature"}};
  const auto it = m.find(key);
  return it == m.end() ? key : it->second;
}
std::string SettingName(const Setting& s) { return P(s.f_hz, 4) + " Hz / " + P(s.amp_mm, 4) + " mm"; }

void WriteText(const fs::path& p, const std::string& text) { pipeline::WriteFileAtomically(p.string(), text); }

std::string BudgetCsv(const BudgetPlan& plan, const BudgetResult& res) {
  std::ostringstream s;
  s << "mode,seed_type,freq_hz,amp_mm,on_grid,sma_g_cm2,sma_bed_g_cm2,average_cycles,averaging_time_s,key,input,evaluated,"
       "u,u_unit,sensitivity,sensitivity_unit,contribution_pct_of_kappa,dof,note\n";
  for (const SettingBudget& sb : res.settings)
    for (const PointBudget& pb : sb.points) {
      const PointInputs& in = pb.inputs;
      const std::string head = sb.mode + "," + std::to_string(sb.setting.seed_type) + "," + G(sb.setting.f_hz) + "," +
                               G(sb.setting.amp_mm) + "," + (sb.on_grid ? "1" : "0") + "," + G(in.kappa) + "," +
                               G(in.kappa_bed) + "," + std::to_string(in.cycles) + "," + G(in.cycles / sb.setting.f_hz) + ",";
      for (const Row& r : pb.rows)
        s << head << r.key << "," << Csv(r.input) << "," << (r.evaluated ? 1 : 0) << "," << G(r.u) << "," << Csv(r.u_unit)
          << "," << G(r.c) << "," << Csv(r.c_unit) << "," << G(r.contribution_pct) << "," << G(r.dof) << "," << Csv(r.note)
          << "\n";
      const Combined& c = pb.combined;
      s << head << "combined,combined standard uncertainty u_c,1," << G(c.u_c_pct) << ",% of kappa,,,"
        << G(c.u_c_pct) << "," << G(c.nu_eff) << ",\"Welch-Satterthwaite nu_eff; dominant: " << c.dominant << "\"\n";
      s << head << "expanded,expanded uncertainty U = k u_c,1," << G(c.U_pct) << ",% of kappa," << G(c.k)
        << ",coverage factor k," << G(c.U_pct) << "," << G(c.nu_eff) << ",\"k = t_95.45(nu_eff); spec "
        << G(plan.spec_pct) << " % " << (c.U_pct <= plan.spec_pct ? "met" : "not met") << "\"\n";
    }
  return s.str();
}

nlohmann::ordered_json Summary(const BudgetPlan& plan, const BudgetResult& res, const ReportOptions& o) {
  nlohmann::ordered_json j;
  j["scene"] = o.scene_label.empty() ? plan.base.path : o.scene_label;
  j["spec_pct"] = plan.spec_pct;
  j["averaging_time_s"] = plan.averaging_time_s;
  j["kappas_g_cm2"] = plan.kappas;
  j["coverage"] = "k = t_p(nu_eff), p = 95.45 % (k = 2 for large nu), nu_eff by Welch-Satterthwaite";
  j["inputs"] = {{"calibration", plan.calibration_label},
                 {"averaging_study", plan.averaging_csv},
                 {"montecarlo", plan.montecarlo_label},
                 {"tolerance_source", plan.tolerance_source},
                 {"supply", plan.supply.given ? nlohmann::ordered_json{{"element", plan.supply.element},
                                                                       {"nominal_v", plan.supply.nominal_v},
                                                                       {"tolerance_rel", plan.supply.tolerance_rel},
                                                                       {"factory_tolerance_rel", plan.supply.factory_tolerance_rel},
                                                                       {"dist", plan.supply.dist},
                                                                       {"source", plan.supply.source}}
                                              : nlohmann::ordered_json(nullptr)},
                 {"temperature", plan.temperature.given
                                     ? nlohmann::ordered_json{{"min_c", plan.temperature.min_c},
                                                              {"max_c", plan.temperature.max_c},
                                                              {"calibration_c", plan.base.temperature_c},
                                                              {"source", plan.temperature.source}}
                                     : nlohmann::ordered_json(nullptr)},
                 {"numerical_error_v", plan.numerical_error_v},
                 {"numerical_source", plan.numerical_source}};
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); };
  nlohmann::ordered_json modes = nlohmann::ordered_json::object();
  for (const std::string& mode : plan.modes) {
    nlohmann::ordered_json m;
    double worst = -1;
    nlohmann::ordered_json worst_setting, settings = nlohmann::ordered_json::array();
    int meeting = 0, total = 0;
    for (const SettingBudget& sb : res.settings) {
      if (sb.mode != mode) continue;
      nlohmann::ordered_json s = {{"seed_type", sb.setting.seed_type}, {"f_hz", sb.setting.f_hz},
                                  {"amp_mm", sb.setting.amp_mm},       {"on_grid", sb.on_grid},
                                  {"average_cycles", sb.cycles},       {"worst_U_pct", sb.worst_U_pct},
                                  {"worst_kappa_g_cm2", sb.worst_kappa}, {"dominant", sb.dominant},
                                  {"meets_spec", sb.worst_U_pct <= plan.spec_pct},
                                  {"time_for_spec_s", num(sb.time_for_spec_s)}, {"cycles_for_spec", sb.cycles_for_spec},
                                  {"floor_U_pct", sb.floor_U_pct}};
      nlohmann::ordered_json pts = nlohmann::ordered_json::array();
      for (const PointBudget& pb : sb.points) {
        nlohmann::ordered_json contrib = nlohmann::ordered_json::object();
        for (const Row& r : pb.rows)
          if (r.evaluated) contrib[r.key] = r.contribution_pct;
        pts.push_back({{"kappa_g_cm2", pb.inputs.kappa}, {"u_c_pct", pb.combined.u_c_pct}, {"nu_eff", num(pb.combined.nu_eff)},
                       {"k", pb.combined.k}, {"U_pct", pb.combined.U_pct}, {"dominant", pb.combined.dominant},
                       {"contributions_pct", contrib}});
      }
      s["points"] = pts;
      ++total;
      meeting += sb.worst_U_pct <= plan.spec_pct;
      if (sb.worst_U_pct > worst) {
        worst = sb.worst_U_pct;
        worst_setting = {{"seed_type", sb.setting.seed_type}, {"f_hz", sb.setting.f_hz}, {"amp_mm", sb.setting.amp_mm},
                         {"kappa_g_cm2", sb.worst_kappa}, {"dominant", sb.dominant}};
      }
      settings.push_back(s);
    }
    m["worst_U_pct"] = worst;
    m["worst_setting"] = worst_setting;
    m["settings_meeting_spec"] = meeting;
    m["settings"] = total;
    m["per_setting"] = settings;
    modes[mode] = m;
  }
  j["modes"] = modes;
  j["readings"] = res.readings;
  j["wall_s"] = res.wall_s;
  j["seedsim_version"] = seedsim::kVersion;
  j["git_commit"] = seedsim::GitCommit();
  return j;
}

// One panel per setting: the expanded uncertainty per κ as a stack of the
// rows' shares of u_c² (segment i = U · c_i² / u_c²).
std::string ContributionChart(const BudgetPlan& plan, const std::vector<const SettingBudget*>& sbs, int type,
                              const std::string& mode) {
  std::vector<plot::Chart> charts;
  charts.reserve(sbs.size());
  double gap = 1.0;
  for (std::size_t i = 1; i < plan.kappas.size(); ++i) gap = std::min(gap, std::fabs(plan.kappas[i] - plan.kappas[i - 1]));
  if (plan.kappas.size() < 2) gap = 0.4;
  double y_max = 0;
  for (const SettingBudget* sb : sbs) y_max = std::max(y_max, sb->worst_U_pct);
  const bool spec_on_scale = y_max > plan.spec_pct * 0.4;
  if (spec_on_scale) y_max = std::max(y_max, plan.spec_pct);
  for (std::size_t n = 0; n < sbs.size(); ++n) {
    const SettingBudget& sb = *sbs[n];
    const bool last = false;  // the legend is its own chart (ContributionLegend): panels stay alike
    plot::Chart c({.title = SettingName(sb.setting) + (sb.on_grid ? "" : " (off grid)"),
                   .x_label = "κ (g/cm²)",
                   .y_label = "U (% of κ)",
                   .width_px = 250.0,
                   .height_px = 210,
                   .y_min = 0.0,
                   .y_max = y_max * 1.05,
                   .x_ticks = 3,
                   .y_ticks = 4,
                   .legend = last});
    std::set<std::string> labelled;
    for (const PointBudget& pb : sb.points) {
      double base = 0;
      const double uc2 = pb.combined.u_c_pct * pb.combined.u_c_pct;
      for (const std::string& key : kKeys)
        for (const Row& r : pb.rows)
          if (r.key == key && r.evaluated && uc2 > 0) {
            const double h = pb.combined.U_pct * r.contribution_pct * r.contribution_pct / uc2;
            const bool first = labelled.insert(key).second;
            c.Bars({.label = first ? KeyLabel(key) : "",
                    .at = {pb.inputs.kappa},
                    .value = {base + h},
                    .thickness = gap * 0.6,
                    .base = base,
                    .colour = KeyColour(key)});
            base += h;
          }
    }
    if (spec_on_scale) c.HLine(plan.spec_pct, "#d62728", "5,3");
    if (last) {
      c.LegendNote(spec_on_scale ? "dashed: spec " + P(plan.spec_pct) + " %" : "spec " + P(plan.spec_pct) + " %: off scale");
      c.LegendNote("segments: shares of u_c², scaled to U");
    }
    charts.push_back(std::move(c));
  }
  std::vector<const plot::Chart*> panels;
  for (const auto& c : charts) panels.push_back(&c);
  int columns = 0;
  {
    std::set<double> f;
    for (const SettingBudget* sb : sbs) f.insert(sb->setting.f_hz);
    columns = std::max(1, int(f.size()));
  }
  return plot::Grid(panels, columns,
                    "expanded uncertainty per κ and its contributions, seed #" + std::to_string(type) + ", " + mode +
                        " mode, " + P(plan.averaging_time_s) + " s average");
}

// The key of the contribution charts: one bar per row, coloured as there.
std::string ContributionLegend(const BudgetPlan& plan) {
  plot::Chart c({.title = "key of the contribution charts",
                 .x_label = "",
                 .y_label = "",
                 .width_px = 480,
                 .height_px = 250,
                 .x_min = -0.5,
                 .x_max = double(kKeys.size()) - 0.5,
                 .y_min = 0.0,
                 .y_max = 1.0,
                 .x_ticks = 1,
                 .y_ticks = 1});
  for (std::size_t i = 0; i < kKeys.size(); ++i)
    c.Bars({.label = KeyLabel(kKeys[i]), .at = {double(i)}, .value = {1.0}, .thickness = 0.7, .colour = KeyColour(kKeys[i])});
  c.LegendNote("segment = U · (c_i u_i)² / u_c²");
  c.LegendNote("red dashed line: spec " + P(plan.spec_pct) + " %");
  return c.Svg();
}

std::string ExpandedMap(const BudgetPlan& plan, const std::vector<const SettingBudget*>& sbs, int type,
                        const std::string& mode) {
  std::vector<double> f, a;
  for (const SettingBudget* sb : sbs) {
    if (std::find(f.begin(), f.end(), sb->setting.f_hz) == f.end()) f.push_back(sb->setting.f_hz);
    if (std::find(a.begin(), a.end(), sb->setting.amp_mm) == a.end()) a.push_back(sb->setting.amp_mm);
  }
  std::sort(f.begin(), f.end());
  std::sort(a.begin(), a.end());
  plot::Heatmap map({.title = "expanded uncertainty U (worst κ, % of κ), seed #" + std::to_string(type) + ", " + mode,
                     .x_label = "f (Hz)",
                     .y_label = "A (mm)",
                     .colour_label = "U (%)",
                     .v_min = 0.0,
                     .cell_format = "%.2f"},
                    f, a);
  for (const SettingBudget* sb : sbs) {
    const std::size_t i = std::size_t(std::find(f.begin(), f.end(), sb->setting.f_hz) - f.begin());
    const std::size_t j = std::size_t(std::find(a.begin(), a.end(), sb->setting.amp_mm) - a.begin());
    map.Set(i, j, sb->worst_U_pct);
  }
  (void)plan;
  return map.Svg();
}

std::string Report(const BudgetPlan& plan, const BudgetResult& res, const ReportOptions& o,
                   const std::vector<std::string>& figures) {
  std::ostringstream s;
  s << "# Uncertainty budget of the measured κ (JCGM 100)\n\n";
  s << "Scene `" << (o.scene_label.empty() ? plan.base.path : o.scene_label) << "`";
  if (!o.command.empty()) s << ", made by `" << o.command << "`";
  s << ". " << res.readings << " readings in " << P(res.wall_s, 3) << " s. Averaging time " << P(plan.averaging_time_s)
    << " s (cycles = ⌈T·f⌉, or the scene's skipping-bed rule where it asks more); κ = ";
  for (std::size_t i = 0; i < plan.kappas.size(); ++i) s << (i ? ", " : "") << P(plan.kappas[i]);
  s << " g/cm²; specification: expanded uncertainty U ≤ " << P(plan.spec_pct) << " % of κ.\n\n";
  s << "Every contribution is |c_i|·u(x_i) in % of κ; u_c is their root sum of squares; ν_eff by "
       "Welch–Satterthwaite; k = t_p(ν_eff) with p = 95.45 % (2.00 for large ν, JCGM 100 G.6.6); U = k·u_c. "
       "Modes: *factory* — the instrument calibrated at the factory (its part tolerances as left after that "
       "calibration); *nominal* — read through the nominal tables.\n\n";
  s << "## Expanded uncertainty per mode\n\n";
  s << "| mode | settings | meeting " << P(plan.spec_pct) << " % | worst U | at | dominant there |\n|---|---:|---:|---:|---|---|\n";
  for (const std::string& mode : plan.modes) {
    const SettingBudget* worst = nullptr;
    int n = 0, ok = 0;
    for (const SettingBudget& sb : res.settings)
      if (sb.mode == mode) {
        ++n;
        ok += sb.worst_U_pct <= plan.spec_pct;
        if (!worst || sb.worst_U_pct > worst->worst_U_pct) worst = &sb;
      }
    if (!worst) continue;
    s << "| " << mode << " | " << n << " | " << ok << " | " << P(worst->worst_U_pct) << " % | seed #"
      << worst->setting.seed_type << ", " << SettingName(worst->setting) << ", κ " << P(worst->worst_kappa) << " | "
      << KeyLabel(worst->dominant) << " |\n";
  }
  s << "\n## Inputs and their sources\n\n| input | source |\n|---|---|\n";
  if (!res.settings.empty() && !res.settings[0].points.empty()) {
    for (const Row& r : res.settings[0].points[0].rows) s << "| " << r.input << " | " << r.note << " |\n";
  }
  s << "\nThe calibration curve row is the setting's 95 % prediction band divided by t(ν): it holds the calibration "
       "readings' own scatter (noise and bed at the calibration's averaging), so with the noise and bed rows it counts "
       "some scatter twice (a conservative budget). The part-tolerance figure is the Monte Carlo's at its one GUM "
       "point, applied in % of κ at every setting. The averaging time for the spec scales the noise row as 1/√cycles "
       "from the measured one and takes the bed row from the averaging study at each cycle count. Rows in volts "
       "(supply, offsets) are absolute, so their share grows as 1/κ: the part-tolerance figure, taken at the Monte "
       "Carlo's κ, understates that at smaller κ. The temperature row simulates the parts' temperature behaviour the "
       "netlists and models carry (resistor TC1, the diode); the sensors' own sensitivity drift is not modelled.\n\n";
  for (const std::string& mode : plan.modes) {
    s << "## Mode " << mode << "\n\n";
    s << "| seed | f (Hz) | A (mm) | grid | cycles | worst U (% of κ) | at κ | dominant | averaging time for "
      << P(plan.spec_pct) << " % (s) |\n|---:|---:|---:|---|---:|---:|---:|---|---:|\n";
    const SettingBudget* worst = nullptr;
    for (const SettingBudget& sb : res.settings) {
      if (sb.mode != mode) continue;
      if (!worst || sb.worst_U_pct > worst->worst_U_pct) worst = &sb;
      s << "| " << sb.setting.seed_type << " | " << P(sb.setting.f_hz, 4) << " | " << P(sb.setting.amp_mm, 4) << " | "
        << (sb.on_grid ? "on" : "off") << " | " << sb.cycles << " | " << P(sb.worst_U_pct) << " | " << P(sb.worst_kappa)
        << " | " << KeyLabel(sb.dominant) << " | "
        << (std::isnan(sb.time_for_spec_s) ? "not reachable (U ≥ " + P(sb.floor_U_pct) + " % at 4096 cycles)"
                                           : P(sb.time_for_spec_s, 3))
        << " |\n";
    }
    if (worst) {
      for (const PointBudget& pb : worst->points) {
        if (pb.inputs.kappa != worst->worst_kappa) continue;
        s << "\nFull budget at the worst point (seed #" << worst->setting.seed_type << ", " << SettingName(worst->setting)
          << ", κ " << P(pb.inputs.kappa) << " g/cm², " << pb.inputs.cycles << " cycles):\n\n";
        s << "| input | u(x_i) | unit | c_i | unit | contribution (% of κ) | ν_i |\n|---|---:|---|---:|---|---:|---:|\n";
        for (const Row& r : pb.rows) {
          if (!r.evaluated) {
            s << "| " << r.input << " | " << r.note << " | | | | — | |\n";
            continue;
          }
          s << "| " << r.input << " | " << P(r.u) << " | " << r.u_unit << " | " << P(r.c) << " | " << r.c_unit << " | "
            << P(r.contribution_pct) << " | " << P(r.dof) << " |\n";
        }
        s << "| **combined u_c** | | | | | **" << P(pb.combined.u_c_pct) << "** | ν_eff " << P(pb.combined.nu_eff) << " |\n";
        s << "| **expanded U** (k = " << P(pb.combined.k) << ") | | | | | **" << P(pb.combined.U_pct) << "** | |\n";
      }
    }
    s << "\n![key of the contribution charts](contrib_key.svg)\n\n";
    for (const std::string& f : figures)
      if (f.find("_" + mode + ".svg") != std::string::npos) s << "![" << f << "](" << f << ")\n\n";
  }
  s << "Files: `budget.csv` (every row of every point, units in the header and the unit columns), `summary.json` "
       "(per mode and setting: worst U, dominant term, averaging time for the spec), the charts above.\n";
  return s.str();
}

}  // namespace

void WriteBudgetOutputs(const BudgetPlan& plan, const BudgetResult& res, const std::string& dir, const ReportOptions& o) {
  const fs::path d(dir);
  WriteText(d / "budget.csv", BudgetCsv(plan, res));
  std::vector<std::string> figures;
  WriteText(d / "contrib_key.svg", ContributionLegend(plan));
  for (const std::string& mode : plan.modes)
    for (int type : {1, 2}) {
      std::vector<const SettingBudget*> sbs;
      for (const SettingBudget& sb : res.settings)
        if (sb.mode == mode && sb.setting.seed_type == type) sbs.push_back(&sb);
      if (sbs.empty()) continue;
      std::stable_sort(sbs.begin(), sbs.end(), [](const SettingBudget* x, const SettingBudget* y) {
        return x->setting.amp_mm != y->setting.amp_mm ? x->setting.amp_mm < y->setting.amp_mm : x->setting.f_hz < y->setting.f_hz;
      });
      const std::string suffix = "_seed" + std::to_string(type) + "_" + mode + ".svg";
      WriteText(d / ("contrib" + suffix), ContributionChart(plan, sbs, type, mode));
      figures.push_back("contrib" + suffix);
      WriteText(d / ("expanded" + suffix), ExpandedMap(plan, sbs, type, mode));
      figures.push_back("expanded" + suffix);
    }
  WriteText(d / "summary.json", Summary(plan, res, o).dump(2) + "\n");
  WriteText(d / "report.md", Report(plan, res, o, figures));
}

}  // namespace seedsim::budget
