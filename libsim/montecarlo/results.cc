#include "montecarlo/results.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>
#include <optional>
#include <sstream>

#include "montecarlo/gum_repeatability.h"
#include "montecarlo/input_names.h"
#include "montecarlo/order_stats.h"
#include "montecarlo/result_plots.h"
#include "montecarlo/result_stats.h"
#include "montecarlo/sensitivity.h"
#include "montecarlo/store.h"
#include "montecarlo/surrogate.h"
#include "montecarlo/surrogate_method.h"
#include "montecarlo/worst_case.h"
#include "pipeline/pipeline.h"
#include "seedsim/version.h"
#include "spice/ngspice_version.h"

namespace seedsim::montecarlo {

namespace fs = std::filesystem;


namespace {

std::string G(double v, const char* fmt = "%.17g") {
  if (std::isnan(v)) return "nan";
  char b[48];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

std::string Unit(const Tolerance& t) {
  const std::string& g = t.target;
  if (g.rfind("sensors.", 0) == 0) return "";  // scene key names carry their unit
  if (g == "vibration.freq_hz") return t.relative ? "_ratio" : "_offset";
  if (g == "vibration.amp_mm") return t.relative ? "_ratio" : "_offset";
  if (g == "opamp.gbw") return "_hz";
  if (g == "diode.is") return "_a";
  switch (g.empty() ? ' ' : g[0]) {
    case 'r': return "_ohm";
    case 'c': return "_f";
    case 'v': return "_v";
    case 'i': return "_a";
    case 'l': return "_h";
    default: return "";
  }
}

// One mode of a result: its statistics (result_stats.h) and its summary.json object.
struct ModeStats {
  std::string mode;
  YieldStats yield;
  ModeRanking ranking;
  std::optional<GumBudget> gum;  // when the GUM runs are complete
  nlohmann::json j;
};

}  // namespace


WilsonInterval Wilson(std::uint64_t passed, std::uint64_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double p = double(passed) / double(n), nn = double(n), z2 = z * z;
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn)) / (1 + z2 / nn);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * double(v.size() - 1);
  const std::size_t i = std::size_t(std::floor(pos));
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (pos - double(i)) * (v[i + 1] - v[i]);
}

std::string SamplesCsvHeader(const MonteCarloPlan& plan) {
  std::string h = "sample,status,reason";
  for (const auto& t : plan.tolerances) h += "," + t.target + Unit(t);
  const auto vidx = ValidationPointIndices(plan);
  for (std::size_t i = 0; i < plan.points.size(); ++i)
    h += ",p" + std::to_string(i) + (plan.points[i].factory_reference ? "_ref" : "") + "_reading_v";
  for (std::size_t v = 0; v < vidx.size(); ++v) h += ",p" + std::to_string(vidx[v]) + "_err_nominal_pct";
  for (std::size_t v = 0; v < vidx.size(); ++v) h += ",p" + std::to_string(vidx[v]) + "_err_factory_pct";
  h += ",worst_nominal_pct,worst_factory_pct,unsettled";
  return h;
}

std::string SamplesCsvRow(const MonteCarloPlan& plan, const SampleRecord& r) {
  std::string reason = r.reason;
  for (char& c : reason)
    if (c == ',' || c == '\n' || c == '"') c = ' ';
  std::string s = std::to_string(r.index) + "," + r.status + "," + reason;
  auto add = [&](const std::vector<double>& v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      s += ',';
      s += G(i < v.size() ? v[i] : NAN);
    }
  };
  const std::size_t nv = ValidationPointIndices(plan).size();
  add(r.values, plan.tolerances.size());
  add(r.readings_v, plan.points.size());
  add(r.err_nominal_pct, nv);
  add(r.err_factory_pct, nv);
  s += "," + G(r.worst_nominal_pct) + "," + G(r.worst_factory_pct) + "," + std::to_string(r.unsettled);
  return s;
}

std::vector<std::string> RunFolderEntries() {
  return {"results.sqlite", "results.sqlite-wal", "results.sqlite-shm", "results.sqlite-journal", "cache",
          "samples.csv",    "points.csv",         "summary.json",       "report.md",              "histogram.svg",
          "tornado_nominal.svg", "tornado_factory.svg", "yield_vs_spec.svg", "worst_case.csv", "yield_vs_spec.csv",  // worst_case.h
          // the per-folder lock (runner.cc) and merge's output built aside before its rename
          ".seedsim.lock", ".results.sqlite.partial", ".results.sqlite.partial-wal", ".results.sqlite.partial-shm",
          ".results.sqlite.partial-journal"};
}

// samples.csv (every sample, SI values) and points.csv (the validation and
// factory reference points) in dir.
void WriteSampleTables(const MonteCarloPlan& plan, const std::vector<SampleRecord>& mc, const std::string& dir) {
  std::string csv = SamplesCsvHeader(plan) + "\n";
  for (const auto& r : mc) csv += SamplesCsvRow(plan, r) + "\n";
  pipeline::WriteFileAtomically((fs::path(dir) / "samples.csv").string(), csv);
  std::string pts = "point,role,seed_type,f_hz,amp_mm,kappa_g_cm2,setting\n";
  for (std::size_t i = 0; i < plan.points.size(); ++i) {
    const auto& q = plan.points[i];
    pts += std::to_string(i) + "," + (q.factory_reference ? "factory_reference" : "validation") + "," +
           std::to_string(q.seed_type) + "," + G(q.f_hz, "%.6g") + "," + G(q.amp_mm, "%.6g") + "," +
           G(q.kappa, "%.6g") + "," + std::to_string(q.setting) + "\n";
  }
  pipeline::WriteFileAtomically((fs::path(dir) / "points.csv").string(), pts);
}

// Surrogate yield (surrogate.h): per mode, one response surface per
// validation point fitted to these direct samples, then 10^5 plain Monte
// Carlo draws on the surrogates (their own seed); the direct yield stays the
// reference.
// Sets st.j["surrogate"] and returns its report sentence ("" when there is none).
std::string SurrogateYieldSection(const MonteCarloPlan& plan, const ResultInfo& info,
                                  const std::vector<const SampleRecord*>& ok, std::size_t validation_points, ModeStats& st) {
  const std::size_t p = plan.tolerances.size();
  const std::uint64_t draws = 100000;
  if (ok.size() < 2 * p + 2) {
    st.j["surrogate"] = {{"available", false}, {"why", "fewer direct samples than 2 x inputs + 2"}};
    return "";
  }
  std::vector<Surrogate> sur;
  double q2_min = INFINITY, loo_max = 0;
  try {
    for (std::size_t v = 0; v < validation_points; ++v) {
      std::vector<std::vector<double>> x;
      std::vector<double> y;
      for (const SampleRecord* r : ok) {
        x.push_back(r->values);
        y.push_back(st.mode == "nominal" ? r->err_nominal_pct[v] : r->err_factory_pct[v]);
      }
      sur.push_back(FitSurrogate(x, y));
      q2_min = std::min(q2_min, sur.back().q2);
      loo_max = std::max(loo_max, sur.back().rms_loo);
    }
  } catch (const std::invalid_argument& e) {
    st.j["surrogate"] = {{"available", false}, {"why", e.what()}};
    return "";
  }
  MonteCarloPlan plain = plan;
  plain.sampling = Sampling::kPlain;
  const std::uint64_t sseed = SplitMix64(info.seed ^ NameId("surrogate draws"));
  const SurrogateYield sy = SurrogateYieldOf(sur, [&](std::uint64_t i) { return DrawSample(plain, sseed, i, draws); }, draws, plan.spec_pct);
  st.j["surrogate"] = {{"available", true},          {"design_samples", ok.size()},
                       {"draws", draws},             {"yield_pct", 100 * sy.yield},
                       {"yield_band_pct", {100 * sy.yield_sure, 100 * sy.yield_maybe}},
                       {"max_rms_loo_pct", loo_max}, {"min_q2", q2_min}};
  char line[400];
  std::snprintf(line, sizeof line,
                "Surrogate (quadratic response surface per validation point on the %zu direct samples, leave-one-out error "
                "up to %.3g %%, q2 >= %.3f): yield %.2f %% on %llu draws, %.2f-%.2f %% with the spec moved by -/+ 2 x that error.",
                ok.size(), loo_max, q2_min, 100 * sy.yield, static_cast<unsigned long long>(draws), 100 * sy.yield_sure,
                100 * sy.yield_maybe);
  return line;
}

// summary.json: the run, its modes (the first one also at the top level), the
// GUM budget and the versions; written to dir and returned.
nlohmann::json WriteSummary(const MonteCarloPlan& plan, const ResultInfo& info, std::size_t samples, std::uint64_t failed,
                  std::size_t validation_points, const std::vector<ModeStats>& modes, const nlohmann::json& gum_j,
                  const std::string& dir) {
  nlohmann::json summary;
  summary["seed"] = info.seed;
  summary["samples"] = samples;
  summary["samples_requested"] = info.samples;
  summary["failed"] = failed;
  summary["sampling"] = info.sampling;
  summary["spec_pct"] = plan.spec_pct;
  summary["error_definition"] = "worst |kappa_hat - kappa| / kappa x 100 over the validation points (% of reading)";
  summary["validation_points"] = validation_points;
  summary["readings_per_sample"] = plan.points.size();
  if (info.wall_s > 0) {
    summary["wall_s"] = info.wall_s;
  }
  nlohmann::json by_mode = nlohmann::json::object();
  for (const auto& st : modes) by_mode[st.mode] = st.j;
  if (!modes.empty()) {
    for (const char* k : {"yield_pct", "yield_ci95_pct", "error_p50_pct", "error_p95_pct", "error_p99_pct", "mode"})
      summary[k] = modes[0].j.contains(k) ? modes[0].j.at(k) : nlohmann::json();
  }
  summary["modes"] = by_mode;
  if (!gum_j.empty()) summary["gum"] = gum_j;
  summary["seedsim_version"] = kVersion;
  summary["git_commit"] = GitCommit();
  summary["ngspice_version"] = spice::NgspiceVersion();
  pipeline::WriteFileAtomically((fs::path(dir) / "summary.json").string(), summary.dump(2) + "\n");
  return summary;
}

// --- summary.json objects -------------------------------------------------------

namespace {

nlohmann::json NullIfNan(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }

nlohmann::json YieldJson(const MonteCarloPlan& plan, const ResultSet& rs, const YieldStats& st) {
  nlohmann::json j = {{"mode", st.mode},
                      {"samples", rs.mc->size()},
                      {"evaluated", st.worst.size()},
                      {"failed", rs.failed},
                      {"spec_pct", plan.spec_pct},
                      {"yield_pct", st.yield_pct},
                      {"yield_ci95_pct", {100 * st.ci.lo, 100 * st.ci.hi}},
                      {"error_mean_pct", st.mean},
                      {"error_sd_pct", st.sd},
                      {"error_p1_pct", st.p1},
                      {"error_p50_pct", st.p50},
                      {"error_p95_pct", st.p95},
                      {"error_p99_pct", st.p99},
                      {"error_max_pct", st.max}};
  // Order-statistic intervals of the tail quantiles, yield against spec (order_stats.h).
  j["error_p95_ci95_pct"] = {NullIfNan(st.p95_ci.lo), NullIfNan(st.p95_ci.hi)};
  j["error_p99_ci95_pct"] = {NullIfNan(st.p99_ci.lo), NullIfNan(st.p99_ci.hi)};
  nlohmann::json curve = nlohmann::json::array();
  for (const auto& [spec, y] : st.yield_vs_spec) curve.push_back({spec, 100 * y});
  j["yield_vs_spec_pct"] = curve;  // [worst error %, yield %] pairs
  return j;
}

// Input indices by share, largest first.
std::vector<std::size_t> ByShare(const std::vector<double>& share) {
  std::vector<std::size_t> order(share.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return share[a] > share[b]; });
  return order;
}

void AddRankingJson(const MonteCarloPlan& plan, const ModeRanking& mr, nlohmann::json& j) {
  nlohmann::json c = nlohmann::json::array();
  for (std::size_t k : ByShare(mr.share))
    c.push_back({{"input", plan.tolerances[k].target}, {"share_of_variance", mr.share[k]},
                 {"signed_share", mr.sign[k] * mr.share[k]}});
  nlohmann::json cs = nlohmann::json::array();
  for (std::size_t k = 0; k < mr.sets.size(); ++k) {
    nlohmann::json members = nlohmann::json::array();
    for (std::size_t m : mr.sets[k].members) members.push_back(plan.tolerances[m].target);
    cs.push_back({{"set", mr.sets[k].name}, {"members", members}, {"share_of_variance", mr.set_share[k]}});
  }
  j["contributions"] = c;
  j["contribution_sets"] = cs;
  j["contribution_method"] = mr.method;
  j["contribution_supported"] = mr.supported;
  j["contribution_share_sum"] = mr.share_sum;
  j["contribution_noise_floor_share"] = mr.noise_floor;
  j["regression_r2"] = mr.r2;
}

std::string GumVerdict(const GumBudget& b) { return b.agree ? "validated" : b.disagree ? "not validated" : "inconclusive"; }

nlohmann::json GumJson(const MonteCarloPlan& plan, const GumBudget& b) {
  nlohmann::json jm = {{"y_pct", b.y0},
                       {"u_c_pct", b.uc},
                       {"k", b.k95},
                       {"U95_pct", b.U},
                       {"mc_mean_pct", Mean(b.ymc)},
                       {"mc_sd_pct", Sd(b.ymc)},
                       {"mc_low_pct", b.ylo},
                       {"mc_high_pct", b.yhi},
                       {"delta_pct", b.delta},
                       {"d_low_pct", b.dlo},
                       {"d_high_pct", b.dhi},
                       {"validated", b.agree},
                       {"jcgm101", GumVerdict(b)},
                       {"mc_endpoint_sd_pct", b.s_end},
                       {"gum_runs_ok", b.runs_ok},
                       {"nu_eff", std::isfinite(b.nu_eff) ? nlohmann::json(b.nu_eff) : nlohmann::json("infinite")},
                       {"type_a",
                        {{"u_pct", b.type_a.u}, {"dof", b.type_a.dof}, {"repeats", b.rep_y.size()}, {"mean_pct", b.type_a.mean}}},
                       {"reading_floor_v", b.floor_v}};
  nlohmann::json rows = nlohmann::json::array();
  for (const GumRow& r : b.rows)
    rows.push_back({{"input", plan.tolerances[r.input].target}, {"u", r.u}, {"c", r.c}, {"u_y_pct", r.u_y},
                    {"below_numerical_floor", r.below_floor}});
  jm["budget"] = rows;
  jm["rows_below_floor"] = b.floored;
  return jm;
}

// --- report.md sections ------------------------------------------------------------

// What every section writer reads.
struct Report {
  const MonteCarloPlan& plan;
  const ResultInfo& info;
  const ResultSet& rs;
  const std::vector<ModeStats>& modes;
  const std::map<std::string, std::string>& surrogate_md;  // per mode (sorted by name): the sentence
};

std::string MdHead(const Report& r) {
  const MonteCarloPlan& plan = r.plan;
  std::ostringstream md;
  md << "# Monte Carlo tolerance analysis: " << plan.base.name << "\n\n"
     << "Scene `" << plan.base.path << "`, master seed " << r.info.seed << ", " << r.rs.mc->size() << " samples ("
     << r.info.sampling << "), " << r.rs.failed << " failed. Each sample is one built instrument read at " << r.rs.vidx.size()
     << " validation points (" << plan.points.size() << " readings with the factory reference loads).\n\n"
     << "Error figures are **% of reading**: (kappa_hat - kappa)/kappa x 100 at a point; an instrument's error is the worst "
        "|error| over its validation points. Spec: "
     << plan.spec_pct << " %. Mode *nominal*: read through the nominal calibration tables (`" << plan.tables_label
     << "`). Mode *factory*: each instrument's own calibration at its operating setting from the reference loads";
  for (double k : plan.factory_kappas) md << " " << k;
  md << " g/cm2.\n\n| mode | samples | yield at spec | 95 % interval (Wilson) | p50 | p95 | p99 | max |\n|---|---:|---:|---|---:|---:|---:|---:|\n";
  for (const auto& st : r.modes) {
    const YieldStats& y = st.yield;
    md << "| " << st.mode << " | " << y.evaluated << " | " << G(y.yield_pct, "%.1f") << " % | [" << G(100 * y.ci.lo, "%.1f")
       << ", " << G(100 * y.ci.hi, "%.1f") << "] % | " << G(y.p50, "%.3g") << " % | " << G(y.p95, "%.3g") << " % | "
       << G(y.p99, "%.3g") << " % | " << G(y.max, "%.3g") << " % |\n";
  }
  for (const auto& [mode, line] : r.surrogate_md) md << "\nMode " << mode << ": " << line << "\n";
  md << "\n![histogram of the worst-case error](histogram.svg)\n\n![yield against spec](yield_vs_spec.svg)\n\n";
  return md.str();
}

std::string MdRankingOfMode(const Report& r, const ModeStats& st) {
  const MonteCarloPlan& plan = r.plan;
  const ModeRanking& mr = st.ranking;
  std::ostringstream md;
  md << "### " << st.mode << " calibration\n\nMethod: " << mr.method;
  if (mr.supported) {
    md << ". R² of the linear model " << G(mr.r2, "%.3f") << ": the shares below add up to " << G(100 * mr.share_sum, "%.1f")
       << " % of the variance; the rest is not linear in the inputs (or is sensor noise). Noise floor: an input with no "
          "effect gets about "
       << G(100 * mr.noise_floor, "%.2g") << " % (1/(N - 1)) by chance; shares below a few times that cannot be told "
       << "from zero. Sign: + when the error grows with the input.\n\n![tornado " << st.mode << "](tornado_" << st.mode
       << ".svg)\n\n| rank | input | share of variance (signed) |\n|---:|---|---:|\n";
    int rank = 0;
    for (std::size_t k : ByShare(mr.share)) {
      if (++rank > 10) break;
      md << "| " << rank << " | " << plan.tolerances[k].target << " | " << G(mr.sign[k] * mr.share[k] * 100, "%+.1f") << " % |\n";
    }
    for (std::size_t k = 0; k < mr.sets.size(); ++k)
      md << "| set | " << mr.sets[k].name << " (" << mr.sets[k].members.size() << " inputs) | "
         << G(mr.set_share[k] * 100, "%.1f") << " % |\n";
  } else if (st.gum) {
    md << ". The ranking below is the GUM budget's instead (share of u_c², signed by the sensitivity coefficient, "
          "correlation terms not included).\n\n![tornado "
       << st.mode << "](tornado_" << st.mode << ".svg)\n\n| rank | input | GUM share of u_c² (signed) |\n|---:|---|---:|\n";
    const std::vector<double>& gs = st.gum->signed_share;
    std::vector<double> mag(gs.size());
    for (std::size_t i = 0; i < gs.size(); ++i) mag[i] = std::fabs(gs[i]);
    const std::vector<std::size_t> order = ByShare(mag);
    for (std::size_t k = 0; k < std::min<std::size_t>(10, order.size()); ++k)
      md << "| " << k + 1 << " | " << plan.tolerances[order[k]].target << " | " << G(gs[order[k]] * 100, "%+.1f") << " % |\n";
  } else {
    md << ". No ranking: run more samples (at least inputs + 10) or enable the GUM runs.\n";
  }
  md << "\n";
  return md.str();
}

std::string MdRanking(const Report& r) {
  std::string md = "## Contribution ranking\n\n";
  for (const auto& st : r.modes) md += MdRankingOfMode(r, st);
  return md;
}

std::string Distribution(const Tolerance& t) {
  const char* dn = t.instance.dist == Dist::kUniform ? "uniform" : t.instance.dist == Dist::kNormal ? "normal" : "truncated normal";
  return std::string(dn) + (t.lot.empty() ? "" : " + lot " + t.lot) + (t.group.empty() ? "" : " (group " + t.group + ")");
}

std::string MdGumTable(const MonteCarloPlan& plan, const GumBudget& b) {
  std::ostringstream md;
  md << "#### Mode " << b.mode << "\n\n"
     << "| input | estimate (SI) | type | distribution | u(x_i) (SI) | c_i (%/SI) | u_i(y) (%) | share of u_c² | MC share of variance |\n"
     << "|---|---:|---|---|---:|---:|---:|---:|---:|\n";
  if (!b.rep_y.empty())
    md << "| sensor-noise repeatability (" << b.rep_y.size() << " readings of the nominal instrument, own noise seeds) | "
       << G(b.type_a.mean, "%.4g") << " % | A | normal, nu = " << b.type_a.dof << " | " << G(b.type_a.u, "%.4g") << " % | 1 | "
       << G(b.type_a.u, "%.4g") << " | " << G(b.uc2 > 0 ? b.type_a.u * b.type_a.u / b.uc2 * 100 : 0, "%.1f") << " % | n/a |\n";
  for (const GumRow& row : b.rows) {
    const Tolerance& t = plan.tolerances[row.input];
    md << "| " << t.target << " | " << G(t.nominal, "%.6g") << " | B | " << Distribution(t) << " | " << G(row.u, "%.4g") << " | "
       << G(row.c, "%.4g") << " | " << G(row.u_y, "%.4g") << (row.below_floor ? " (below floor)" : "") << " | "
       << G(b.uc2 > 0 ? row.u_y * row.u_y / b.uc2 * 100 : 0, "%.1f") << " % | "
       << (b.mc_rank.supported ? G(b.mc_rank.share[row.input] * 100, "%.1f") + " %" : std::string("n/a")) << " |\n";
  }
  if (b.floored)
    md << "\n" << b.floored << " of " << b.rows.size() << " rows are **below the numerical floor**: their run pair moved no reading by more than "
       << G(std::sqrt(2.0) * b.floor_v * 1e6, "%.2g") << " uV (the reading's step-sequence jitter, " << G(b.floor_v * 1e6, "%.2g")
       << " uV sd): their c_i measure the simulator, not the part.\n";
  return md.str();
}

// The GUM interval beside the Monte Carlo one and the JCGM 101 verdict, one paragraph.
std::string MdGumVerdict(const GumBudget& b) {
  const std::string verdict =
      b.agree      ? "GUM validated"
      : b.disagree ? "GUM NOT validated: the linear budget disagrees with Monte Carlo beyond the tolerance"
                   : "inconclusive: the Monte Carlo run is too short to resolve the JCGM 101 tolerance (needs 2 s_end <= delta)";
  return "\ny = " + G(b.y0, "%.4g") + " %, u_c = " + G(b.uc, "%.3g") +
         " % (correlations from lots and groups included, Type A repeatability " + G(b.type_a.u, "%.3g") +
         " %), nu_eff = " + (std::isfinite(b.nu_eff) ? G(b.nu_eff, "%.3g") : std::string("infinite")) + ", k = " +
         G(b.k95, "%.3g") + ", U(95 %) = " + G(b.U, "%.3g") + " %: GUM interval [" + G(b.y0 - b.U, "%.4g") + ", " +
         G(b.y0 + b.U, "%.4g") + "] %. Monte Carlo (" + std::to_string(b.ymc.size()) + " samples): mean " +
         G(Mean(b.ymc), "%.4g") + " %, sd " + G(Sd(b.ymc), "%.3g") + " %, 95 % interval [" + G(b.ylo, "%.4g") + ", " +
         G(b.yhi, "%.4g") + "] %. JCGM 101 check with delta = " + G(b.delta, "%.2g") +
         " % (u_c to 2 significant digits): d_low = " + G(b.dlo, "%.3g") + " %, d_high = " + G(b.dhi, "%.3g") +
         " %; standard deviation of the Monte Carlo endpoints " + G(b.s_end, "%.3g") + " % -> **" + verdict + "**" +
         (b.runs_ok ? "" : " (some GUM runs failed)") + "\n\n";
}

std::string MdGum(const Report& r) {
  const MonteCarloPlan& plan = r.plan;
  std::string md = "## GUM budget (JCGM 100) beside Monte Carlo (JCGM 101)\n\n"
                   "Sensitivity coefficients by central differences: two instruments per input, at nominal -/+ its standard "
                   "uncertainty, every other input nominal (same force and noise seeds); then readings of the nominal instrument "
                   "with their own noise seeds, as every Monte Carlo sample has, for the Type A repeatability row.\n\n";
  if (r.rs.gum_complete) {
    const ValidationPoint& gp = plan.points[std::size_t(plan.gum_point)];
    md += "Output quantity: the signed error (kappa_hat - kappa)/kappa x 100 % at validation point p" +
          std::to_string(plan.gum_point) + " (seed type " + std::to_string(gp.seed_type) + ", f = " + G(gp.f_hz, "%.4g") +
          " Hz, A = " + G(gp.amp_mm, "%.4g") + " mm, kappa = " + G(gp.kappa, "%.4g") + " g/cm2).\n\n";
    for (const auto& st : r.modes)
      if (st.gum) md += MdGumTable(plan, *st.gum) + MdGumVerdict(*st.gum);
  } else if (plan.gum) {
    md += "The GUM sensitivity runs are not complete in this result (they run with shard 0).\n\n";
  }
  return md;
}

std::string MdCorners(const Report& r) {
  const MonteCarloPlan& plan = r.plan;
  std::ostringstream md;
  // The sampled extremes; the worst case over the tolerance box (lots as one
  // variable each, simulated) is the next section (worst_case.h).
  md << "## Worst sampled instruments\n";
  for (const auto& st : r.modes) {
    const std::vector<WorstInstrument> worst = WorstInstruments(r.rs, st.mode);
    md << "\nWorst " << worst.size() << " instruments, mode " << st.mode << " (capped at montecarlo.corners = " << plan.corners
       << "; inputs listed by their deviation in standard uncertainties):\n\n| sample | error | largest deviations |\n|---:|---:|---|\n";
    for (const WorstInstrument& w : worst) {
      md << "| " << w.index << " | " << G(w.error, "%.3g") << " % | ";
      for (std::size_t k = 0; k < std::min<std::size_t>(3, w.deviations.size()); ++k)
        md << (k ? ", " : "") << plan.tolerances[w.deviations[k].second].target << " " << G(w.deviations[k].first, "%+.2f") << " u";
      md << " |\n";
    }
  }
  return md.str();
}

std::string MdFiles(const Report&) {
  return "\nFiles: `samples.csv` (one row per sample: inputs, readings, per-point errors, status), `points.csv`, "
         "`summary.json`, `results.sqlite` (the durable store).\n";
}

// --- plots -------------------------------------------------------------------------

// The tornado of one mode: the regression's signed shares, or the GUM budget's
// when the samples are too few to regress; nothing when neither exists.
std::string ModeTornadoSvg(const MonteCarloPlan& plan, const ModeStats& st) {
  const bool from_gum = !st.ranking.supported && st.gum;
  TornadoChart t;
  t.title = "Contribution to the measurement error, " + st.mode + " calibration";
  for (std::size_t i = 0; i < plan.tolerances.size(); ++i)
    t.rows.push_back({InputLabel(plan.tolerances[i].target),
                      from_gum ? st.gum->signed_share[i] : st.ranking.sign[i] * st.ranking.share[i]});
  if (from_gum) {
    t.axis = "GUM: signed share of u_c² of the error at the GUM point (%)";
    t.notes = {"Too few samples to regress: the GUM budget's shares, signed by the sensitivity coefficient; they sum to "
               "100 % of u_c² over all inputs."};
  } else {
    t.axis = "signed share of the variance of the per-point errors (%)";
    t.noise_floor = std::isnan(st.ranking.noise_floor) ? 0.0 : st.ranking.noise_floor;
    t.notes = {"Relative weights of a regression on the standardized inputs; the shares add up to its R² = " +
                   G(st.ranking.r2 * 100, "%.1f") + " %.",
               "Dashed lines: the noise floor 1/(N - 1); an input with no effect gets about that much by chance."};
  }
  return TornadoSvg(t);
}

void WritePlots(const MonteCarloPlan& plan, const std::vector<ModeStats>& modes, const std::string& dir) {
  std::vector<YieldStats> y;
  for (const auto& st : modes) y.push_back(st.yield);
  pipeline::WriteFileAtomically((fs::path(dir) / "histogram.svg").string(), HistogramSvg(y, plan.spec_pct));
  pipeline::WriteFileAtomically((fs::path(dir) / "yield_vs_spec.svg").string(), YieldVsSpecSvg(y, plan.spec_pct));
  for (const auto& st : modes)
    pipeline::WriteFileAtomically((fs::path(dir) / ("tornado_" + st.mode + ".svg")).string(), ModeTornadoSvg(plan, st));
}

// The statistics of every mode, with their summary.json objects.
std::vector<ModeStats> ComputeModes(const MonteCarloPlan& plan, const ResultSet& rs) {
  std::vector<ModeStats> modes;
  for (const std::string& m : plan.modes) {
    ModeStats st;
    st.mode = m;
    st.yield = ComputeYield(rs, m);
    st.ranking = RankMode(rs, m);
    if (rs.gum_complete) st.gum = ComputeGum(rs, m);
    st.j = YieldJson(plan, rs, st.yield);
    modes.push_back(std::move(st));
  }
  return modes;
}

}  // namespace

nlohmann::json WriteResults(const MonteCarloPlan& plan, const ResultInfo& info, const std::vector<SampleRecord>& mc,
                            const std::vector<SampleRecord>& gum, const std::string& dir) {
  fs::create_directories(dir);
  WriteSampleTables(plan, mc, dir);
  const ResultSet rs = SplitRecords(plan, mc, gum);
  std::vector<ModeStats> modes = ComputeModes(plan, rs);
  std::map<std::string, std::string> surrogate_md;  // per mode: the report sentence
  for (auto& st : modes)
    if (std::string line = SurrogateYieldSection(plan, info, rs.ok, rs.vidx.size(), st); !line.empty()) surrogate_md[st.mode] = line;
  nlohmann::json gum_j = nlohmann::json::object();
  for (auto& st : modes) {
    AddRankingJson(plan, st.ranking, st.j);
    if (st.gum) gum_j[st.mode] = GumJson(plan, *st.gum);
  }
  nlohmann::json surrogate_j;  // --method surrogate (surrogate_report.cc)
  const std::string surrogate_method_md =
      info.surrogate ? SurrogateMethodSection(plan, *info.surrogate,
                                              info.surrogate_checks ? *info.surrogate_checks : std::vector<SampleRecord>{},
                                              gum_j, &surrogate_j)
                     : "";
  for (auto& st : modes)
    if (surrogate_j.contains(st.mode)) st.j["surrogate_method"] = surrogate_j[st.mode];
  const nlohmann::json summary = WriteSummary(plan, info, mc.size(), rs.failed, rs.vidx.size(), modes, gum_j, dir);
  WritePlots(plan, modes, dir);
  // report.md: its sections in order; a new section is one more line here.
  const Report r{plan, info, rs, modes, surrogate_md};
  const std::vector<std::string> sections = {
      MdHead(r),
      surrogate_method_md,  // surrogate_report.cc, empty in direct mode
      MdRanking(r),
      MdGum(r),
      MdCorners(r),
      "\n" + WorstCaseAndYieldSections(plan, info, mc, dir),  // worst_case.h
      MdFiles(r),
  };
  std::string md;
  for (const std::string& s : sections) md += s;
  pipeline::WriteFileAtomically((fs::path(dir) / "report.md").string(), md);
  return summary;
}

}  // namespace seedsim::montecarlo
