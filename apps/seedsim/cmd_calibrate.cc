// `seedsim calibrate SCENE.toml --out DIR [--tables DIR] [--max-error PCT [--max-offgrid-error PCT]] [--jobs N] [--json]`
// and `seedsim measure ...`: the calibration job and one simulated reading
// inverted with the committed calibration.
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <memory>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/number_format.h"
#include "calibration/calibrate.h"
#include "circuit/data_dir.h"
#include "dem/reduced_model.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"

namespace seedsim::app {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxJobs = 256;

std::string ReadWhole(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

constexpr const char* kReducedParamsHelp =
    "reduced-model parameter file (default: models/reduced/params.json of the data folder); e.g. "
    "models/reduced/params_transfer.json, the model with the momentum transfer fitted at thick beds";

// --reduced-params: read-only, checked here so that a bad file is a usage
// error naming it before anything runs. Empty: the default.
std::string ReducedParamsArg(const std::string& path) {
  if (path.empty()) return path;
  try {
    dem::LoadReducedParams(path);
  } catch (const std::exception& e) {
    throw UsageError(std::string("--reduced-params: ") + e.what());
  }
  return path;
}

// The committed tables `calibrate --tables DIR` writes. DIR may hold other
// files (scenes); these five are overwritten only when DIR's manifest lists
// them (pipeline/manifest.h), i.e. seedsim wrote them.
const std::vector<std::string> kTableFiles = {"calibration.csv", "global.csv", "interpolation.csv", "errors.csv",
                                              "readings.csv"};

void CheckTables(const std::string& dir) {
  try {
    pipeline::CheckOwnedFiles(dir, kTableFiles, "--tables");
  } catch (const pipeline::OutputRefused& e) {
    throw OutputError(e.what());
  }
}

// Writes the tables as a set: all five are written aside first (a private
// folder in DIR), then renamed into place, then DIR's manifest.
void WriteTables(const std::string& report_dir, const std::string& dir) {
  CheckTables(dir);
  fs::create_directories(dir);
  std::string aside = (fs::path(dir) / ".seedsim-tables-XXXXXX").string();
  if (!::mkdtemp(aside.data())) throw OutputError("--tables: cannot write in '" + dir + "': " + std::strerror(errno));
  struct Cleanup {
    std::string p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{aside};
  for (const auto& f : kTableFiles) pipeline::WriteFileAtomically((fs::path(aside) / f).string(), ReadWhole(fs::path(report_dir) / f));
  std::vector<std::string> listed = pipeline::ManifestFiles(dir);
  for (const auto& f : kTableFiles) {
    fs::rename(fs::path(aside) / f, fs::path(dir) / f);
    listed.push_back(f);
  }
  pipeline::WriteManifest(dir, listed);
}

struct CalibrateArgs {
  std::string scene_path;
  std::string out_dir;
  std::string tables_dir;
  double max_error_pct = 0.0;
  bool max_error_given = false;
  double max_offgrid_error_pct = 0.0;  // a tighter bound for the off-grid settings (issue 10's 1.5 % aim)
  bool max_offgrid_error_given = false;
  int jobs = 0;
  CacheArgs cache;
  std::string reduced_params;  // reduced-model parameter file (default: the data folder's)
  bool jobs_given = false;
  bool json = false;
};

void RunCalibrate(const CalibrateArgs& a) {
  // Arguments first: a gate that cannot be met or read is a usage error.
  const bool gate = a.max_error_given;
  if (gate && !(std::isfinite(a.max_error_pct) && a.max_error_pct > 0.0))
    throw UsageError("--max-error must be a finite number > 0 (percent), got " + std::to_string(a.max_error_pct));
  if (a.max_offgrid_error_given && !gate) throw UsageError("--max-offgrid-error needs --max-error");
  if (a.max_offgrid_error_given && !(std::isfinite(a.max_offgrid_error_pct) && a.max_offgrid_error_pct > 0.0))
    throw UsageError("--max-offgrid-error must be a finite number > 0 (percent), got " +
                     std::to_string(a.max_offgrid_error_pct));
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  if (a.jobs_given && (a.jobs < 1 || a.jobs > kMaxJobs))
    throw UsageError("--jobs must be 1.." + std::to_string(kMaxJobs) + ", got " + std::to_string(a.jobs));
  if (const std::string why = pipeline::OutputParentProblem(fs::path(a.out_dir).lexically_normal().parent_path().string());
      !why.empty())
    throw OutputError("--out: " + why);
  if (!a.tables_dir.empty())
    if (const std::string why = pipeline::OutputParentProblem(a.tables_dir); !why.empty()) throw OutputError("--tables: " + why);
  if (!a.tables_dir.empty()) CheckTables(a.tables_dir);  // refused before the sweep, not after it
  calibration::CalibrationPlan plan;
  try {
    plan = calibration::LoadCalibrationPlan(a.scene_path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  std::unique_ptr<pipeline::OutputFolder> folder;
  try {
    folder = std::make_unique<pipeline::OutputFolder>(a.out_dir);
  } catch (const pipeline::OutputRefused& e) {
    throw OutputError(e.what());  // exit 3: a folder seedsim did not write is never replaced
  } catch (const std::filesystem::filesystem_error& e) {
    throw OutputError(std::string("--out: cannot write: ") + e.what());
  }
  calibration::CalibrateOptions o;
  // More workers than cores only share the cores (each holds an ngspice copy).
  o.jobs = a.jobs_given ? std::min(a.jobs, cores) : cores;
  if (a.jobs_given && a.jobs > cores)
    std::fprintf(stderr, "seedsim calibrate: --jobs %d capped at the %d cores of this machine\n", a.jobs, cores);
  o.cache_dir = a.cache.Dir();
  o.cache_max_mb = a.cache.MaxMb();
  o.reduced_params_path = ReducedParamsArg(a.reduced_params);
  o.on_progress = CliProgress();
  o.on_warning = [](const std::string& m) { std::fprintf(stderr, "seedsim calibrate: %s\n", m.c_str()); };
  std::fprintf(stderr, "seedsim calibrate: %s, %s\n", a.scene_path.c_str(), Plural(std::size_t(o.jobs), "worker").c_str());
  calibration::CalibrationResult r;
  try {
    r = calibration::Calibrate(plan, o);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  std::fprintf(stderr, "seedsim calibrate: %d of %zu readings reused from the cache (%s), %zu computed\n",
               r.readings_reused, r.readings.size(), a.cache.Dir().c_str(), r.readings.size() - std::size_t(r.readings_reused));
  // The report folder appears as a whole: written aside, then swapped in.
  calibration::WriteCalibrationOutputs(plan, r, folder->staging());
  folder->Commit();
  if (!a.tables_dir.empty()) WriteTables(a.out_dir, a.tables_dir);
  std::FILE* result = ResultStream(a.json);  // the final summary: stdout (stderr with --json)
  std::fprintf(result, "seedsim calibrate: headline error %.3f %% of reading (max), RMS %.3f %%; %zu readings in %.2f s; report %s\n",
               r.max_error_pct, r.rms_error_pct, r.readings.size(), r.wall_s, (fs::path(a.out_dir) / "report.md").c_str());
  std::fprintf(result, "seedsim calibrate: off grid (%zu adversarial settings): max error %.3f %% of reading (global model %.3f %%)\n",
               r.adversarial.size(), r.offgrid_max_error_pct, r.global_offgrid_max_error_pct);
  // The gate covers the on-grid headline and the off-grid settings (fixed and adversarial).
  // With --max-offgrid-error the off-grid settings must also meet that (tighter) bound.
  const bool offgrid_failed = a.max_offgrid_error_given && !(r.offgrid_max_error_pct <= a.max_offgrid_error_pct);
  const bool failed = gate && (!(r.gate_error_pct <= a.max_error_pct) || offgrid_failed);
  if (a.json) {
    std::ifstream in(fs::path(a.out_dir) / "summary.json");
    nlohmann::json j = nlohmann::json::parse(in);
    if (gate)
      j["gate"] = {{"max_error_pct", a.max_error_pct}, {"passed", !failed}, {"worst_error_pct", r.gate_error_pct},
                   {"on_grid_error_pct", r.max_error_pct}, {"offgrid_error_pct", r.offgrid_max_error_pct}};
    if (gate && a.max_offgrid_error_given) j["gate"]["max_offgrid_error_pct"] = a.max_offgrid_error_pct;
    j["readings_reused"] = r.readings_reused;
    std::printf("%s\n", j.dump().c_str());
  }
  if (failed) {
    if (!(r.gate_error_pct <= a.max_error_pct))
      std::fprintf(result, "seedsim calibrate: GATE FAILED: error %.3f %% > %.3f %% (on grid %.3f %%, off grid %.3f %%)\n",
                   r.gate_error_pct, a.max_error_pct, r.max_error_pct, r.offgrid_max_error_pct);
    if (offgrid_failed)
      std::fprintf(result, "seedsim calibrate: GATE FAILED: off grid %.3f %% > %.3f %% (--max-offgrid-error)\n",
                   r.offgrid_max_error_pct, a.max_offgrid_error_pct);
    SetExitCode(kGateFailed);
  } else if (gate) {
    std::fprintf(result, "seedsim calibrate: gate passed: %.3f %% <= %.3f %% (on grid %.3f %%, off grid %.3f %%)\n",
                 r.gate_error_pct, a.max_error_pct, r.max_error_pct, r.offgrid_max_error_pct);
    if (a.max_offgrid_error_given)
      std::fprintf(result, "seedsim calibrate: off-grid gate passed: %.3f %% <= %.3f %%\n", r.offgrid_max_error_pct,
                   a.max_offgrid_error_pct);
  }
}

struct MeasureArgs {
  int seed_type = 1;
  double freq_hz = 11, amp_mm = 4, sma = 1.0;
  std::uint64_t seed = 1;
  std::string calibration_dir;
  std::string scene_path;
  std::string force_model = "reduced";
  CacheArgs cache;
  std::string reduced_params;
  bool extrapolate = false;
  bool json = false;
};

// The largest κ a scene accepts (bed.sma_g_cm2), g/cm²: the force model is not
// defined beyond it.
constexpr double kSceneMaxSma = 3.0;

std::string Num(double v) { return base::FormatSignificant(v, 6); }

void RunMeasure(const MeasureArgs& a) {
  if (a.seed_type != 1 && a.seed_type != 2) throw UsageError("--seed-type must be 1 or 2");
  if (!(a.freq_hz > 0) || !(a.amp_mm > 0) || !(a.sma > 0)) throw UsageError("--freq-hz, --amp-mm and --sma-g-cm2 must be > 0");
  if (a.force_model != "full" && a.force_model != "reduced")
    throw UsageError("--force-model must be full or reduced, got \"" + a.force_model + "\"");
  const std::string dir = a.calibration_dir.empty() ? circuit::DataPath("calibration") : a.calibration_dir;
  const std::string scene_path = a.scene_path.empty() ? dir + "/default.toml" : a.scene_path;
  calibration::CommittedCalibration cal;
  try {
    cal = calibration::LoadCommittedCalibration(dir);
  } catch (const calibration::TableError& e) {
    throw InputError(e.what());
  }
  // κ outside the calibrated range cannot be measured: the estimate would be
  // clipped to the range (a meaningless "error"). Refused unless asked for,
  // and never beyond what the force model accepts.
  const std::string kappa_range = Num(cal.kappa_min) + "-" + Num(cal.kappa_max) + " g/cm2";
  if (a.sma > kSceneMaxSma)
    throw UsageError("--sma-g-cm2 " + Num(a.sma) + " is outside the calibrated range " + kappa_range +
                     " and above the force model's limit of " + Num(kSceneMaxSma) + " g/cm2");
  if ((a.sma < cal.kappa_min || a.sma > cal.kappa_max) && !a.extrapolate)
    throw UsageError("--sma-g-cm2 " + Num(a.sma) + " is outside the calibrated range " + kappa_range +
                     "; pass --extrapolate to simulate it anyway (the result is flagged)");
  scene::Scene s;
  try {
    s = scene::LoadScene(scene_path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  // The force model of this reading (the calibration itself stays as committed).
  s.force_model = a.force_model;
  const calibration::Reading wanted{a.seed_type, a.freq_hz, a.amp_mm, a.sma, 0, false, a.seed, a.seed + 1000003};
  pipeline::Pipeline::Options po;
  po.out_dir = "";
  po.cache_dir = a.cache.Dir();
  po.cache_max_mb = a.cache.MaxMb();
  po.reduced_params_path = ReducedParamsArg(a.reduced_params);
  if (a.force_model == "full") po.on_progress = CliProgress();  // the full DEM takes a while
  pipeline::Pipeline pipe(po);
  pipeline::PointResult p;
  try {
    p = pipe.Run(calibration::ReadingScene(s, wanted)).points.at(0);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  std::string model;
  std::vector<std::string> notes;
  if (a.freq_hz < cal.f_min || a.freq_hz > cal.f_max || a.amp_mm < cal.a_min || a.amp_mm > cal.a_max)
    notes.push_back("vibration setting outside the calibrated range (f " + std::to_string(cal.f_min) + "-" +
                    std::to_string(cal.f_max) + " Hz, A " + std::to_string(cal.a_min) + "-" + std::to_string(cal.a_max) + " mm)");
  if (a.sma < cal.kappa_min || a.sma > cal.kappa_max) notes.push_back("sma outside the calibrated range " + kappa_range);
  if (!p.in_validated_range) notes.push_back("force model: " + p.range_note);
  if (a.force_model == "full") {
    // The committed tables were built from readings of the reduced model's
    // expected force: where that is not validated, a full-DEM reading is
    // inverted through curves that do not hold for it.
    const dem::ReducedParams rp =
        dem::LoadReducedParams(a.reduced_params.empty() ? dem::DefaultReducedParamsPath() : a.reduced_params);
    const double w = rp.UnvalidatedWeight(a.seed_type, dem::Gamma(a.freq_hz, a.amp_mm * 1e-3), a.sma);
    if (w > dem::kUnvalidatedWeightFlag)
      notes.push_back("calibration: built from the reduced force model, whose parameter file marks this setting "
                      "unvalidated (thick bed at high Gamma): full-DEM readings may not invert within the gate here");
  }
  double estimate = NAN;
  try {
    estimate = cal.Estimate(a.seed_type, a.freq_hz, a.amp_mm, p.reading_v, &model);
  } catch (const std::domain_error& e) {
    notes.push_back(std::string("reading cannot be inverted: ") + e.what());
  }
  // The truth is the bed's actual mass per area (whole seeds), as in the calibration.
  const double truth = p.sma_bed_g_cm2 > 0 ? p.sma_bed_g_cm2 : a.sma;
  const double error_pct = (estimate - truth) / truth * 100.0;
  for (const auto& n : notes) std::fprintf(stderr, "seedsim measure: note: %s\n", n.c_str());
  std::fprintf(ResultStream(a.json),
               "seedsim measure: reading %.6f V -> sma %.4f g/cm2 (true %.4f: the bed's whole seeds for the requested "
               "%.4f; error %.3f %%, %s model, %s force model)\n",
               p.reading_v, estimate, truth, a.sma, error_pct, model.c_str(), a.force_model.c_str());
  if (a.json) {
    nlohmann::json j = {{"reading_v", p.reading_v}, {"sma_estimate_g_cm2", estimate}, {"sma_true_g_cm2", truth}, {"sma_requested_g_cm2", a.sma},
                        {"error_pct", error_pct}, {"calibration_model", model}, {"in_calibrated_range", notes.empty()},
                        {"notes", notes}, {"seed", a.seed}, {"settled", p.settled}, {"force_model", a.force_model},
                        {"gamma", calibration::PeakAcceleration(a.freq_hz, a.amp_mm)},
                        {"average_cycles", p.average_cycles}, {"average_s", p.average_s},
                        {"averaging", p.averaging}, {"reading_scatter_rel", p.reading_scatter_rel},
                        {"scatter_budget_rel", p.scatter_budget_rel}, {"budget_met", p.scatter_cycles > 0 ? nlohmann::json(p.budget_met) : nlohmann::json(nullptr)},  // null: not estimated
                        {"average_cycles_for_budget", p.average_cycles_for_budget},
                        {"average_s_for_budget", p.average_s_for_budget},
                        {"reading_path", p.reading_path}};
    if (!p.reading_path_note.empty()) j["reading_path_note"] = p.reading_path_note;
    AddVersionKeys(j);
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand("calibrate", "Sweep f, A, kappa; fit calibration curves; error tables and report");
  cmd->add_option("scene", args->scene_path, "calibration scene (TOML with a [calibration] table)")->required();
  cmd->add_option("--out", args->out_dir, "report folder")->required();
  cmd->add_option("--tables", args->tables_dir, "also copy the CSV tables here (e.g. calibration/)");
  cmd->add_option("--max-error", args->max_error_pct, "gate: exit 5 if the headline error exceeds PCT (%, finite, > 0)");
  cmd->add_option("--max-offgrid-error", args->max_offgrid_error_pct,
                  "gate (with --max-error): exit 5 also if the worst off-grid setting exceeds PCT (%, finite, > 0)");
  cmd->add_option("--jobs", args->jobs, "worker threads, 1..256, at most the cores (default: all cores)");
  cmd->add_option("--reduced-params", args->reduced_params, kReducedParamsHelp);
  AddCacheOptions(cmd, args->cache);
  cmd->add_flag("--json", args->json, "print summary.json on standard output");
  cmd->callback([args, cmd] {
    args->max_error_given = cmd->count("--max-error") > 0;
    args->max_offgrid_error_given = cmd->count("--max-offgrid-error") > 0;
    args->jobs_given = cmd->count("--jobs") > 0;
    RunCalibrate(*args);
  });

  auto m = std::make_shared<MeasureArgs>();
  CLI::App* mc = app.add_subcommand("measure", "Simulate one reading and estimate kappa from the committed calibration");
  mc->add_option("--seed-type", m->seed_type, "seed type 1 or 2")->capture_default_str();
  mc->add_option("--freq-hz", m->freq_hz, "vibration frequency, Hz")->required();
  mc->add_option("--amp-mm", m->amp_mm, "vibration amplitude, mm")->required();
  mc->add_option("--sma-g-cm2", m->sma, "true seed mass per unit area, g/cm2")->required();
  mc->add_option("--seed", m->seed, "force and noise seed")->capture_default_str();
  mc->add_option("--calibration", m->calibration_dir, "folder of the calibration tables (default: calibration/)");
  mc->add_option("--scene", m->scene_path, "scene giving sensors and circuit (default: the calibration scene)");
  mc->add_option("--force-model", m->force_model, "force model of the reading: reduced (default) or full (the DEM)")
      ->capture_default_str();
  AddCacheOptions(mc, m->cache);
  mc->add_option("--reduced-params", m->reduced_params, kReducedParamsHelp);
  mc->add_flag("--extrapolate", m->extrapolate,
               "allow a true sma outside the calibrated range (up to 3 g/cm2; flagged in the output)");
  mc->add_flag("--json", m->json, "print one JSON object on standard output");
  mc->callback([m] { RunMeasure(*m); });
}

}  // namespace seedsim::app
