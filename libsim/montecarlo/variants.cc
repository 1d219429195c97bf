#include "montecarlo/variants.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "pipeline/pipeline.h"

namespace seedsim::montecarlo {

namespace fs = std::filesystem;

namespace {

double Num(const nlohmann::json& j, const char* k) {
  return j.contains(k) && j.at(k).is_number() ? j.at(k).get<double>() : NAN;
}

std::string Pct(double x, const char* fmt) {
  if (!std::isfinite(x)) return "—";
  char b[48];
  std::snprintf(b, sizeof b, fmt, x);
  return b;
}

// The `top` inputs with the largest share of the variance in mode `m`.
nlohmann::json Dominant(const nlohmann::json& mode, int top) {
  std::vector<std::pair<double, std::string>> c;
  // A run too small for the contribution analysis lists zeros: none are dominant.
  const bool supported = !mode.contains("contribution_supported") || mode.at("contribution_supported") == true;
  if (supported && mode.contains("contributions"))
    for (const auto& e : mode.at("contributions"))
      if (e.contains("share_of_variance") && e.at("share_of_variance").is_number())
        c.push_back({e.at("share_of_variance").get<double>(), e.at("input").get<std::string>()});
  std::stable_sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t i = 0; i < c.size() && int(i) < top; ++i) out.push_back({{"input", c[i].second}, {"share_of_variance", c[i].first}});
  return out;
}

// The `top` largest terms of a GUM budget (rows {input, u_y_pct}).
nlohmann::json DominantGum(const nlohmann::json& gum_mode, int top) {
  std::vector<std::pair<double, std::string>> c;
  if (gum_mode.contains("budget"))
    for (const auto& e : gum_mode.at("budget"))
      if (e.contains("u_y_pct") && e.at("u_y_pct").is_number())
        c.push_back({std::fabs(e.at("u_y_pct").get<double>()), e.at("input").get<std::string>()});
  std::stable_sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t i = 0; i < c.size() && int(i) < top; ++i) out.push_back({{"input", c[i].second}, {"u_y_pct", c[i].first}});
  return out;
}

}  // namespace

nlohmann::json WriteVariantComparison(const std::vector<VariantResult>& results, const std::string& dir, int top) {
  std::vector<std::string> modes;
  for (const auto& r : results)
    if (r.summary.contains("modes"))
      for (const auto& [m, _] : r.summary.at("modes").items())
        if (std::find(modes.begin(), modes.end(), m) == modes.end()) modes.push_back(m);
  nlohmann::json j = {{"modes", modes}, {"variants", nlohmann::json::array()}};
  double spec = NAN;
  for (const auto& r : results) {
    nlohmann::json v = {{"name", r.name}, {"bench", r.bench_netlist}, {"tables", r.tables_label},
                        {"skipped_tolerances", r.skipped}, {"samples", r.summary.value("samples", 0)},
                        {"failed", r.summary.value("failed", 0)}, {"modes", nlohmann::json::object()}};
    if (r.summary.contains("spec_pct")) spec = r.summary.at("spec_pct").get<double>();
    for (const auto& m : modes) {
      if (!r.summary.contains("modes") || !r.summary.at("modes").contains(m)) continue;
      const nlohmann::json& mj = r.summary.at("modes").at(m);
      nlohmann::json e = {{"dominant", Dominant(mj, top)}, {"dominant_from", "share_of_variance"}};
      if (mj.contains("contribution_method")) e["contribution_method"] = mj.at("contribution_method");
      if (e["dominant"].empty() && r.summary.contains("gum") && r.summary.at("gum").contains(m)) {
        // Too few samples for the shares: the GUM budget's largest terms u_i = |c_i| u(x_i).
        e["dominant"] = DominantGum(r.summary.at("gum").at(m), top);
        e["dominant_from"] = "gum_u_y_pct";
      }
      for (const char* k : {"yield_pct", "yield_ci95_pct", "error_p50_pct", "error_p95_pct", "error_max_pct", "evaluated"})
        if (mj.contains(k)) e[k] = mj.at(k);
      v["modes"][m] = e;
    }
    j["variants"].push_back(v);
  }
  j["spec_pct"] = spec;

  std::ostringstream md;
  md << "# Design variants side by side\n\n"
     << "Each variant is the same instrument and the same tolerances on another bench netlist; its own Monte Carlo "
        "run (report.md, summary.json) is in its folder. Yield: the share of instruments whose worst error over the "
        "validation points is within the specification ("
     << Pct(spec, "%.3g") << " %).\n\n";
  md << "| variant | bench | mode | samples | yield | 95 % interval | error p50 | error p95 | error max | dominant inputs (share of variance, or GUM term u_i when too few samples) |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : j["variants"])
    for (const auto& m : modes) {
      if (!v["modes"].contains(m)) continue;
      const auto& e = v["modes"][m];
      std::string ci = "—";
      if (e.contains("yield_ci95_pct") && e["yield_ci95_pct"].is_array() && e["yield_ci95_pct"].size() == 2) {
        auto at = [&](int i) { return e["yield_ci95_pct"][i].is_number() ? e["yield_ci95_pct"][i].get<double>() : NAN; };
        ci = "[" + Pct(at(0), "%.1f") + ", " + Pct(at(1), "%.1f") + "] %";
      }
      std::string dom;
      for (const auto& d : e["dominant"])
        dom += (dom.empty() ? "" : ", ") + d["input"].get<std::string>() + " (" +
               (d.contains("u_y_pct") ? "GUM u " + Pct(d["u_y_pct"].get<double>(), "%.2g")
                                      : Pct(100 * d["share_of_variance"].get<double>(), "%.0f")) +
               " %)";
      md << "| " << v["name"].get<std::string>() << " | `" << v["bench"].get<std::string>() << "` | " << m << " | "
         << e.value("evaluated", 0) << " | " << Pct(Num(e, "yield_pct"), "%.1f") << " % | " << ci << " | "
         << Pct(Num(e, "error_p50_pct"), "%.3g") << " % | " << Pct(Num(e, "error_p95_pct"), "%.3g") << " % | "
         << Pct(Num(e, "error_max_pct"), "%.3g") << " % | " << (dom.empty() ? "— (see its report.md)" : dom) << " |\n";
    }
  bool any_skipped = false;
  for (const auto& r : results) any_skipped = any_skipped || !r.skipped.empty();
  if (any_skipped) {
    md << "\nTolerances a variant's bench has no part for (left out of that variant's run):\n\n";
    for (const auto& r : results)
      if (!r.skipped.empty()) {
        md << "- " << r.name << ":";
        for (const auto& s : r.skipped) md << " `" << s << "`";
        md << "\n";
      }
  }
  fs::create_directories(dir);
  pipeline::WriteFileAtomically((fs::path(dir) / "variants.json").string(), j.dump(2) + "\n");
  pipeline::WriteFileAtomically((fs::path(dir) / "variants.md").string(), md.str());
  return j;
}

}  // namespace seedsim::montecarlo
