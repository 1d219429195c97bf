#include "montecarlo/results.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>

#include "montecarlo/gum_repeatability.h"
#include "montecarlo/order_stats.h"
#include "montecarlo/sensitivity.h"
#include "montecarlo/store.h"
#include "montecarlo/surrogate.h"
#include "montecarlo/surrogate_method.h"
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

double Mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}
double Sd(const std::vector<double>& v) {
  if (v.size() < 2) return NAN;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

// Share of variance of y per input column (montecarlo/sensitivity.h), with
// the plan's lots and correlation groups as sets of their own.
std::vector<InputSet> PlanSets(const MonteCarloPlan& plan) {
  std::vector<InputSet> sets;
  for (const auto& [name, dev] : plan.lots) {
    InputSet s{"lot " + name, {}};
    for (std::size_t i = 0; i < plan.tolerances.size(); ++i)
      if (plan.tolerances[i].lot == name) s.members.push_back(i);
    if (!s.members.empty()) sets.push_back(s);
  }
  for (const auto& [name, rho] : plan.groups) {
    InputSet s{"group " + name, {}};
    for (std::size_t i = 0; i < plan.tolerances.size(); ++i)
      if (plan.tolerances[i].group == name) s.members.push_back(i);
    if (!s.members.empty()) sets.push_back(s);
  }
  return sets;
}

std::string Esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&') o += "&amp;";
    else if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else o += c;
  }
  return o;
}

std::string HistogramSvg(const std::vector<double>& a, const std::vector<double>& b, const std::string& la,
                         const std::string& lb, double spec) {
  const double W = 640, H = 360, L = 60, R = 20, T = 30, B = 50;
  double hi = spec * 1.2;
  for (double v : a) hi = std::max(hi, v);
  for (double v : b) hi = std::max(hi, v);
  hi *= 1.05;
  // About 30 bins of a round width (1, 2 or 5 × 10^n %), named on the y axis.
  double bin = std::pow(10.0, std::floor(std::log10(hi / 30)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * bin >= hi / 30 * (1 - 1e-9)) {
      bin *= m;
      break;
    }
  const int bins = std::max(1, int(std::ceil(hi / bin - 1e-9)));
  hi = bin * bins;
  auto count = [&](const std::vector<double>& v) {
    std::vector<int> c(std::size_t(bins), 0);
    for (double x : v) c[std::size_t(std::clamp(int(x / bin), 0, bins - 1))]++;
    return c;
  };
  const auto ca = count(a), cb = count(b);
  int cmax = 1;
  for (int i = 0; i < bins; ++i) cmax = std::max({cmax, ca[std::size_t(i)], cb[std::size_t(i)]});
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << W / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">Worst-case error per instrument (% of reading)</text>\n";
  const double pw = W - L - R, ph = H - T - B;
  auto X = [&](double v) { return L + v / hi * pw; };
  auto Y = [&](double c) { return T + ph - c / cmax * ph; };
  const double bw = pw / bins;
  for (int i = 0; i < bins; ++i) {
    if (ca[std::size_t(i)])
      s << "<rect x=\"" << L + i * bw << "\" y=\"" << Y(ca[std::size_t(i)]) << "\" width=\"" << bw * 0.48 << "\" height=\""
        << T + ph - Y(ca[std::size_t(i)]) << "\" fill=\"#3b6fb6\"/>\n";
    if (cb[std::size_t(i)])
      s << "<rect x=\"" << L + i * bw + bw * 0.5 << "\" y=\"" << Y(cb[std::size_t(i)]) << "\" width=\"" << bw * 0.48
        << "\" height=\"" << T + ph - Y(cb[std::size_t(i)]) << "\" fill=\"#e08a2c\"/>\n";
  }
  s << "<line x1=\"" << L << "\" y1=\"" << T + ph << "\" x2=\"" << L + pw << "\" y2=\"" << T + ph << "\" stroke=\"black\"/>\n"
    << "<line x1=\"" << L << "\" y1=\"" << T << "\" x2=\"" << L << "\" y2=\"" << T + ph << "\" stroke=\"black\"/>\n";
  // Axis ticks: a 1-2-5 step on x, whole instrument counts on y.
  auto nice = [](double range) {
    const double raw = range / 5, mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 5.0, 10.0})
      if (m * mag >= raw) return m * mag;
    return 10 * mag;
  };
  const double xs = nice(hi);
  for (double v = 0; v <= hi + 1e-12; v += xs)
    s << "<line x1=\"" << X(v) << "\" y1=\"" << T + ph << "\" x2=\"" << X(v) << "\" y2=\"" << T + ph + 4
      << "\" stroke=\"black\"/><text x=\"" << X(v) << "\" y=\"" << T + ph + 18 << "\" text-anchor=\"middle\">"
      << G(v, "%.3g") << "</text>\n";
  const int ys = std::max(1, int(nice(double(cmax))));
  for (int c = 0; c <= cmax; c += ys)
    s << "<line x1=\"" << L - 4 << "\" y1=\"" << Y(c) << "\" x2=\"" << L << "\" y2=\"" << Y(c)
      << "\" stroke=\"black\"/><text x=\"" << L - 6 << "\" y=\"" << Y(c) + 4 << "\" text-anchor=\"end\">" << c << "</text>\n";
  s << "<line x1=\"" << X(spec) << "\" y1=\"" << T << "\" x2=\"" << X(spec) << "\" y2=\"" << T + ph
    << "\" stroke=\"red\" stroke-dasharray=\"5,4\"/>\n"
    << "<text x=\"" << X(spec) + 4 << "\" y=\"" << T + 12 << "\" fill=\"red\" text-anchor=\"start\">spec " << G(spec, "%.3g") << " %</text>\n"
    << "<text x=\"" << L + pw / 2 << "\" y=\"" << H - 12 << "\" text-anchor=\"middle\">instrument's worst |κ̂ − κ| / κ over the validation points (%)</text>\n"
    << "<text x=\"16\" y=\"" << T + ph / 2 << "\" text-anchor=\"middle\" transform=\"rotate(-90 16 " << T + ph / 2 << ")\">instruments per "
    << G(bin, "%g") << " % bin</text>\n";
  double lx = L + pw - 190;
  if (!a.empty())
    s << "<rect x=\"" << lx << "\" y=\"" << T + 4 << "\" width=\"12\" height=\"12\" fill=\"#3b6fb6\"/><text x=\"" << lx + 16 << "\" y=\"" << T + 14 << "\">" << Esc(la) << "</text>\n";
  if (!b.empty())
    s << "<rect x=\"" << lx << "\" y=\"" << T + 22 << "\" width=\"12\" height=\"12\" fill=\"#e08a2c\"/><text x=\"" << lx + 16 << "\" y=\"" << T + 32 << "\">" << Esc(lb) << "</text>\n";
  s << "</svg>\n";
  return s.str();
}

// `floor`: the share below which a contribution cannot be told from zero,
// drawn as a dashed line and explained by `floor_note`; `axis`: what the share
// is, under the bars; `footnote`: how the shares add up.
std::string TornadoSvg(const std::vector<std::pair<std::string, double>>& rows, const std::string& title, double floor,
                       const std::string& axis, const std::string& floor_note, const std::string& footnote) {
  const std::size_t n = std::min<std::size_t>(rows.size(), 12);
  const double W = 720, L = 250, R = 70, T = 36, row = 22, H = T + row * double(n) + 74;
  double mx = 1e-12;
  for (std::size_t i = 0; i < n; ++i) mx = std::max(mx, rows[i].second);
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << W / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">" << Esc(title)
    << (rows.size() > n ? " (" + std::to_string(n) + " largest of " + std::to_string(rows.size()) + " inputs)" : std::string())
    << "</text>\n";
  const double pw = W - L - R;
  if (floor > 0 && floor <= mx) {  // under the bars and their labels
    const double fx = L + floor / mx * pw;
    s << "<line x1=\"" << fx << "\" y1=\"" << T << "\" x2=\"" << fx << "\" y2=\"" << T + row * double(n)
      << "\" stroke=\"#555\" stroke-dasharray=\"4,3\"/>\n";
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double y = T + row * double(i);
    const double w = rows[i].second / mx * pw;
    s << "<text x=\"" << L - 6 << "\" y=\"" << y + 15 << "\" text-anchor=\"end\">" << Esc(rows[i].first) << "</text>\n"
      << "<rect x=\"" << L << "\" y=\"" << y + 3 << "\" width=\"" << w << "\" height=\"" << row - 6 << "\" fill=\"#3b6fb6\"/>\n"
      << "<text x=\"" << L + w + 4 << "\" y=\"" << y + 15 << "\">" << G(rows[i].second * 100, "%.1f") << " %</text>\n";
  }
  s << "<line x1=\"" << L << "\" y1=\"" << T << "\" x2=\"" << L << "\" y2=\"" << T + row * double(n) << "\" stroke=\"black\"/>\n";
  s << "<text x=\"" << W / 2 << "\" y=\"" << H - 44 << "\" text-anchor=\"middle\">" << Esc(axis) << "</text>\n";
  if (floor > 0)
    s << "<text x=\"" << W / 2 << "\" y=\"" << H - 26 << "\" text-anchor=\"middle\" font-size=\"11\" fill=\"#555\">"
      << (floor <= mx ? "dashed line: " : "") << "shares below " << G(floor * 100, "%.2g") << " % " << Esc(floor_note)
      << "</text>\n";
  s << "<text x=\"" << W / 2 << "\" y=\"" << H - 10 << "\" text-anchor=\"middle\" font-size=\"11\" fill=\"#555\">"
    << Esc(footnote) << "</text>\n";
  s << "</svg>\n";
  return s.str();
}

// A number from a JSON value that may be null (NaN is stored as null).
double Num(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : NAN; }

struct ModeStats {
  std::string mode;
  std::uint64_t n_ok = 0, passed = 0, evaluated = 0;
  std::vector<double> worst;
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
          "tornado_nominal.svg", "tornado_factory.svg",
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

nlohmann::json WriteResults(const MonteCarloPlan& plan, const ResultInfo& info, const std::vector<SampleRecord>& mc,
                            const std::vector<SampleRecord>& gum, const std::string& dir) {
  fs::create_directories(dir);
  const auto vidx = ValidationPointIndices(plan);
  const std::size_t p = plan.tolerances.size();
  WriteSampleTables(plan, mc, dir);
  std::uint64_t failed = 0;
  std::vector<const SampleRecord*> ok;
  for (const auto& r : mc) {
    if (r.status == "ok") ok.push_back(&r);
    else ++failed;
  }
  // Per mode statistics.
  std::vector<ModeStats> modes;
  std::string md_modes;
  for (const std::string& m : plan.modes) {
    ModeStats st;
    st.mode = m;
    for (const SampleRecord* r : ok) {
      const double w = m == "nominal" ? r->worst_nominal_pct : r->worst_factory_pct;
      if (std::isnan(w)) continue;
      st.worst.push_back(w);
      if (w <= plan.spec_pct) ++st.passed;
    }
    st.evaluated = mc.size();  // failed samples count as not passing
    const WilsonInterval wi = Wilson(st.passed, st.evaluated);
    st.j = {{"mode", m},
            {"samples", mc.size()},
            {"evaluated", st.worst.size()},
            {"failed", failed},
            {"spec_pct", plan.spec_pct},
            {"yield_pct", st.evaluated ? 100.0 * double(st.passed) / double(st.evaluated) : NAN},
            {"yield_ci95_pct", {100 * wi.lo, 100 * wi.hi}},
            {"error_mean_pct", Mean(st.worst)},
            {"error_sd_pct", Sd(st.worst)},
            {"error_p1_pct", Percentile(st.worst, 1)},
            {"error_p50_pct", Percentile(st.worst, 50)},
            {"error_p95_pct", Percentile(st.worst, 95)},
            {"error_p99_pct", Percentile(st.worst, 99)},
            {"error_max_pct", st.worst.empty() ? NAN : *std::max_element(st.worst.begin(), st.worst.end())}};
    {  // order-statistic intervals of the tail quantiles, yield against spec (order_stats.h)
      auto num = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
      const QuantileInterval c95 = QuantileCi(st.worst, 0.95), c99 = QuantileCi(st.worst, 0.99);
      st.j["error_p95_ci95_pct"] = {num(c95.lo), num(c95.hi)};
      st.j["error_p99_ci95_pct"] = {num(c99.lo), num(c99.hi)};
      nlohmann::json curve = nlohmann::json::array();
      for (const auto& [spec, y] : YieldVsSpec(st.worst, st.evaluated)) curve.push_back({spec, 100 * y});
      st.j["yield_vs_spec_pct"] = curve;  // [worst error %, yield %] pairs
    }
    modes.push_back(std::move(st));
  }
  std::map<std::string, std::string> surrogate_md;  // per mode: the report sentence
  for (auto& st : modes)
    if (std::string line = SurrogateYieldSection(plan, info, ok, vidx.size(), st); !line.empty()) surrogate_md[st.mode] = line;

  // Contributions (per mode, worst error).
  std::vector<std::vector<double>> X;
  for (const SampleRecord* r : ok) X.push_back(r->values);
  std::map<std::string, std::vector<double>> shares, signs;
  std::map<std::string, std::string> methods;
  std::map<std::string, double> r2s, floors;
  std::map<std::string, bool> supported;
  std::map<std::string, std::vector<double>> gum_shares;  // filled by the GUM budget below (the fallback ranking)
  const std::vector<InputSet> sets = PlanSets(plan);
  // On the signed per-point errors (the worst |error| is not linear in the
  // inputs: a centred error's |.| hides every correlation), the shares of the
  // points averaged with their error variances as weights: each point's
  // shares add up to its R², so the averages add up to the weighted R².
  for (auto& st : modes) {
    std::vector<double> agg(p, 0.0), sgn(p, 0.0), set_agg(sets.size(), 0.0);
    double wsum = 0, r2w = 0, floor_share = NAN;
    bool sup = true;
    std::string method = "none (no validation point with varying error)";
    for (std::size_t v = 0; v < vidx.size(); ++v) {
      std::vector<std::vector<double>> x;
      std::vector<double> y;
      for (std::size_t i = 0; i < ok.size(); ++i) {
        const double e = st.mode == "nominal" ? ok[i]->err_nominal_pct[v] : ok[i]->err_factory_pct[v];
        if (std::isnan(e)) continue;
        x.push_back(X[i]);
        y.push_back(e);
      }
      const double var = y.size() > 1 ? Sd(y) * Sd(y) : 0.0;
      if (!(var > 0)) continue;
      const ContributionRanking cr = RankContributions(x, y, sets);
      method = cr.method;
      if (!cr.supported) {
        sup = false;
        continue;
      }
      floor_share = std::isnan(floor_share) ? cr.noise_floor_share : std::max(floor_share, cr.noise_floor_share);
      for (std::size_t k = 0; k < p; ++k) agg[k] += var * cr.share[k], sgn[k] += var * cr.src[k];
      for (std::size_t k = 0; k < sets.size(); ++k) set_agg[k] += var * cr.set_share[k];
      wsum += var;
      r2w += var * cr.r2;
    }
    if (!sup) {
      std::fill(agg.begin(), agg.end(), 0.0);
      std::fill(set_agg.begin(), set_agg.end(), 0.0);
      wsum = 0;
    }
    for (double& a : agg) a = wsum > 0 ? a / wsum : 0.0;
    for (double& a : set_agg) a = wsum > 0 ? a / wsum : 0.0;
    for (double& a : sgn) a = a > 0 ? 1.0 : a < 0 ? -1.0 : 0.0;
    shares[st.mode] = agg;
    signs[st.mode] = sgn;
    supported[st.mode] = sup && wsum > 0;
    floors[st.mode] = floor_share;
    methods[st.mode] = supported[st.mode]
                           ? method + "; on the signed error of each validation point, averaged over the points weighted by their error variance"
                           : method;
    r2s[st.mode] = wsum > 0 ? r2w / wsum : NAN;
    nlohmann::json c = nlohmann::json::array();
    std::vector<std::size_t> order(p);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return shares[st.mode][a] > shares[st.mode][b]; });
    for (std::size_t k : order)
      c.push_back({{"input", plan.tolerances[k].target}, {"share_of_variance", shares[st.mode][k]},
                   {"signed_share", sgn[k] * shares[st.mode][k]}});
    nlohmann::json cs = nlohmann::json::array();
    for (std::size_t k = 0; k < sets.size(); ++k) {
      nlohmann::json members = nlohmann::json::array();
      for (std::size_t m : sets[k].members) members.push_back(plan.tolerances[m].target);
      cs.push_back({{"set", sets[k].name}, {"members", members}, {"share_of_variance", set_agg[k]}});
    }
    st.j["contributions"] = c;
    st.j["contribution_sets"] = cs;
    st.j["contribution_method"] = methods[st.mode];
    st.j["contribution_supported"] = supported[st.mode];
    st.j["contribution_share_sum"] = std::accumulate(agg.begin(), agg.end(), 0.0);
    st.j["contribution_noise_floor_share"] = floors[st.mode];
    st.j["regression_r2"] = r2s[st.mode];
  }

  // GUM budget at the GUM point, per mode.
  std::ostringstream gum_md;
  nlohmann::json gum_j = nlohmann::json::object();
  const SampleRecord* g0 = nullptr;
  std::map<std::int64_t, const SampleRecord*> gmap;
  for (const auto& g : gum) gmap[g.index] = &g;
  if (gmap.count(0)) g0 = gmap.at(0);
  std::size_t gv = 0;  // the GUM point's validation index
  for (std::size_t v = 0; v < vidx.size(); ++v)
    if (vidx[v] == plan.gum_point) gv = v;
  const bool gum_complete = plan.gum && g0 && int(gmap.size()) == GumTaskCount(plan);
  std::vector<std::string> corner_lines;
  if (gum_complete) {
    const ValidationPoint& gp = plan.points[std::size_t(plan.gum_point)];
    char head[256];
    std::snprintf(head, sizeof head,
                  "Output quantity: the signed error (kappa_hat - kappa)/kappa x 100 %% at validation point p%d "
                  "(seed type %d, f = %.4g Hz, A = %.4g mm, kappa = %.4g g/cm2).\n\n",
                  plan.gum_point, gp.seed_type, gp.f_hz, gp.amp_mm, gp.kappa);
    gum_md << head;
    for (const std::string& m : plan.modes) {
      auto y_of = [&](const SampleRecord* r) { return m == "nominal" ? r->err_nominal_pct[gv] : r->err_factory_pct[gv]; };
      const double y0 = y_of(g0);
      std::vector<double> u(p), c(p), ui(p), ulot(p), uinst(p);
      bool gum_ok = std::isfinite(y0);
      for (std::size_t i = 0; i < p; ++i) {
        const Tolerance& t = plan.tolerances[i];
        u[i] = t.StandardUncertaintySi(plan.lots);
        const double scale = t.relative ? std::fabs(t.nominal) : 1.0;
        uinst[i] = t.instance.StandardUncertainty() * scale;
        ulot[i] = t.lot.empty() ? 0.0 : plan.lots.at(t.lot).StandardUncertainty() * scale;
        const SampleRecord* lo = gmap.at(std::int64_t(2 * i + 1));
        const SampleRecord* hi = gmap.at(std::int64_t(2 * i + 2));
        if (lo->status != "ok" || hi->status != "ok") gum_ok = false;
        c[i] = u[i] > 0 ? (y_of(hi) - y_of(lo)) / (2 * u[i]) : 0.0;
        ui[i] = std::fabs(c[i]) * u[i];
      }
      double uc2 = 0;
      for (std::size_t i = 0; i < p; ++i) uc2 += ui[i] * ui[i];
      for (std::size_t i = 0; i < p; ++i)
        for (std::size_t k = i + 1; k < p; ++k) {
          const Tolerance& a = plan.tolerances[i];
          const Tolerance& b = plan.tolerances[k];
          double cov = 0;
          if (!a.lot.empty() && a.lot == b.lot) cov += ulot[i] * ulot[k];
          if (!a.group.empty() && a.group == b.group) cov += plan.groups.at(a.group) * uinst[i] * uinst[k];
          uc2 += 2 * c[i] * c[k] * cov;
        }
      // Type A: sensor-noise repeatability of one reading (gum_repeatability.h).
      std::vector<double> rep_y;
      for (int r = 0; r < GumRepeatCount(plan); ++r) {
        const SampleRecord* rr = gmap.at(std::int64_t(GumFirstRepeatTask(plan) + r));
        rep_y.push_back(rr->status == "ok" ? y_of(rr) : NAN);
      }
      const TypeA type_a = RepeatabilityFromOutputs(rep_y);
      uc2 += type_a.u * type_a.u;
      // Rows whose run pair moved no reading by more than the numerical floor.
      const double floor_v = ReadingFloorV(plan);
      std::vector<bool> below_floor(p, false);
      for (std::size_t i = 0; i < p; ++i) {
        const SampleRecord* lo = gmap.at(std::int64_t(2 * i + 1));
        const SampleRecord* hi = gmap.at(std::int64_t(2 * i + 2));
        double dv = 0;
        for (int q : GumPoints(plan))
          if (std::size_t(q) < hi->readings_v.size() && std::size_t(q) < lo->readings_v.size())
            dv = std::max(dv, std::fabs(hi->readings_v[std::size_t(q)] - lo->readings_v[std::size_t(q)]) / 2);
        below_floor[i] = !(dv >= std::sqrt(2.0) * floor_v);  // half-difference under 2 sd of its jitter
      }
      const double uc = std::sqrt(std::max(0.0, uc2));
      {
        std::vector<double>& gs = gum_shares[m];  // signed share of u_c² (the ranking when the samples are too few)
        gs.assign(p, 0.0);
        for (std::size_t i = 0; i < p; ++i) gs[i] = uc2 > 0 ? (c[i] < 0 ? -1.0 : 1.0) * ui[i] * ui[i] / uc2 : 0.0;
      }
      const double nu_eff = EffectiveDof(uc, type_a.u, type_a.dof);  // Welch–Satterthwaite; Type B rows: infinite
      const double k95 = CoverageFactor95(nu_eff);
      const double U = k95 * uc;
      // The same quantity from the Monte Carlo samples.
      std::vector<double> ymc;
      for (const SampleRecord* r : ok) {
        const double y = y_of(r);
        if (!std::isnan(y)) ymc.push_back(y);
      }
      const double ylo = Percentile(ymc, 2.5), yhi = Percentile(ymc, 97.5);
      const double l = uc > 0 ? std::floor(std::log10(uc)) - 1 : 0;  // u_c to 2 significant digits
      const double delta = 0.5 * std::pow(10.0, l);
      const double dlo = std::fabs(y0 - U - ylo), dhi = std::fabs(y0 + U - yhi);
      // The Monte Carlo endpoints are themselves uncertain: standard deviation
      // of a 2.5 % / 97.5 % sample quantile, sqrt(p(1-p)/M)/f(y_p), with the
      // density f from a normal of the Monte Carlo sd (conservative for LHS).
      // JCGM 101 §7.9 wants 2 s_end <= delta before comparing.
      const double s_end = ymc.size() > 1 ? std::sqrt(0.025 * 0.975 / double(ymc.size())) * Sd(ymc) / 0.05844094433345147 : INFINITY;
      const bool agree = dlo <= delta && dhi <= delta && 2 * s_end <= delta;
      const bool disagree = std::max(dlo, dhi) > delta + 2 * s_end;
      const std::string verdict = agree ? "validated" : disagree ? "not validated" : "inconclusive";
      nlohmann::json jm = {{"y_pct", y0},       {"u_c_pct", uc},          {"k", k95},       {"U95_pct", U},
                           {"mc_mean_pct", Mean(ymc)}, {"mc_sd_pct", Sd(ymc)}, {"mc_low_pct", ylo}, {"mc_high_pct", yhi},
                           {"delta_pct", delta}, {"d_low_pct", dlo},       {"d_high_pct", dhi}, {"validated", agree},
                           {"jcgm101", verdict}, {"mc_endpoint_sd_pct", s_end},
                           {"gum_runs_ok", gum_ok}, {"nu_eff", std::isfinite(nu_eff) ? nlohmann::json(nu_eff) : nlohmann::json("infinite")},
                           {"type_a", {{"u_pct", type_a.u}, {"dof", type_a.dof}, {"repeats", rep_y.size()}, {"mean_pct", type_a.mean}}},
                           {"reading_floor_v", floor_v}};
      // Per input budget + MC share at this point.
      std::vector<std::vector<double>> xx;
      std::vector<double> yy;
      for (const SampleRecord* r : ok)
        if (!std::isnan(y_of(r))) {
          xx.push_back(r->values);
          yy.push_back(y_of(r));
        }
      const ContributionRanking mc_rank = RankContributions(xx, yy);
      const std::vector<double>& mc_share = mc_rank.share;
      std::vector<std::size_t> order(p);
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ui[a] > ui[b]; });
      gum_md << "#### Mode " << m << "\n\n"
             << "| input | estimate (SI) | type | distribution | u(x_i) (SI) | c_i (%/SI) | u_i(y) (%) | share of u_c² | MC share of variance |\n"
             << "|---|---:|---|---|---:|---:|---:|---:|---:|\n";
      if (!rep_y.empty())
        gum_md << "| sensor-noise repeatability (" << rep_y.size() << " readings of the nominal instrument, own noise seeds) | "
               << G(type_a.mean, "%.4g") << " % | A | normal, nu = " << type_a.dof << " | " << G(type_a.u, "%.4g") << " % | 1 | "
               << G(type_a.u, "%.4g") << " | " << G(uc2 > 0 ? type_a.u * type_a.u / uc2 * 100 : 0, "%.1f") << " % | n/a |\n";
      int floored = 0;
      nlohmann::json rows = nlohmann::json::array();
      for (std::size_t i : order) {
        const Tolerance& t = plan.tolerances[i];
        const char* dn = t.instance.dist == Dist::kUniform ? "uniform" : t.instance.dist == Dist::kNormal ? "normal" : "truncated normal";
        std::string dist = std::string(dn) + (t.lot.empty() ? "" : " + lot " + t.lot) + (t.group.empty() ? "" : " (group " + t.group + ")");
        gum_md << "| " << t.target << " | " << G(t.nominal, "%.6g") << " | B | " << dist << " | " << G(u[i], "%.4g") << " | "
               << G(c[i], "%.4g") << " | " << G(ui[i], "%.4g") << (below_floor[i] ? " (below floor)" : "") << " | "
               << G(uc2 > 0 ? ui[i] * ui[i] / uc2 * 100 : 0, "%.1f")
               << " % | " << (mc_rank.supported ? G(mc_share[i] * 100, "%.1f") + " %" : std::string("n/a")) << " |\n";
        rows.push_back({{"input", t.target}, {"u", u[i]}, {"c", c[i]}, {"u_y_pct", ui[i]}, {"below_numerical_floor", bool(below_floor[i])}});
        floored += below_floor[i] ? 1 : 0;
      }
      jm["budget"] = rows;
      jm["rows_below_floor"] = floored;
      if (floored)
        gum_md << "\n" << floored << " of " << p << " rows are **below the numerical floor**: their run pair moved no reading by more than "
               << G(std::sqrt(2.0) * floor_v * 1e6, "%.2g") << " uV (the reading's step-sequence jitter, " << G(floor_v * 1e6, "%.2g")
               << " uV sd): their c_i measure the simulator, not the part.\n";
      char line[1200];
      std::snprintf(line, sizeof line,
                    "\ny = %.4g %%, u_c = %.3g %% (correlations from lots and groups included, Type A repeatability %.3g %%), "
                    "nu_eff = %s, k = %.3g, U(95 %%) = %.3g %%: GUM interval [%.4g, %.4g] %%. Monte Carlo (%zu samples): "
                    "mean %.4g %%, sd %.3g %%, 95 %% interval [%.4g, %.4g] %%. JCGM 101 check with delta = %.2g %% "
                    "(u_c to 2 significant digits): d_low = %.3g %%, d_high = %.3g %%; standard deviation of the Monte Carlo "
                    "endpoints %.3g %% -> **%s**%s\n\n",
                    y0, uc, type_a.u, std::isfinite(nu_eff) ? G(nu_eff, "%.3g").c_str() : "infinite", k95, U, y0 - U, y0 + U, ymc.size(), Mean(ymc), Sd(ymc), ylo, yhi, delta, dlo, dhi, s_end,
                    agree ? "GUM validated"
                    : disagree ? "GUM NOT validated: the linear budget disagrees with Monte Carlo beyond the tolerance"
                               : "inconclusive: the Monte Carlo run is too short to resolve the JCGM 101 tolerance (needs 2 s_end <= delta)",
                    gum_ok ? "" : " (some GUM runs failed)");
      gum_md << line;
      gum_j[m] = jm;
      // Capped worst-case corner (linear, from the sensitivities).
      double wc = 0;
      for (std::size_t i = 0; i < p; ++i) {
        const Tolerance& t = plan.tolerances[i];
        double lim = t.instance.Limit() + (t.lot.empty() ? 0.0 : plan.lots.at(t.lot).Limit());
        if (t.relative) lim *= std::fabs(t.nominal);
        wc += std::fabs(c[i]) * lim;
      }
      std::snprintf(line, sizeof line,
                    "Mode %s, linear worst-case corner at p%d (every input at its limit in the direction that grows the error; "
                    "normal inputs capped at 3 sigma): error in [%.4g, %.4g] %%.",
                    m.c_str(), plan.gum_point, y0 - wc, y0 + wc);
      corner_lines.push_back(line);
    }
  } else if (plan.gum) {
    gum_md << "The GUM sensitivity runs are not complete in this result (they run with shard 0).\n\n";
  }

  nlohmann::json surrogate_j;  // --method surrogate (surrogate_report.cc)
  const std::string surrogate_method_md = info.surrogate ? SurrogateMethodSection(plan, *info.surrogate, info.surrogate_checks ? *info.surrogate_checks : std::vector<SampleRecord>{}, gum_j, &surrogate_j) : "";
  for (auto& st : modes) if (surrogate_j.contains(st.mode)) st.j["surrogate_method"] = surrogate_j[st.mode];
  const nlohmann::json summary = WriteSummary(plan, info, mc.size(), failed, vidx.size(), modes, gum_j, dir);

  // Plots.
  std::vector<double> wa, wb;
  std::string la, lb;
  if (modes.size() > 0) wa = modes[0].worst, la = modes[0].mode + " calibration";
  if (modes.size() > 1) wb = modes[1].worst, lb = modes[1].mode + " calibration";
  pipeline::WriteFileAtomically((fs::path(dir) / "histogram.svg").string(), HistogramSvg(wa, wb, la, lb, plan.spec_pct));
  for (const auto& st : modes) {
    std::vector<std::pair<std::string, double>> rows;
    const bool from_gum = !supported[st.mode] && gum_shares.count(st.mode);
    for (std::size_t i = 0; i < p; ++i)
      rows.push_back({plan.tolerances[i].target, from_gum ? std::fabs(gum_shares[st.mode][i]) : shares[st.mode][i]});
    std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    pipeline::WriteFileAtomically((fs::path(dir) / ("tornado_" + st.mode + ".svg")).string(),
                                  TornadoSvg(rows, "Contribution to the measurement error, " + st.mode + " calibration",
                                             from_gum ? 0.0 : floors[st.mode],
                                             from_gum ? "GUM: share of u_c^2 of the signed error at the GUM point (too few samples to regress)"
                                                      : "share of the variance of the per-point errors (relative weights of a regression)",
                                             "(1/(N-1), N samples) cannot be told from noise.",
                                             from_gum ? "GUM shares sum to 100 % of u_c^2 over all inputs."
                                                      : "Shares add up to the regression's R^2 = " + G(r2s[st.mode] * 100, "%.1f") + " %."));
  }

  // report.md
  std::ostringstream md;
  md << "# Monte Carlo tolerance analysis: " << plan.base.name << "\n\n"
     << "Scene `" << plan.base.path << "`, master seed " << info.seed << ", " << mc.size() << " samples ("
     << info.sampling << "), " << failed << " failed. Each sample is one built instrument read at " << vidx.size()
     << " validation points (" << plan.points.size() << " readings with the factory reference loads).\n\n"
     << "Error figures are **% of reading**: (kappa_hat - kappa)/kappa x 100 at a point; an instrument's error is the worst "
        "|error| over its validation points. Spec: "
     << plan.spec_pct << " %. Mode *nominal*: read through the nominal calibration tables (`" << plan.tables_label
     << "`). Mode *factory*: each instrument's own calibration at its operating setting from the reference loads";
  for (double k : plan.factory_kappas) md << " " << k;
  md << " g/cm2.\n\n| mode | samples | yield at spec | 95 % interval (Wilson) | p50 | p95 | p99 | max |\n|---|---:|---:|---|---:|---:|---:|---:|\n";
  for (const auto& st : modes) {
    const auto& j = st.j;
    md << "| " << st.mode << " | " << st.evaluated << " | " << G(Num(j["yield_pct"]), "%.1f") << " % | ["
       << G(Num(j["yield_ci95_pct"][0]), "%.1f") << ", " << G(Num(j["yield_ci95_pct"][1]), "%.1f") << "] % | "
       << G(Num(j["error_p50_pct"]), "%.3g") << " % | " << G(Num(j["error_p95_pct"]), "%.3g") << " % | "
       << G(Num(j["error_p99_pct"]), "%.3g") << " % | " << G(Num(j["error_max_pct"]), "%.3g") << " % |\n";
  }
  for (const auto& [mode, line] : surrogate_md) md << "\nMode " << mode << ": " << line << "\n";
  md << "\n![histogram of the worst-case error](histogram.svg)\n\n" << surrogate_method_md << "## Contribution ranking\n\n";
  for (const auto& st : modes) {
    md << "### " << st.mode << " calibration\n\nMethod: " << methods[st.mode];
    if (supported[st.mode]) {
      md << ". R² of the linear model " << G(r2s[st.mode], "%.3f") << ": the shares below add up to "
         << G(100 * Num(st.j["contribution_share_sum"]), "%.1f") << " % of the variance; the rest is not linear in the "
         << "inputs (or is sensor noise). Noise floor: an input with no effect gets about "
         << G(100 * floors[st.mode], "%.2g") << " % (1/(N - 1)) by chance; shares below a few times that cannot be told "
         << "from zero. Sign: + when the error grows with the input.\n\n![tornado " << st.mode << "](tornado_" << st.mode
         << ".svg)\n\n| rank | input | share of variance (signed) |\n|---:|---|---:|\n";
      int rank = 0;
      for (const auto& c : st.j["contributions"]) {
        if (++rank > 10) break;
        md << "| " << rank << " | " << c["input"].get<std::string>() << " | " << G(Num(c["signed_share"]) * 100, "%+.1f") << " % |\n";
      }
      for (const auto& c : st.j["contribution_sets"])
        md << "| set | " << c["set"].get<std::string>() << " (" << c["members"].size() << " inputs) | "
           << G(Num(c["share_of_variance"]) * 100, "%.1f") << " % |\n";
    } else if (gum_shares.count(st.mode)) {
      md << ". The ranking below is the GUM budget's instead (share of u_c², signed by the sensitivity coefficient, "
            "correlation terms not included).\n\n![tornado "
         << st.mode << "](tornado_" << st.mode << ".svg)\n\n| rank | input | GUM share of u_c² (signed) |\n|---:|---|---:|\n";
      const auto& gs = gum_shares[st.mode];
      std::vector<std::size_t> order(p);
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return std::fabs(gs[a]) > std::fabs(gs[b]); });
      for (std::size_t r = 0; r < std::min<std::size_t>(10, p); ++r)
        md << "| " << r + 1 << " | " << plan.tolerances[order[r]].target << " | " << G(gs[order[r]] * 100, "%+.1f") << " % |\n";
    } else {
      md << ". No ranking: run more samples (at least inputs + 10) or enable the GUM runs.\n";
    }
    md << "\n";
  }
  md << "## GUM budget (JCGM 100) beside Monte Carlo (JCGM 101)\n\n"
     << "Sensitivity coefficients by central differences: two instruments per input, at nominal -/+ its standard "
        "uncertainty, every other input nominal (same force and noise seeds); then readings of the nominal instrument "
        "with their own noise seeds, as every Monte Carlo sample has, for the Type A repeatability row.\n\n"
     << gum_md.str() << "## Worst-case corners (capped)\n\n";
  for (const auto& l : corner_lines) md << "- " << l << "\n";
  for (const auto& st : modes) {
    std::vector<const SampleRecord*> s;
    for (const SampleRecord* r : ok) s.push_back(r);
    auto w = [&](const SampleRecord* r) { return st.mode == "nominal" ? r->worst_nominal_pct : r->worst_factory_pct; };
    std::sort(s.begin(), s.end(), [&](auto a, auto b) { return w(a) > w(b); });
    if (s.size() > std::size_t(plan.corners)) s.resize(std::size_t(plan.corners));
    md << "\nWorst " << s.size() << " instruments, mode " << st.mode << " (capped at montecarlo.corners = " << plan.corners
       << "; inputs listed by their deviation in standard uncertainties):\n\n| sample | error | largest deviations |\n|---:|---:|---|\n";
    for (const SampleRecord* r : s) {
      std::vector<std::pair<double, std::size_t>> dev;
      for (std::size_t i = 0; i < p; ++i) {
        const double u = plan.tolerances[i].StandardUncertaintySi(plan.lots);
        dev.push_back({u > 0 ? (r->values[i] - plan.tolerances[i].nominal) / u : 0.0, i});
      }
      std::sort(dev.begin(), dev.end(), [](auto a, auto b) { return std::fabs(a.first) > std::fabs(b.first); });
      md << "| " << r->index << " | " << G(w(r), "%.3g") << " % | ";
      for (std::size_t k = 0; k < std::min<std::size_t>(3, dev.size()); ++k)
        md << (k ? ", " : "") << plan.tolerances[dev[k].second].target << " " << G(dev[k].first, "%+.2f") << " u";
      md << " |\n";
    }
  }
  md << "\nFiles: `samples.csv` (one row per sample: inputs, readings, per-point errors, status), `points.csv`, "
        "`summary.json`, `results.sqlite` (the durable store).\n";
  pipeline::WriteFileAtomically((fs::path(dir) / "report.md").string(), md.str());
  return summary;
}

}  // namespace seedsim::montecarlo
