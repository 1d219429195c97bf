// `seedsim bench [--quick] --out DIR [--scene FILE] [--jobs N] [--json]`: run
// time against error of both reading methods and of every accuracy knob,
// side by side in one process.
//
// Each row is one method ("split", the default, "shooting", the reference
// path, or "fixed_point", the earlier method) at its defaults with at most
// one knob changed. Its error is the largest |reading − reference| over the
// bench settings (>= 12 across the calibration grid; --quick: 2), the
// reference being the same scene inputs read at tight numerics by shooting
// (limiter 1e-6, reltol 1e-7, tmax 0.1 ms, no coarse blocks, settle 1e-8 V).
// Rows that change the scene's inputs (noise handling, force sampling,
// averaging) get their own reference and also report how far their reading
// moves from the default's.
//
// Timing: every (row, setting) is read `repeats` times, interleaved (each
// repeat reads every setting with every row in turn, so a slow spell of the
// machine hits all rows alike). A row's time is the median over the settings
// of each setting's median over the repeats, of one reading's wall time
// (force, sensors, circuit); its time points (ngspice's accepted steps) are
// taken the same way. Each distinct numerics (method, tolerances, step
// limits, .ac density, block length) has its own pipeline, so its engines
// are loaded and its split front end (.ac) computed in the first repeat and
// reused after, as within a calibration grid; the first repeat of the split
// default, which computes the front end, is reported separately. The Pareto
// front is judged on the median times. The calibration headline of a small
// grid is computed for the default rows (every row without --quick).
// DIR gets bench.csv, bench.md and pareto.svg.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>

#include "analysis/pareto.h"
#include "base/number_format.h"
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
using base::Format;

struct BenchArgs {
  bool quick = false;
  std::string out_dir;
  std::string scene_path;  // "": calibration/default.toml of the data folder
  int jobs = 0;
  bool json = false;
};

// One row: the reading method, the knob's name and value as shown, what it
// changes on top of the method's defaults, and whether it changes the
// scene's inputs (then it needs its own reference).
struct Knob {
  std::string method;  // circuit.reading_method
  std::string knob, value;
  std::function<void(scene::Scene&)> apply;
  bool changes_inputs = false;
  bool headline = false;  // calibration headline even with --quick
  bool quick = false;     // a row of --quick
};

// The scene of a row: the method, then the knob.
void ApplyKnob(const Knob& k, scene::Scene& s) {
  s.reading_method = k.method;
  k.apply(s);
}

using Scene = scene::Scene;

Knob Num(const std::string& method, const std::string& name, double v, double Scene::*field, bool quick = false) {
  return {method, name, base::FormatSignificant(v, 6), [=](Scene& s) { s.*field = v; }, false, false, quick};
}

void AddSplitKnobs(std::vector<Knob>& k) {
  for (double v : {0.25e-3, 1e-3}) k.push_back(Num("split", "circuit.split_fine_step_s", v, &Scene::split_fine_step_s, v == 1e-3));
  for (double v : {2e-3, 10e-3}) k.push_back(Num("split", "circuit.split_coarse_step_s", v, &Scene::split_coarse_step_s));
  for (int v : {20, 80, 0})
    k.push_back({"split", "circuit.split_ac_points_per_decade", v ? std::to_string(v) : "0 (every harmonic)",
                 [=](Scene& s) { s.split_ac_points_per_decade = v; }});
  for (double v : {1e-3, 1e-5}) k.push_back(Num("split", "circuit.reltol", v, &Scene::reltol, v == 1e-3));
  k.push_back(Num("split", "circuit.settle_tol_v", 2e-5, &Scene::settle_tol_v));
}

void AddShootingKnobs(std::vector<Knob>& k) {
  const std::string m = "shooting";
  for (double v : {1e-3, 3e-4, 3e-5, 1e-5}) k.push_back(Num(m, "circuit.step_rel_tol", v, &Scene::step_rel_tol));
  for (double v : {1e-3, 1e-5}) k.push_back(Num(m, "circuit.reltol", v, &Scene::reltol));
  for (double v : {1.25e-4, 5e-4, 1e-3}) k.push_back(Num(m, "circuit.tmax_s", v, &Scene::tmax_s));
  k.push_back({m, "circuit.method", "gear", [](Scene& s) { s.method = "gear"; }});
  k.push_back(Num(m, "circuit.limiter_tau_s", 4e-3, &Scene::limiter_tau_s));
  k.push_back({m, "circuit.limiter_tau_s+step_rel_tol", "4e-3, 2e-5", [](Scene& s) {
                 s.limiter_tau_s = 4e-3;
                 s.step_rel_tol = 2e-5;
               }});
  for (double v : {2e-5, 2e-6}) k.push_back(Num(m, "circuit.settle_tol_v", v, &Scene::settle_tol_v));
  for (double v : {1.0, 30.0}) k.push_back(Num(m, "circuit.coarse_factor", v, &Scene::coarse_factor));
  k.push_back({m, "circuit.coarse_blocks", "0", [](Scene& s) { s.coarse_blocks = 0; }});
  k.push_back({m, "circuit.warm_start", "false", [](Scene& s) { s.warm_start = false; }});
}

// Rows that change the scene's inputs, on the default method.
void AddInputKnobs(std::vector<Knob>& k) {
  const std::string m = "split";
  k.push_back({m, "circuit.average_cycles", "4", [](Scene& s) { s.average_cycles = 4; }, true});
  k.push_back({m, "circuit.average_cycles", "16", [](Scene& s) { s.average_cycles = 16; }, true});
  k.push_back({m, "sensors.noise_bandwidth_hz", "2000", [](Scene& s) { s.noise_bandwidth_hz = 2000; }, true});
  k.push_back({m, "sensors.noise_v_per_sqrt_hz", "0 (noise off)", [](Scene& s) { s.sensor.noise_v_per_sqrt_hz = 0; }, true});
  k.push_back({m, "force.sample_hz", "25000", [](Scene& s) { s.sample_hz = 25000; }, true});
}

// Rows 1 and 2 are the split and the shooting defaults (in --quick too): the
// code below finds them by position.
std::vector<Knob> Knobs() {
  std::vector<Knob> k;
  k.push_back({"split", "default", "", [](Scene&) {}, false, true, true});
  k.push_back({"shooting", "default", "", [](Scene&) {}, false, true, true});
  k.push_back({"fixed_point", "before", "step_rel_tol 1e-3, settle_tol_v 1e-4, warm_start",
               [](Scene& s) {
                 s.warm_start = true;
                 s.step_rel_tol = 1e-3;
                 s.settle_tol_v = 1e-4;
               },
               false, true});
  k.push_back({"fixed_point", "default", "", [](Scene&) {}});
  AddSplitKnobs(k);
  AddShootingKnobs(k);
  AddInputKnobs(k);
  return k;
}
constexpr std::size_t kSplitRow = 0, kShootingRow = 1;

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

// A key for what a pipeline keeps loaded between readings: its ngspice
// engines (rebuilt when the method or tolerances change) and the split front
// end's cache (per .ac density and block length). Rows sharing a key share a
// pipeline, so interleaving rows does not reload engines.
std::string NumericsKey(const scene::Scene& s) {
  pipeline::KeyBuilder k;
  k.Add("m", s.reading_method).Add("net", s.bench_netlist).Add("int", s.method).Add("rt", s.reltol);
  k.Add("srt", s.step_rel_tol).Add("tmax", s.tmax_s).Add("lim", s.limiter_tau_s);
  k.Add("ac", double(s.split_ac_points_per_decade)).Add("avg", double(s.average_cycles));
  return k.Hex();
}

// The bench settings: (seed type, f, A, κ) across the calibration grid,
// with the flight onset, a thick bed at high Γ and the skipping bed.
std::vector<calibration::Reading> BenchSettings(bool quick) {
  std::vector<calibration::Reading> s;
  auto add = [&](int type, double f, double a, double k) {
    const std::uint64_t i = s.size();
    s.push_back({type, f, a, k, 0, false, 101 + i, 201 + i});
  };
  add(1, 11.0, 4.0, 1.0);  // the centre
  add(1, 9.5, 3.0, 1.4);   // flight onset
  if (quick) return s;
  add(2, 13.0, 5.0, 0.2);  // highest Γ, thinnest bed
  add(1, 9.0, 3.0, 1.8);   // lowest Γ, thickest bed
  add(2, 9.5, 3.0, 1.4);   // flight onset, seed type 2
  add(1, 12.0, 5.0, 1.8);  // thick bed at high Γ
  add(2, 12.0, 5.0, 1.8);  // the skipping bed (averages skipping_bed_average_cycles)
  add(2, 10.0, 3.5, 0.6);
  add(1, 13.0, 3.0, 0.2);
  add(2, 9.0, 4.0, 1.0);
  add(1, 10.0, 5.0, 0.6);
  add(2, 11.0, 3.0, 1.8);
  add(1, 12.0, 3.5, 0.4);
  return s;
}

double Gamma(const calibration::Reading& r) {
  const double w = 2 * M_PI * r.f_hz;
  return r.amp_mm * 1e-3 * w * w / 9.80665;
}

// One timed reading.
struct Sample {
  double wall_s = 0.0, circuit_s = 0.0;  // whole reading; its circuit stage
  double time_points = 0.0, ac_points = 0.0;
  double reading_v = 0.0;
  bool settled = true;
  std::string path;  // reading_path
};

struct Row {
  Knob knob;
  double wall_s = 0.0;        // median over settings of the median over repeats
  double circuit_s = 0.0;     // the same, circuit stage only
  double first_wall_s = 0.0;  // median over settings of the first repeat
  double time_points = 0.0;   // median over settings
  double ac_points = 0.0;     // median over settings
  double error_v = 0.0;       // max over settings
  double error_median_v = 0.0;
  double shift_v = 0.0;       // max |reading − default reading| over settings (input-changing rows)
  bool settled = true;
  int fallbacks = 0;          // readings whose path is not the row's method
  std::vector<double> setting_wall_s;  // per setting, median over repeats
  std::vector<double> setting_points;  // per setting
  double headline_pct = NAN;  // calibration headline on the small grid
  bool pareto = false;
};

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The readings of one bench run: pipelines by numerics, references by inputs,
// samples[row][setting][repeat].
class BenchRun {
 public:
  BenchRun(const BenchArgs& a, const calibration::CalibrationPlan& plan)
      : a_(a), plan_(plan), settings_(BenchSettings(a.quick)), repeats_(3) {
    for (const auto& k : Knobs())
      if (!a.quick || k.quick) knobs_.push_back(k);
    samples_.assign(knobs_.size(), std::vector<std::vector<Sample>>(settings_.size()));
  }
  const std::vector<calibration::Reading>& settings() const { return settings_; }
  const std::vector<Knob>& knobs() const { return knobs_; }
  int repeats() const { return repeats_; }

  scene::Scene SceneFor(std::size_t row, std::size_t setting) const {
    scene::Scene s = calibration::ReadingScene(plan_.base, settings_[setting]);
    ApplyKnob(knobs_[row], s);
    return s;
  }

  // Every reference first (untimed), then the timed, interleaved readings.
  void Run(progress::Reporter& report) {
    for (std::size_t si = 0; si < settings_.size(); ++si)
      for (std::size_t ki = 0; ki < knobs_.size(); ++ki) {
        ReferenceFor(SceneFor(ki, si));
        report.Advance(1.0, "reference " + std::to_string(si + 1) + "/" + std::to_string(settings_.size()));
      }
    for (int rep = 0; rep < repeats_; ++rep)
      for (std::size_t si = 0; si < settings_.size(); ++si)
        for (std::size_t ki = 0; ki < knobs_.size(); ++ki) {
          samples_[ki][si].push_back(Read(SceneFor(ki, si)));
          report.Advance(1.0, "repeat " + std::to_string(rep + 1) + ": " + knobs_[ki].method + " " + knobs_[ki].knob +
                                  " " + knobs_[ki].value);
        }
  }
  double Units() const { return double(settings_.size() * knobs_.size() * std::size_t(1 + repeats_)); }

  std::vector<Row> Summarise() {
    std::vector<Row> rows;
    for (std::size_t ki = 0; ki < knobs_.size(); ++ki) rows.push_back(SummariseRow(ki, rows.empty() ? nullptr : &rows[0]));
    return rows;
  }

 private:
  pipeline::Pipeline& PipelineFor(const scene::Scene& s) {
    auto& p = pipelines_[NumericsKey(s)];
    if (!p) {
      pipeline::Pipeline::Options po;
      po.out_dir = (fs::path(a_.out_dir) / "runs").string();
      po.cache_dir = "";  // nothing reused: every reading is computed
      p = std::make_unique<pipeline::Pipeline>(po);
    }
    return *p;
  }

  Sample Read(const scene::Scene& s) {
    const pipeline::PointResult p = PipelineFor(s).Run(s).points.at(0);
    Sample r;
    for (const auto& st : p.stages) {
      r.wall_s += st.wall_s;
      if (st.stage == "circuit") r.circuit_s += st.wall_s;
    }
    r.time_points = double(p.time_points);
    r.ac_points = double(p.ac_points);
    r.reading_v = p.reading_v;
    r.settled = p.settled;
    r.path = p.reading_path;
    return r;
  }

  double ReferenceFor(const scene::Scene& s) {
    const std::string key = InputsKey(s);
    if (!reference_.count(key)) {
      scene::Scene t = s;
      Tighten(t);
      reference_[key] = Read(t).reading_v;
    }
    return reference_.at(key);
  }

  Row SummariseRow(std::size_t ki, const Row* def) {
    Row row{knobs_[ki]};
    std::vector<double> circuit, first, ac, errors;
    for (std::size_t si = 0; si < settings_.size(); ++si) {
      const std::vector<Sample>& reps = samples_[ki][si];
      std::vector<double> w, c, tp, acp;
      for (const Sample& x : reps) {
        w.push_back(x.wall_s);
        c.push_back(x.circuit_s);
        tp.push_back(x.time_points);
        acp.push_back(x.ac_points);
        row.settled = row.settled && x.settled;
        row.fallbacks += x.path == row.knob.method ? 0 : 1;
      }
      row.setting_wall_s.push_back(Median(w));
      row.setting_points.push_back(Median(tp));
      circuit.push_back(Median(c));
      ac.push_back(Median(acp));
      first.push_back(reps.front().wall_s);
      const double reading = reps.back().reading_v;
      errors.push_back(std::fabs(reading - ReferenceFor(SceneFor(ki, si))));
      if (row.knob.changes_inputs && def)
        row.shift_v = std::max(row.shift_v, std::fabs(reading - samples_[0][si].back().reading_v));
    }
    row.wall_s = Median(row.setting_wall_s);
    row.time_points = Median(row.setting_points);
    row.circuit_s = Median(circuit);
    row.first_wall_s = Median(first);
    row.ac_points = Median(ac);
    row.error_v = *std::max_element(errors.begin(), errors.end());
    row.error_median_v = Median(errors);
    return row;
  }

  const BenchArgs& a_;
  const calibration::CalibrationPlan& plan_;
  std::vector<calibration::Reading> settings_;
  int repeats_;
  std::vector<Knob> knobs_;
  std::map<std::string, std::unique_ptr<pipeline::Pipeline>> pipelines_;
  std::map<std::string, double> reference_;  // InputsKey -> reading at tight numerics
  std::vector<std::vector<std::vector<Sample>>> samples_;
};

// The calibration headline of a small grid, for the rows that get one.
void Headlines(const BenchArgs& a, const calibration::CalibrationPlan& plan, std::vector<Row>& rows,
               progress::Reporter& report) {
  const int jobs = a.jobs > 0 ? a.jobs : int(std::max(1u, std::thread::hardware_concurrency()));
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
    ApplyKnob(row.knob, p.base);
    calibration::CalibrateOptions co;
    co.jobs = jobs;
    co.cache_dir = "";
    row.headline_pct = calibration::Calibrate(p, co).max_error_pct;
    report.Advance(1.0, "headline " + row.knob.method + " " + row.knob.knob + " " + row.knob.value);
  }
}

std::size_t HeadlineCount(const BenchArgs& a, const std::vector<Knob>& knobs) {
  std::size_t n = 0;
  for (const auto& k : knobs) n += (!a.quick || k.headline) ? 1 : 0;
  return n;
}

// The front is over the rows that read the same inputs: a row that changes
// them (†) measures something else, not a cheaper way to the same reading.
// `cost` picks the time (median wall time) or the time points.
std::vector<bool> Front(const std::vector<Row>& rows, double Row::*cost) {
  std::vector<analysis::ParetoPoint> pts;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (!rows[i].knob.changes_inputs) {
      pts.push_back({rows[i].*cost, rows[i].error_v});
      index.push_back(i);
    }
  const std::vector<bool> front = analysis::ParetoFront(pts);
  std::vector<bool> on(rows.size(), false);
  for (std::size_t j = 0; j < index.size(); ++j) on[index[j]] = front[j];
  return on;
}

// Split against shooting, both at their defaults, over the same settings in
// the same run.
struct Speedup {
  double split_wall_s = 0, shooting_wall_s = 0, ratio = 0, ratio_min = 0, ratio_max = 0;
  double split_circuit_s = 0, shooting_circuit_s = 0, circuit_ratio = 0;
  double split_points = 0, shooting_points = 0, split_first_wall_s = 0;
};

Speedup SplitSpeedup(const std::vector<Row>& rows) {
  const Row &sp = rows[kSplitRow], &sh = rows[kShootingRow];
  Speedup s;
  s.split_wall_s = sp.wall_s;
  s.shooting_wall_s = sh.wall_s;
  s.ratio = sh.wall_s / sp.wall_s;
  std::vector<double> r;
  for (std::size_t i = 0; i < sp.setting_wall_s.size(); ++i) r.push_back(sh.setting_wall_s[i] / sp.setting_wall_s[i]);
  s.ratio_min = *std::min_element(r.begin(), r.end());
  s.ratio_max = *std::max_element(r.begin(), r.end());
  s.split_circuit_s = sp.circuit_s;
  s.shooting_circuit_s = sh.circuit_s;
  s.circuit_ratio = sh.circuit_s / sp.circuit_s;
  s.split_points = sp.time_points;
  s.shooting_points = sh.time_points;
  s.split_first_wall_s = sp.first_wall_s;
  return s;
}

// How the chart draws a method: colour and marker.
struct MethodStyle {
  const char* colour;
  const char* marker;  // "circle", "square", "triangle"
};
MethodStyle StyleOf(const std::string& method) {
  if (method == "split") return {"#1f63b4", "circle"};
  if (method == "shooting") return {"#d2640f", "square"};
  return {"#7a4fa0", "triangle"};
}

std::string P(double v) { return Format("%.1f", v); }

// A marker of radius r at (x, y): filled, or hollow (rows that change the
// inputs), with a black ring when on the Pareto front.
std::string Marker(const std::string& method, double x, double y, double r, bool hollow, bool ring) {
  const MethodStyle st = StyleOf(method);
  const std::string paint = hollow ? std::string("fill=\"white\" stroke=\"") + st.colour + "\" stroke-width=\"1.8\""
                                   : std::string("fill=\"") + st.colour + "\"";
  std::string s;
  if (std::string(st.marker) == "circle")
    s = "<circle cx=\"" + P(x) + "\" cy=\"" + P(y) + "\" r=\"" + P(r) + "\" " + paint + "/>\n";
  else if (std::string(st.marker) == "square")
    s = "<rect x=\"" + P(x - r) + "\" y=\"" + P(y - r) + "\" width=\"" + P(2 * r) + "\" height=\"" + P(2 * r) + "\" " +
        paint + "/>\n";
  else
    s = "<polygon points=\"" + P(x) + "," + P(y - 1.2 * r) + " " + P(x - 1.1 * r) + "," + P(y + 0.8 * r) + " " +
        P(x + 1.1 * r) + "," + P(y + 0.8 * r) + "\" " + paint + "/>\n";
  if (ring) s += "<circle cx=\"" + P(x) + "\" cy=\"" + P(y) + "\" r=\"" + P(r + 3.5) + "\" fill=\"none\" stroke=\"black\" stroke-width=\"1.2\"/>\n";
  return s;
}

// The log-log frame of the chart: time (x) against error (y).
struct Frame {
  double W, H, L, R, T, B, lt0, lt1, le0, le1;
  double X(double t) const { return L + (std::log10(t) - lt0) / std::max(lt1 - lt0, 1.0) * (W - L - R); }
  double Y(double e) const { return H - B - (std::log10(e) - le0) / std::max(le1 - le0, 1.0) * (H - T - B); }
};

double ErrOf(const Row& r) { return std::max(r.error_v, 1e-8); }

Frame FrameFor(const std::vector<Row>& rows) {
  double tmin = 1e300, tmax = 0, emin = 1e300, emax = 0;
  for (const auto& r : rows) {
    tmin = std::min(tmin, r.wall_s);
    tmax = std::max(tmax, r.wall_s);
    emin = std::min(emin, ErrOf(r));
    emax = std::max(emax, ErrOf(r));
  }
  const double H = std::max(620.0, 200.0 + 17.0 * double(rows.size()));
  return {1100, H, 80, 400, 40, 60, std::floor(std::log10(tmin)), std::ceil(std::log10(tmax) + 1e-9),
          std::floor(std::log10(emin)), std::ceil(std::log10(emax) + 1e-9)};
}

std::string SvgAxes(const Frame& f) {
  std::string s = "<rect x=\"" + P(f.L) + "\" y=\"" + P(f.T) + "\" width=\"" + P(f.W - f.L - f.R) + "\" height=\"" +
                  P(f.H - f.T - f.B) + "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double d = f.lt0; d <= f.lt1 + 1e-9; ++d)
    for (double m : {1.0, 2.0, 5.0}) {
      const double t = m * std::pow(10.0, d);
      if (t > std::pow(10.0, f.lt1) * 1.0001) break;
      s += "<line x1=\"" + P(f.X(t)) + "\" y1=\"" + P(f.T) + "\" x2=\"" + P(f.X(t)) + "\" y2=\"" + P(f.H - f.B) +
           "\" stroke=\"#ddd\"/>\n";
      s += "<text x=\"" + P(f.X(t)) + "\" y=\"" + P(f.H - f.B + 18) + "\" text-anchor=\"middle\">" + Format("%g", t) +
           "</text>\n";
    }
  for (double d = f.le0; d <= f.le1 + 1e-9; ++d) {
    const double y = f.Y(std::pow(10.0, d));
    s += "<line x1=\"" + P(f.L) + "\" y1=\"" + P(y) + "\" x2=\"" + P(f.W - f.R) + "\" y2=\"" + P(y) +
         "\" stroke=\"#ddd\"/>\n";
    s += "<text x=\"" + P(f.L - 6) + "\" y=\"" + P(y + 4) + "\" text-anchor=\"end\">" + Format("%g", std::pow(10.0, d + 6)) + "</text>\n";  // in µV
  }
  s += "<text x=\"" + P((f.L + f.W - f.R) / 2) + "\" y=\"" + P(f.H - 18) +
       "\" text-anchor=\"middle\">wall time per reading, median (s)</text>\n";
  s += "<text transform=\"translate(22," + P((f.T + f.H - f.B) / 2) +
       ") rotate(-90)\" text-anchor=\"middle\">max error against the tight reference (µV)</text>\n";
  s += "<text x=\"" + P(f.L) + "\" y=\"24\" font-size=\"15\" font-weight=\"bold\">seedsim bench: time against error "
       "(Pareto front on median times)</text>\n";
  return s;
}

// The Pareto front as a staircase through the non-dominated rows.
std::string SvgFront(const Frame& f, const std::vector<Row>& rows) {
  std::vector<const Row*> front;
  for (const auto& r : rows)
    if (r.pareto) front.push_back(&r);
  if (front.empty()) return "";
  std::sort(front.begin(), front.end(), [](const Row* a, const Row* b) { return a->wall_s < b->wall_s; });
  std::string path = "M" + P(f.X(front[0]->wall_s)) + "," + P(f.Y(ErrOf(*front[0])));
  for (std::size_t i = 1; i < front.size(); ++i)
    path += " H" + P(f.X(front[i]->wall_s)) + " V" + P(f.Y(ErrOf(*front[i])));
  return "<path d=\"" + path + "\" fill=\"none\" stroke=\"#2a7\" stroke-width=\"2\" stroke-dasharray=\"6,3\"/>\n";
}

// Places each point's number where it overlaps nothing placed before
// (markers and labels), trying spots around the marker; defaults first.
struct Box {
  double x0, y0, x1, y1;
  double Overlap(const Box& o) const {
    return std::max(0.0, std::min(x1, o.x1) - std::max(x0, o.x0)) * std::max(0.0, std::min(y1, o.y1) - std::max(y0, o.y0));
  }
};

Box PlaceLabel(double x, double y, double w, std::vector<Box>& placed) {
  const double h = 12;
  std::vector<Box> spots;
  for (double d : {7.0, 15.0})
    for (auto [dx, dy] : std::vector<std::pair<double, double>>{{d, -d}, {d, d + h}, {-d - w, -d}, {-d - w, d + h},
                                                                 {d, h / 2}, {-d - w, h / 2}, {-w / 2, -d}, {-w / 2, d + h}})
      spots.push_back({x + dx, y + dy - h, x + dx + w, y + dy});
  Box best = spots.front();
  double best_overlap = 1e300;
  for (const Box& b : spots) {
    double overlap = 0;
    for (const Box& p : placed) overlap += b.Overlap(p);
    if (overlap < best_overlap) best = b, best_overlap = overlap;
    if (overlap == 0) break;
  }
  placed.push_back(best);
  return best;
}

std::string SvgPoints(const Frame& f, const std::vector<Row>& rows) {
  std::vector<std::size_t> order(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) order[i] = i;
  auto is_default = [&](std::size_t i) { return rows[i].knob.knob == "default"; };
  std::stable_partition(order.begin(), order.end(), is_default);
  std::vector<Box> placed;
  for (const auto& r : rows) {
    const double x = f.X(r.wall_s), y = f.Y(ErrOf(r)), m = r.knob.knob == "default" ? 8 : 5;
    placed.push_back({x - m, y - m, x + m, y + m});
  }
  std::string markers, labels;
  for (auto it = order.rbegin(); it != order.rend(); ++it) {  // defaults drawn last, on top
    const Row& r = rows[*it];
    markers += Marker(r.knob.method, f.X(r.wall_s), f.Y(ErrOf(r)), is_default(*it) ? 7 : 4.5, r.knob.changes_inputs, r.pareto);
  }
  for (std::size_t i : order) {
    const Row& r = rows[i];
    const std::string text = std::to_string(i + 1);
    const Box b = PlaceLabel(f.X(r.wall_s), f.Y(ErrOf(r)), 7.5 * double(text.size()), placed);
    labels += "<text x=\"" + P(b.x0) + "\" y=\"" + P(b.y1 - 1) + "\" font-size=\"12\"" +
              (is_default(i) ? " font-weight=\"bold\"" : "") + " fill=\"" + StyleOf(r.knob.method).colour + "\">" + text +
              "</text>\n";
  }
  return markers + labels;
}

// Legend: the methods' markers, then the numbered rows.
std::string SvgLegend(const Frame& f, const std::vector<Row>& rows) {
  const double x0 = f.W - f.R + 16;
  double y = f.T + 10;
  std::string s;
  for (const char* m : {"split", "shooting", "fixed_point"}) {
    s += Marker(m, x0 + 6, y, 5, false, false);
    s += "<text x=\"" + P(x0 + 18) + "\" y=\"" + P(y + 4) + "\" font-size=\"13\">" + m + "</text>\n";
    y += 19;
  }
  s += Marker("split", x0 + 6, y, 4.5, false, true);
  s += "<text x=\"" + P(x0 + 18) + "\" y=\"" + P(y + 4) + "\" font-size=\"13\">on the Pareto front (ring, dashed line)</text>\n";
  y += 19;
  s += Marker("split", x0 + 6, y, 4.5, true, false);
  s += "<text x=\"" + P(x0 + 18) + "\" y=\"" + P(y + 4) + "\" font-size=\"13\">† changes the inputs (not on a front)</text>\n";
  y += 19;
  s += "<text x=\"" + P(x0) + "\" y=\"" + P(y + 4) + "\" font-size=\"12\">bold: on the front; knobs are circuit.* unless named</text>\n";
  y += 26;
  for (std::size_t i = 0; i < rows.size(); ++i, y += 17) {
    const Row& r = rows[i];
    std::string knob = r.knob.knob.rfind("circuit.", 0) == 0 ? r.knob.knob.substr(8) : r.knob.knob;
    std::string label = std::to_string(i + 1) + " " + r.knob.method + ": " + knob +
                        (r.knob.value.empty() ? "" : " = " + r.knob.value) + (r.knob.changes_inputs ? " †" : "");
    if (label.size() > 54) label = label.substr(0, 53) + "…";
    s += "<text x=\"" + P(x0) + "\" y=\"" + P(y) + "\" font-size=\"12\"" +
         (r.pareto ? " font-weight=\"bold\"" : "") + " fill=\"" + StyleOf(r.knob.method).colour + "\">" + label +
         "</text>\n";
  }
  return s;
}

// A log–log scatter of median time against error with the Pareto front.
std::string ParetoSvg(const std::vector<Row>& rows) {
  const Frame f = FrameFor(rows);
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Format("%g", f.W) + "\" height=\"" +
                  Format("%g", f.H) + "\" font-family=\"sans-serif\" font-size=\"13\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += SvgAxes(f) + SvgFront(f, rows) + SvgPoints(f, rows) + SvgLegend(f, rows);
  s += "</svg>\n";
  return s;
}

std::string RowName(const Row& r) {
  return r.knob.method + ": " + r.knob.knob + (r.knob.value.empty() ? "" : " = " + r.knob.value);
}

std::string Csv(const std::vector<Row>& rows, const std::vector<bool>& front_points) {
  std::string csv =
      "knob,value,wall_s,time_points,error_v,shift_from_default_v,settled,headline_max_error_pct,pareto,"
      "method,circuit_s,first_repeat_wall_s,ac_points,error_median_v,fallbacks,pareto_by_time_points\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    csv += r.knob.knob + ",\"" + r.knob.value + "\"," + Format("%.6g", r.wall_s) + "," + Format("%.0f", r.time_points) +
           "," + Format("%.6g", r.error_v) + "," + Format("%.6g", r.shift_v) + "," + (r.settled ? "true" : "false") + "," +
           (std::isnan(r.headline_pct) ? "" : Format("%.4g", r.headline_pct)) + "," + (r.pareto ? "true" : "false") +
           "," + r.knob.method + "," + Format("%.6g", r.circuit_s) + "," + Format("%.6g", r.first_wall_s) + "," +
           Format("%.0f", r.ac_points) + "," + Format("%.6g", r.error_median_v) + "," + std::to_string(r.fallbacks) + "," +
           (front_points[i] ? "true" : "false") + "\n";
  }
  return csv;
}

std::string MdSettings(const BenchArgs& a, const BenchRun& run) {
  std::string md = std::string("Mode: ") + (a.quick ? "`--quick`" : "full") + ", " +
                   std::to_string(run.settings().size()) + " settings × " + std::to_string(run.knobs().size()) +
                   " rows × " + std::to_string(run.repeats()) + " interleaved repeats; base scene `" + a.scene_path +
                   "`. Settings (seed type, f, A, Γ, κ):";
  for (const auto& st : run.settings())
    md += Format(" #%.0f", double(st.seed_type)) + Format(" %g Hz", st.f_hz) + Format(" %g mm", st.amp_mm) +
          Format(" Γ %.2f", Gamma(st)) + Format(" %g g/cm²;", st.kappa);
  return md + "\n\n";
}

std::string MdExplain() {
  return "Each row is a reading method at its defaults with at most one knob changed (`split` is the default "
         "method, `shooting` the reference path, `fixed_point` the earlier one). *error* is the largest |reading − "
         "reference| over the settings (*median error*: the median), the reference being the same inputs read by "
         "shooting at tight numerics (limiter 1e-6, reltol 1e-7, tmax 0.1 ms, no coarse blocks, settle 1e-8 V). Rows "
         "marked † change the scene's inputs: they have their own reference, *shift* is how far their reading moves "
         "from the split default's, and they are left out of the Pareto front. *time* is one reading's wall time "
         "(force, sensors and circuit; *circuit*: that stage alone): each setting's median over the repeats, then the "
         "median over the settings. The repeats are interleaved (every repeat reads each setting with every row in "
         "turn). Each distinct numerics keeps its own pipeline, so engines are loaded, and the split front end's "
         "`.ac` computed, in the first repeat and reused after, as within a calibration grid (*first repeat*: the "
         "first repeat's median). *time points* are ngspice's accepted time steps per reading (all its transient "
         "runs), *.ac points* the split front end's frequency points. *fallbacks*: readings that left the row's "
         "method (the split reading's linearity guard). The headline is the calibration's max held-out error (% of "
         "reading) on a small grid (seed #1, f {9, 13} Hz, A {3, 5} mm, 5 κ, 3 repeats).\n\n";
}

std::string MdTable(const std::vector<Row>& rows) {
  std::string md = "| # | method | knob | value | time (s) | circuit (s) | first repeat (s) | time points | .ac points | "
                   "error (V) | median error (V) | shift (V) | fallbacks | headline (%) | Pareto |\n";
  md += "|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    md += "| " + std::to_string(i + 1) + " | " + r.knob.method + " | " + r.knob.knob + (r.knob.changes_inputs ? " †" : "") +
          " | " + r.knob.value + " | " + Format("%.4f", r.wall_s) + " | " + Format("%.4f", r.circuit_s) + " | " +
          Format("%.4f", r.first_wall_s) + " | " + Format("%.0f", r.time_points) + " | " + Format("%.0f", r.ac_points) + " | " +
          Format("%.2g", r.error_v) + (r.settled ? "" : " (unsettled)") + " | " + Format("%.2g", r.error_median_v) + " | " +
          (r.knob.changes_inputs ? Format("%.2g", r.shift_v) : "") + " | " + std::to_string(r.fallbacks) + " | " +
          (std::isnan(r.headline_pct) ? "" : Format("%.3f", r.headline_pct)) + " | " + (r.pareto ? "yes" : "") + " |\n";
  }
  return md;
}

std::string MdSpeedup(const Speedup& s) {
  return Format("**Split against shooting** (rows 1 and 2, both at their defaults, same run): median time per reading "
             "%.4f s", s.split_wall_s) + Format(" against %.4f s", s.shooting_wall_s) +
         Format(", median(shooting time)/median(split time) = **%.1f×**", s.ratio) +
         Format(" (per setting %.1f–", s.ratio_min) + Format("%.1f×)", s.ratio_max) +
         Format("; circuit stage alone %.4f s", s.split_circuit_s) + Format(" against %.4f s", s.shooting_circuit_s) +
         Format(" (%.1f×)", s.circuit_ratio) + Format(". Time points (median): split %.0f", s.split_points) +
         Format(", shooting %.0f", s.shooting_points) +
         Format(". The split default's first repeat, which computes each setting's front end (`.ac`), takes %.4f s "
             "(median).\n\n", s.split_first_wall_s);
}

// Whether row `i` is on the front, and if not which rows dominate it.
std::string MdFrontVerdict(const std::vector<Row>& rows, std::size_t i, double Row::*cost, const std::vector<bool>& on,
                           const std::string& by) {
  const Row& d = rows[i];
  std::string name = "The " + d.knob.method + " default (row " + std::to_string(i + 1) + ")";
  if (on[i]) return name + " is on the Pareto front by " + by + ": no other row is both cheaper and more accurate.\n";
  std::string md = name + " is **not** on the Pareto front by " + by + "; rows that dominate it:";
  for (std::size_t j = 0; j < rows.size(); ++j)
    if (j != i && !rows[j].knob.changes_inputs && rows[j].*cost <= d.*cost && rows[j].error_v <= d.error_v)
      md += " " + std::to_string(j + 1) + " (" + RowName(rows[j]) + Format(", %.3g", rows[j].*cost) +
            Format(" against %.3g", d.*cost) + Format("; error %.2g V", rows[j].error_v) + Format(" against %.2g V)", d.error_v);
  return md + ".\n";
}

std::string Markdown(const BenchArgs& a, const BenchRun& run, const std::vector<Row>& rows,
                     const std::vector<bool>& front_points) {
  const Row& def = rows[kSplitRow];
  std::string md = "# seedsim bench: run time against error of a reading\n\n" + MdSettings(a, run) + MdExplain();
  md += MdTable(rows) + "\n![time against error](pareto.svg)\n\n" + MdSpeedup(SplitSpeedup(rows));
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (rows[i].knob.knob == "before")
      md += "Split default against the previous release's settings (row " + std::to_string(i + 1) + "): " +
            Format("%.1f× the speed", rows[i].wall_s / def.wall_s) + Format(", error %.2g V", def.error_v) +
            Format(" against %.2g V.\n\n", rows[i].error_v);
  std::vector<bool> on_time(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) on_time[i] = rows[i].pareto;
  for (std::size_t i : {kSplitRow, kShootingRow}) {
    md += MdFrontVerdict(rows, i, &Row::wall_s, on_time, "median wall time") + "\n";
    md += MdFrontVerdict(rows, i, &Row::time_points, front_points, "time points") + "\n";
  }
  md += "Timings on a shared 2-core machine are noisy at the 10–20 % level even as medians, and a row's error is its "
        "worst over " + std::to_string(run.settings().size()) + " settings, so a row that dominates by less than that "
        "is within the noise. Time points do not count the split front end's `.ac` points or the FFTs, so they "
        "compare rows of one method better than the two methods.\n";
  return md;
}

nlohmann::json Json(const BenchArgs& a, const BenchRun& run, const std::vector<Row>& rows,
                    const std::vector<bool>& front_points) {
  const Speedup s = SplitSpeedup(rows);
  nlohmann::json j = {{"rows", nlohmann::json::array()}, {"default_on_pareto", rows[kSplitRow].pareto},
                      {"quick", a.quick}, {"out_dir", a.out_dir}};
  j["shooting_default_on_pareto"] = rows[kShootingRow].pareto;
  j["default_on_pareto_by_time_points"] = bool(front_points[kSplitRow]);
  j["split_speedup"] = s.ratio;
  j["split_speedup_min"] = s.ratio_min;
  j["split_speedup_max"] = s.ratio_max;
  AddVersionKeys(j);
  j["split_circuit_speedup"] = s.circuit_ratio;
  j["split_wall_s_median"] = s.split_wall_s;
  j["shooting_wall_s_median"] = s.shooting_wall_s;
  j["split_time_points_median"] = s.split_points;
  j["shooting_time_points_median"] = s.shooting_points;
  j["split_first_repeat_wall_s_median"] = s.split_first_wall_s;
  j["repeats"] = run.repeats();
  j["settings"] = nlohmann::json::array();
  for (const auto& st : run.settings())
    j["settings"].push_back({{"seed_type", st.seed_type}, {"f_hz", st.f_hz}, {"amp_mm", st.amp_mm},
                             {"gamma", Gamma(st)}, {"kappa_g_cm2", st.kappa}});
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    j["rows"].push_back({{"knob", r.knob.knob}, {"value", r.knob.value}, {"wall_s", r.wall_s},
                         {"time_points", r.time_points}, {"error_v", r.error_v}, {"shift_from_default_v", r.shift_v},
                         {"settled", r.settled}, {"pareto", r.pareto},
                         {"headline_max_error_pct", std::isnan(r.headline_pct) ? nlohmann::json() : nlohmann::json(r.headline_pct)},
                         {"method", r.knob.method}, {"circuit_s", r.circuit_s}, {"first_repeat_wall_s", r.first_wall_s},
                         {"ac_points", r.ac_points}, {"error_median_v", r.error_median_v}, {"fallbacks", r.fallbacks},
                         {"pareto_by_time_points", bool(front_points[i])}, {"setting_wall_s", r.setting_wall_s},
                         {"setting_time_points", r.setting_points}});
  }
  return j;
}

void RunBench(const BenchArgs& given) {
  if (given.out_dir.empty()) throw UsageError("bench needs --out DIR");
  BenchArgs a = given;
  if (a.scene_path.empty()) a.scene_path = circuit::DataPath("calibration/default.toml");
  calibration::CalibrationPlan plan;
  try {
    plan = calibration::LoadCalibrationPlan(a.scene_path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  try {  // written in place: only a new, empty or seedsim-written folder (pipeline/manifest.h)
    pipeline::ClaimOutputFolder(a.out_dir, {"bench.csv", "bench.md", "pareto.svg", "runs"}, "--out");
  } catch (const pipeline::OutputRefused& e) {
    throw OutputError(e.what());
  }
  const auto start = std::chrono::steady_clock::now();
  BenchRun run(a, plan);
  progress::Reporter report(CliProgress(), "bench", run.Units() + double(HeadlineCount(a, run.knobs())), "readings");
  run.Run(report);
  std::vector<Row> rows = run.Summarise();
  Headlines(a, plan, rows, report);
  report.Finish();
  const std::vector<bool> on_time = Front(rows, &Row::wall_s), on_points = Front(rows, &Row::time_points);
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i].pareto = on_time[i];

  fs::create_directories(a.out_dir);
  pipeline::WriteFileAtomically((fs::path(a.out_dir) / "bench.csv").string(), Csv(rows, on_points));
  pipeline::WriteFileAtomically((fs::path(a.out_dir) / "pareto.svg").string(), ParetoSvg(rows));
  pipeline::WriteFileAtomically((fs::path(a.out_dir) / "bench.md").string(), Markdown(a, run, rows, on_points));
  const Speedup s = SplitSpeedup(rows);
  std::fprintf(ResultStream(a.json),
               "seedsim bench: %zu rows × %zu settings in %.0f s; split %.1fx faster than shooting (median %.4f s "
               "against %.4f s; %.0f against %.0f time points); split default %s the Pareto front; %s\n",
               rows.size(), run.settings().size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), s.ratio,
               s.split_wall_s, s.shooting_wall_s, s.split_points, s.shooting_points,
               rows[kSplitRow].pareto ? "on" : "NOT on", (fs::path(a.out_dir) / "bench.md").c_str());
  if (a.json) std::printf("%s\n", Json(a, run, rows, on_points).dump().c_str());
}

}  // namespace

void AddBenchCommand(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app.add_subcommand("bench", "Run time against error of both reading methods and every accuracy knob");
  cmd->add_flag("--quick", args->quick, "two settings, the default rows and two split knobs, headline for the defaults (CI)");
  cmd->add_option("--out", args->out_dir, "output folder (bench.csv, bench.md, pareto.svg)")->required();
  cmd->add_option("--scene", args->scene_path,
                  "calibration scene giving sensors, circuit and noise (default: calibration/default.toml of the data folder)");
  cmd->add_option("--jobs", args->jobs, "worker threads for the calibration headline, 1..256 (default: all cores)")
      ->check(CLI::Range(1, 256));
  cmd->add_flag("--json", args->json, "print one JSON summary on standard output");
  cmd->callback([args] { RunBench(*args); });
}

}  // namespace seedsim::app
