// `seedsim bench [--quick] --out DIR [--scene FILE] [--jobs N] [--json]`: run
// time against error for every accuracy knob of a reading, side by side in
// one process.
//
// Each row is the default reading with one knob changed. Its error is the
// largest |reading − reference| over the bench settings, the reference being
// the same scene inputs read at tight numerics (limiter 1e-6, reltol 1e-7,
// tmax 0.1 ms, shooting with no coarse blocks, settle 1e-8 V). Rows that
// change the scene's inputs (noise handling, force sampling, averaging) get
// their own reference and also report how far their reading moves from the
// default's. Time is the median wall time of one reading (force, sensors,
// circuit) over settings and repeats. The calibration headline of a small
// grid is computed for the default and the previous release's settings
// (every row without --quick). DIR gets bench.csv, bench.md and pareto.svg.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "analysis/pareto.h"
#include "progress/progress.h"
#include "seedsim/output.h"
#include "calibration/calibrate.h"
#include "circuit/data_dir.h"
#include "pipeline/content_cache.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"

namespace seedsim::app {
namespace {

namespace fs = std::filesystem;

struct BenchArgs {
  bool quick = false;
  std::string out_dir;
  std::string scene_path = "calibration/default.toml";
  int jobs = 0;
  bool json = false;
};

// One knob setting: its name and value as shown, what it changes, and
// whether it changes the scene's inputs (then it needs its own reference).
struct Knob {
  std::string knob, value;
  std::function<void(scene::Scene&)> apply;
  bool changes_inputs = false;
  bool headline = false;  // calibration headline even with --quick
};

std::vector<Knob> Knobs() {
  using S = scene::Scene;
  std::vector<Knob> k;
  auto num = [&](const std::string& name, double v, double S::*field) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    k.push_back({name, buf, [=](S& s) { s.*field = v; }});
  };
  k.push_back({"default", "", [](S&) {}, false, true});
  k.push_back({"before", "fixed_point, step_rel_tol 1e-3, settle_tol_v 1e-4, warm_start",
               [](S& s) {
                 s.reading_method = "fixed_point";
                 s.warm_start = true;
                 s.step_rel_tol = 1e-3;
                 s.settle_tol_v = 1e-4;
               },
               false, true});
  for (double v : {1e-3, 3e-4, 3e-5, 1e-5}) num("circuit.step_rel_tol", v, &S::step_rel_tol);
  for (double v : {1e-3, 1e-5}) num("circuit.reltol", v, &S::reltol);
  for (double v : {1.25e-4, 5e-4, 1e-3}) num("circuit.tmax_s", v, &S::tmax_s);
  k.push_back({"circuit.method", "gear", [](S& s) { s.method = "gear"; }});
  num("circuit.limiter_tau_s", 4e-3, &S::limiter_tau_s);
  k.push_back({"circuit.limiter_tau_s+step_rel_tol", "4e-3, 2e-5", [](S& s) {
                 s.limiter_tau_s = 4e-3;
                 s.step_rel_tol = 2e-5;
               }});
  k.push_back({"circuit.reading_method", "fixed_point", [](S& s) { s.reading_method = "fixed_point"; }});
  for (double v : {2e-5, 2e-6}) num("circuit.settle_tol_v", v, &S::settle_tol_v);
  for (double v : {1.0, 30.0}) num("circuit.coarse_factor", v, &S::coarse_factor);
  k.push_back({"circuit.warm_start", "false", [](S& s) { s.warm_start = false; }});
  k.push_back({"circuit.average_cycles", "4", [](S& s) { s.average_cycles = 4; }, true});
  k.push_back({"circuit.average_cycles", "16", [](S& s) { s.average_cycles = 16; }, true});
  k.push_back({"sensors.noise_bandwidth_hz", "2000", [](S& s) { s.noise_bandwidth_hz = 2000; }, true});
  k.push_back({"sensors.noise_v_per_sqrt_hz", "0 (noise off)", [](S& s) { s.sensor.noise_v_per_sqrt_hz = 0; }, true});
  k.push_back({"force.sample_hz", "25000", [](S& s) { s.sample_hz = 25000; }, true});
  return k;
}

void Tighten(scene::Scene& s) {
  s.step_rel_tol = 1e-6;
  s.reltol = 1e-7;
  s.tmax_s = 1e-4;
  s.limiter_tau_s = 0.0;
  s.reading_method = "shooting";
  s.coarse_factor = 1.0;
  s.warm_start = true;  // without coarse blocks the warm-up places the fast states
  s.settle_tol_v = 1e-8;
  s.settle_max_cycles = 200;
}

// A key for a scene's inputs (everything but the numerics), to share references.
std::string InputsKey(const scene::Scene& s) {
  pipeline::KeyBuilder k;
  k.Add("type", double(s.seed_type)).Add("f", s.freq_hz).Add("a", s.amp_mm).Add("k", s.sma_g_cm2.at(0));
  k.Add("avg", double(s.average_cycles)).Add("nbw", s.noise_bandwidth_hz).Add("noise", s.sensor.noise_v_per_sqrt_hz);
  k.Add("fs", s.sample_hz);
  return k.Hex();
}

struct Row {
  Knob knob;
  double wall_s = 0.0;        // median per reading
  double time_points = 0.0;   // median per reading
  double error_v = 0.0;       // max over settings
  double shift_v = 0.0;       // max |reading − default reading| over settings (input-changing rows)
  bool settled = true;
  double headline_pct = NAN;  // calibration headline on the small grid
  bool pareto = false;
};

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string Fmt(const char* f, double v) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// A log–log scatter of time against error with the Pareto front.
std::string ParetoSvg(const std::vector<Row>& rows) {
  const double W = 820, H = 560, L = 80, R = 250, T = 30, B = 60;
  double tmin = 1e300, tmax = 0, emin = 1e300, emax = 0;
  auto err = [](const Row& r) { return std::max(r.error_v, 1e-8); };
  for (const auto& r : rows) {
    tmin = std::min(tmin, r.wall_s);
    tmax = std::max(tmax, r.wall_s);
    emin = std::min(emin, err(r));
    emax = std::max(emax, err(r));
  }
  const double lt0 = std::floor(std::log10(tmin)), lt1 = std::ceil(std::log10(tmax) + 1e-9);
  const double le0 = std::floor(std::log10(emin)), le1 = std::ceil(std::log10(emax) + 1e-9);
  auto X = [&](double t) { return L + (std::log10(t) - lt0) / std::max(lt1 - lt0, 1.0) * (W - L - R); };
  auto Y = [&](double e) { return H - B - (std::log10(e) - le0) / std::max(le1 - le0, 1.0) * (H - T - B); };
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Fmt("%g", W) + "\" height=\"" +
                  Fmt("%g", H) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<rect x=\"" + Fmt("%g", L) + "\" y=\"" + Fmt("%g", T) + "\" width=\"" + Fmt("%g", W - L - R) + "\" height=\"" +
       Fmt("%g", H - T - B) + "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double d = lt0; d <= lt1 + 1e-9; ++d)
    for (double m : {1.0, 2.0, 5.0}) {
      const double t = m * std::pow(10.0, d);
      if (t > std::pow(10.0, lt1) * 1.0001) break;
      const double x = X(t);
      s += "<line x1=\"" + Fmt("%.1f", x) + "\" y1=\"" + Fmt("%g", T) + "\" x2=\"" + Fmt("%.1f", x) + "\" y2=\"" +
           Fmt("%g", H - B) + "\" stroke=\"#ddd\"/>\n";
      s += "<text x=\"" + Fmt("%.1f", x) + "\" y=\"" + Fmt("%g", H - B + 16) + "\" text-anchor=\"middle\">" +
           Fmt("%g", t) + "</text>\n";
    }
  for (double d = le0; d <= le1 + 1e-9; ++d) {
    const double y = Y(std::pow(10.0, d));
    s += "<line x1=\"" + Fmt("%g", L) + "\" y1=\"" + Fmt("%.1f", y) + "\" x2=\"" + Fmt("%g", W - R) + "\" y2=\"" +
         Fmt("%.1f", y) + "\" stroke=\"#ddd\"/>\n";
    s += "<text x=\"" + Fmt("%g", L - 6) + "\" y=\"" + Fmt("%.1f", y + 4) + "\" text-anchor=\"end\">1e" +
         Fmt("%.0f", d) + "</text>\n";
  }
  s += "<text x=\"" + Fmt("%g", (L + W - R) / 2) + "\" y=\"" + Fmt("%g", H - 18) +
       "\" text-anchor=\"middle\">wall time per reading (s)</text>\n";
  s += "<text transform=\"translate(20," + Fmt("%g", (T + H - B) / 2) +
       ") rotate(-90)\" text-anchor=\"middle\">error against the tight reference (V)</text>\n";
  // Pareto front as a staircase through the non-dominated rows.
  std::vector<const Row*> front;
  for (const auto& r : rows)
    if (r.pareto) front.push_back(&r);
  std::sort(front.begin(), front.end(), [](const Row* a, const Row* b) { return a->wall_s < b->wall_s; });
  if (!front.empty()) {
    std::string path = "M" + Fmt("%.1f", X(front[0]->wall_s)) + "," + Fmt("%.1f", Y(err(*front[0])));
    for (std::size_t i = 1; i < front.size(); ++i)
      path += " H" + Fmt("%.1f", X(front[i]->wall_s)) + " V" + Fmt("%.1f", Y(err(*front[i])));
    s += "<path d=\"" + path + "\" fill=\"none\" stroke=\"#2a7\" stroke-width=\"2\"/>\n";
  }
  int index = 0;
  for (const auto& r : rows) {
    ++index;
    const bool is_default = r.knob.knob == "default";
    const std::string colour = is_default ? "#d22" : r.pareto ? "#2a7" : "#567";
    s += "<circle cx=\"" + Fmt("%.1f", X(r.wall_s)) + "\" cy=\"" + Fmt("%.1f", Y(err(r))) + "\" r=\"" +
         (is_default ? "6" : "4") + "\" " +
         (r.knob.changes_inputs ? "fill=\"white\" stroke=\"" + colour + "\" stroke-width=\"1.5\"" : "fill=\"" + colour + "\"") +
         "/>\n";
    s += "<text x=\"" + Fmt("%.1f", X(r.wall_s) + 6) + "\" y=\"" + Fmt("%.1f", Y(err(r)) - 5) +
         "\" font-size=\"10\" fill=\"" + colour + "\">" + std::to_string(index) + "</text>\n";
  }
  // Legend: the numbered rows.
  index = 0;
  for (const auto& r : rows) {
    ++index;
    const double y = T + 12 + (index - 1) * 15.5;
    std::string label = std::to_string(index) + " " + r.knob.knob + (r.knob.value.empty() ? "" : " = " + r.knob.value) +
                        (r.knob.changes_inputs ? " †" : "");
    if (label.size() > 42) label = label.substr(0, 41) + "…";
    s += "<text x=\"" + Fmt("%g", W - R + 10) + "\" y=\"" + Fmt("%.1f", y) + "\" font-size=\"10\" fill=\"" +
         (r.knob.knob == "default" ? "#d22" : r.pareto ? "#2a7" : "#567") + "\">" + label + "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

void RunBench(const BenchArgs& a) {
  if (a.out_dir.empty()) throw UsageError("bench needs --out DIR");
  calibration::CalibrationPlan plan;
  try {
    plan = calibration::LoadCalibrationPlan(a.scene_path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  const int jobs = a.jobs > 0 ? a.jobs : int(std::max(1u, std::thread::hardware_concurrency()));
  // Settings: the centre of the range (quick), plus its low and high corners.
  std::vector<calibration::Reading> settings = {{1, 11.0, 4.0, 1.0, 0, false, 101, 201}};
  if (!a.quick) {
    settings.push_back({2, 13.0, 5.0, 0.2, 0, false, 102, 202});
    settings.push_back({1, 9.0, 3.0, 1.8, 0, false, 103, 203});
  }
  const int repeats = a.quick ? 1 : 3;
  const std::vector<Knob> knobs = Knobs();

  pipeline::Pipeline::Options po;
  po.out_dir = (fs::path(a.out_dir) / "runs").string();
  po.cache_dir = "";  // nothing reused: every reading is computed
  pipeline::Pipeline pipe(po);
  auto read = [&](const scene::Scene& s) { return pipe.Run(s).points.at(0); };

  std::map<std::string, double> reference;  // InputsKey -> reading at tight numerics
  auto reference_for = [&](const scene::Scene& s) {
    const std::string key = InputsKey(s);
    if (!reference.count(key)) {
      scene::Scene t = s;
      Tighten(t);
      reference[key] = read(t).reading_v;
    }
    return reference.at(key);
  };

  std::vector<Row> rows;
  std::vector<double> default_readings;
  const auto start = std::chrono::steady_clock::now();
  // Progress in readings: every row's settings × repeats, then the headline
  // calibrations counted as one unit each.
  std::size_t headlines = 0;
  for (const auto& k : knobs) headlines += (!a.quick || k.headline) ? 1 : 0;
  progress::Reporter report(CliProgress(), "bench", double(knobs.size() * settings.size() * std::size_t(repeats) + headlines),
                            "readings");
  for (std::size_t ki = 0; ki < knobs.size(); ++ki) {
    Row row{knobs[ki]};
    std::vector<double> walls, points;
    for (std::size_t si = 0; si < settings.size(); ++si) {
      scene::Scene s = calibration::ReadingScene(plan.base, settings[si]);
      row.knob.apply(s);
      const double ref = reference_for(s);
      double reading = 0.0;
      for (int rep = 0; rep < repeats; ++rep) {
        const pipeline::PointResult p = read(s);
        double wall = 0.0;
        for (const auto& st : p.stages) wall += st.wall_s;
        walls.push_back(wall);
        points.push_back(double(p.time_points));
        reading = p.reading_v;
        row.settled = row.settled && p.settled;
        report.Advance(1.0, row.knob.knob + " " + row.knob.value);
      }
      row.error_v = std::max(row.error_v, std::fabs(reading - ref));
      if (ki == 0) default_readings.push_back(reading);
      if (row.knob.changes_inputs) row.shift_v = std::max(row.shift_v, std::fabs(reading - default_readings[si]));
    }
    row.wall_s = Median(walls);
    row.time_points = Median(points);
    rows.push_back(row);
  }

  // Calibration headline on a small grid.
  calibration::CalibrationPlan small = plan;
  small.seed_types = {1};
  small.freqs_hz = {9, 13};
  small.amps_mm = {3, 5};
  small.base.sma_g_cm2 = {0.2, 0.6, 1.0, 1.4, 1.8};
  small.offgrid_freqs_hz = {11};
  small.offgrid_amps_mm = {4};
  for (auto& row : rows) {
    if (a.quick && !row.knob.headline) continue;
    calibration::CalibrationPlan p = small;
    row.knob.apply(p.base);
    calibration::CalibrateOptions co;
    co.jobs = jobs;
    co.cache_dir = "";
    row.headline_pct = calibration::Calibrate(p, co).max_error_pct;
    report.Advance(1.0, "headline " + row.knob.knob + " " + row.knob.value);
  }

  // The front is over the rows that read the same inputs: a row that
  // changes them (†) measures something else, not a cheaper way to the same
  // reading.
  report.Finish();
  std::vector<analysis::ParetoPoint> pts;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (!rows[i].knob.changes_inputs) {
      pts.push_back({rows[i].wall_s, rows[i].error_v});
      index.push_back(i);
    }
  const std::vector<bool> front = analysis::ParetoFront(pts);
  for (std::size_t j = 0; j < index.size(); ++j) rows[index[j]].pareto = front[j];
  const Row& def = rows.front();
  const Row& before = rows[1];

  fs::create_directories(a.out_dir);
  std::string csv =
      "knob,value,wall_s,time_points,error_v,shift_from_default_v,settled,headline_max_error_pct,pareto\n";
  for (const auto& r : rows)
    csv += r.knob.knob + ",\"" + r.knob.value + "\"," + Fmt("%.6g", r.wall_s) + "," + Fmt("%.0f", r.time_points) +
           "," + Fmt("%.6g", r.error_v) + "," + Fmt("%.6g", r.shift_v) + "," + (r.settled ? "true" : "false") + "," +
           (std::isnan(r.headline_pct) ? "" : Fmt("%.4g", r.headline_pct)) + "," + (r.pareto ? "true" : "false") + "\n";
  pipeline::WriteFileAtomically((fs::path(a.out_dir) / "bench.csv").string(), csv);
  pipeline::WriteFileAtomically((fs::path(a.out_dir) / "pareto.svg").string(), ParetoSvg(rows));

  std::string md = "# seedsim bench: run time against error of a reading\n\n";
  md += std::string("Mode: ") + (a.quick ? "`--quick` (one setting, one repeat)" : "full (three settings, three repeats)") +
        ". Settings (seed type, f, A, κ):";
  for (const auto& st : settings)
    md += Fmt(" #%.0f", double(st.seed_type)) + Fmt(" %g Hz", st.f_hz) + Fmt(" %g mm", st.amp_mm) + Fmt(" %g g/cm²;", st.kappa);
  md += " base scene `" + a.scene_path + "`.\n\n";
  md += "Each row is the default reading with one knob changed. *error* is the largest |reading − reference| over the "
        "settings, the reference being the same inputs read at tight numerics (limiter 1e-6, reltol 1e-7, tmax 0.1 ms, "
        "shooting without coarse blocks, settle 1e-8 V). Rows marked † change the scene's inputs: they have their own "
        "reference, *shift* is how far their reading moves from the default's, and they are left out of the Pareto "
        "front (they measure something else, not a cheaper way to the same reading). *time* is the median wall time of "
        "one reading (force, sensors and circuit). The headline is the calibration's max held-out error (% of "
        "reading) on a small grid (seed #1, f {9, 13} Hz, A {3, 5} mm, 5 κ, 3 repeats).\n\n";
  md += "| # | knob | value | time (s) | time points | error (V) | shift (V) | headline (%) | Pareto |\n";
  md += "|---:|---|---|---:|---:|---:|---:|---:|:---:|\n";
  int i = 0;
  for (const auto& r : rows)
    md += "| " + std::to_string(++i) + " | " + r.knob.knob + (r.knob.changes_inputs ? " †" : "") + " | " +
          r.knob.value + " | " + Fmt("%.4f", r.wall_s) + " | " + Fmt("%.0f", r.time_points) + " | " +
          Fmt("%.2g", r.error_v) + (r.settled ? "" : " (unsettled)") + " | " +
          (r.knob.changes_inputs ? Fmt("%.2g", r.shift_v) : "") + " | " +
          (std::isnan(r.headline_pct) ? "" : Fmt("%.3f", r.headline_pct)) + " | " + (r.pareto ? "yes" : "") + " |\n";
  md += "\n![time against error](pareto.svg)\n\n";
  md += Fmt("Default against the previous release's settings (row 2): %.2fx the speed", before.wall_s / def.wall_s) +
        Fmt(", error %.2g V", def.error_v) + Fmt(" against %.2g V.\n\n", before.error_v);
  if (def.pareto) {
    md += "The default is on the Pareto front: no other row is both faster and more accurate.\n";
  } else {
    md += "The default is **not** on the Pareto front; rows that dominate it:";
    for (std::size_t j = 0; j < rows.size(); ++j)
      if (rows[j].wall_s <= def.wall_s && rows[j].error_v <= def.error_v && j != 0 && !rows[j].knob.changes_inputs)
        md += " " + std::to_string(j + 1) + " (" + rows[j].knob.knob + " = " + rows[j].knob.value + ")";
    md += ". Timings on a shared 2-core machine are noisy at the 10–20 % level and the error of a row is measured "
          "on " + std::to_string(settings.size()) + " setting(s), so a row that dominates by less than that is within "
          "the noise.\n";
  }
  pipeline::WriteFileAtomically((fs::path(a.out_dir) / "bench.md").string(), md);
  std::fprintf(stderr, "seedsim bench: %zu rows in %.0f s; default %s the Pareto front; %s\n", rows.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
               def.pareto ? "on" : "NOT on", (fs::path(a.out_dir) / "bench.md").c_str());
  if (a.json) {
    nlohmann::json j = {{"rows", nlohmann::json::array()}, {"default_on_pareto", def.pareto}, {"quick", a.quick},
                        {"out_dir", a.out_dir}};
    for (const auto& r : rows)
      j["rows"].push_back({{"knob", r.knob.knob}, {"value", r.knob.value}, {"wall_s", r.wall_s},
                           {"time_points", r.time_points}, {"error_v", r.error_v}, {"shift_from_default_v", r.shift_v},
                           {"settled", r.settled}, {"pareto", r.pareto},
                           {"headline_max_error_pct", std::isnan(r.headline_pct) ? nlohmann::json() : nlohmann::json(r.headline_pct)}});
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void AddBenchCommand(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "Run time against error for every accuracy knob of a reading");
  cmd->add_flag("--quick", args->quick, "one setting, one repeat, headline for two rows only (CI)");
  cmd->add_option("--out", args->out_dir, "output folder (bench.csv, bench.md, pareto.svg)")->required();
  cmd->add_option("--scene", args->scene_path, "calibration scene giving sensors, circuit and noise")
      ->capture_default_str();
  cmd->add_option("--jobs", args->jobs, "worker threads for the calibration headline (default: cores)");
  cmd->add_flag("--json", args->json, "print one JSON summary on standard output");
  cmd->callback([args] { RunBench(*args); });
}

}  // namespace seedsim::app
