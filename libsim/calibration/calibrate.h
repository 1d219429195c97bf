// seedsim::calibration::Calibrate — the calibration job: a sweep over seed
// type × f × A × κ with repeats, fitted curves per setting and a global model,
// errors on held-out repeats, and the files of a calibration report.
//
// Randomness: every reading's force and noise seeds are drawn from
// (master_seed, point index), so results do not depend on the number of
// workers or their order. Each worker thread owns its own pipeline and
// ngspice engine (a private copy of libngspice).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <seedsim/calibration/fit.h>
#include <seedsim/calibration/interp.h>
#include <seedsim/progress/progress.h>
#include <seedsim/scene/scene.h>

namespace seedsim::calibration {

struct CalibrationPlan {
  scene::Scene base;                         // sensors, circuit, force model, ... (κ list = the κ grid)
  std::vector<int> seed_types = {1, 2};
  std::vector<double> freqs_hz = {9, 10, 11, 12, 13};
  std::vector<double> amps_mm = {3, 4, 5};
  int repeats = 3;                           // independent force/noise seeds per point
  int fit_repeats = 2;                       // repeats 0..fit_repeats-1 fit; the rest are held out
  std::uint64_t master_seed = 20261212;
  // Off-grid settings (f, A) evaluated with the global model, one pair per index.
  std::vector<double> offgrid_freqs_hz = {9.5, 12.5};
  std::vector<double> offgrid_amps_mm = {3.5, 4.5};
  double band_level = 0.95;
  // Adversarial off-grid validation: per seed type (with >= 3 settings), the
  // settings where the curve interpolation's own error estimate is largest
  // (its local maxima on a mesh of adversarial_mesh × adversarial_mesh points
  // over the calibrated f × A rectangle, at least adversarial_spacing of the
  // rectangle's side apart), read at the held-out repeats and every κ.
  int adversarial_settings = 4;
  int adversarial_mesh = 41;
  double adversarial_spacing = 0.2;
};

// Reads a calibration scene: a scene file with an extra [calibration] table
// (keys documented in scenes/README.md). Throws scene::SceneError.
CalibrationPlan LoadCalibrationPlan(const std::string& path);

struct Reading {
  int seed_type;
  double f_hz, amp_mm, kappa;
  int repeat;
  bool offgrid;
  std::uint64_t force_seed, noise_seed;
  double reading_v = 0.0;
  bool settled = false;
  std::string reading_path;              // "split" or "shooting" (pipeline::PointResult::reading_path)
  bool force_in_validated_range = true;  // the force model's own validity flag
  bool adversarial = false;              // an adversarial off-grid setting (offgrid is true too)
  // The bed's actual seed mass per unit area (whole seeds), g/cm², from the
  // reading (pipeline::PointResult::sma_bed_g_cm2); 0 until read. `kappa` is
  // the requested value; the two differ by the rounding to whole seeds.
  double kappa_bed = 0.0;
  // The truth this reading is fitted and judged against: the bed's actual
  // mass per area once known, else the requested κ.
  double TrueKappa() const { return kappa_bed > 0 ? kappa_bed : kappa; }
  int average_cycles = 0;                // cycles the reading averaged (circuit.averaging)
  // On grid: the cycle scatter of a pilot force record at this reading's
  // setting, κ and force seed (Pipeline::PilotScatter); pilot_cycles = 0: none.
  int pilot_cycles = 0;
  double pilot_cycle_scatter_rel = 0.0, pilot_lag1_correlation = 0.0;
};

// The scene of one reading: `base` (sensors, circuit, force model) at the
// reading's setting and seeds, with the reading as its only output.
scene::Scene ReadingScene(const scene::Scene& base, const Reading& r);

struct SettingFit {
  int seed_type;
  double f_hz, amp_mm;
  ModelChoice model;
  double max_error_pct = 0.0, rms_error_pct = 0.0;  // % of reading, held-out repeats
  double max_error_fs_pct = 0.0;                    // % of full scale (κ_max)
};

struct PointError {
  Reading reading;
  double kappa_hat = 0.0;        // from the setting's curve (on grid) or the global model (off grid)
  // κ below is the bed's actual mass per area, Reading::TrueKappa().
  double error_pct = 0.0;        // (κ̂ − κ)/κ × 100, % of reading
  double error_fs_pct = 0.0;     // (κ̂ − κ)/κ_max × 100, % of full scale
  std::string model;             // "setting", "global" (the global (f, A) model) or "interp" (curve interpolation)
};

// An adversarial off-grid setting: where the interpolation's error estimate
// peaks, with the errors of the readings made there.
struct AdversarialSetting {
  int seed_type = 1;
  double f_hz = 0, amp_mm = 0, gamma = 0;
  double estimate_pct = 0;         // the interpolation's error estimate (1 sd, % of reading, worst κ)
  double max_error_pct = 0;        // interpolation, held-out readings, % of reading
  double global_max_error_pct = 0; // the global (f, A) model on the same readings
};

// How long a reading must average at one calibrated setting to meet the
// scatter budget (circuit.scatter_budget_rel): the cycle scatter of pilot
// force records (Pipeline::PilotScatter, one per repeat's force seed) pooled
// per κ, at the κ that needs the most cycles.
struct SettingAveraging {
  int seed_type = 1;
  double f_hz = 0, amp_mm = 0, gamma = 0;
  double kappa_g_cm2 = 0;          // the κ needing the most cycles
  int pilot_records = 0;           // pooled at that κ
  int pilot_cycles = 0;            // whole cycles per record
  double cycle_scatter_rel = 0;    // pooled: √(mean of the records' squares)
  double lag1_correlation = 0;     // pooled: mean of the records'
  double fixed_scatter_rel = 0;    // 1 σ at the scene's circuit.average_cycles
  int cycles_for_budget = 0;       // the fewest cycles meeting the budget (at most 4096)
  double seconds_for_budget = 0;
  int min_cycles_for_budget = 0;   // over the setting's κ
  int readings_cycles_min = 0, readings_cycles_max = 0;  // what the setting's readings averaged
  // Scatter of an n-cycle reading (1 σ, relative) from the pooled estimate.
  double RelativeScatter(int n_cycles) const;
};

struct CalibrationResult {
  std::vector<Reading> readings;
  std::vector<SettingFit> fits;
  std::vector<GlobalModel> global;       // one per seed type, in plan order
  std::vector<PointError> errors;        // held-out repeats on grid + off-grid points
  double max_error_pct = 0.0, rms_error_pct = 0.0;      // on-grid held-out, % of reading (the headline)
  double max_error_fs_pct = 0.0, rms_error_fs_pct = 0.0;
  double offgrid_max_error_pct = 0.0, offgrid_rms_error_pct = 0.0;
  double global_max_error_pct = 0.0;     // global model on the on-grid held-out repeats
  // Off grid: offgrid_* above are the model `seedsim measure` uses there (the
  // curve interpolation when there is one, else the global model), over the
  // fixed and the adversarial off-grid settings; these are the global model's.
  double global_offgrid_max_error_pct = 0.0, global_offgrid_rms_error_pct = 0.0;
  std::vector<CurveInterpolator> interp;          // per seed type (plan order); empty() with < 3 settings
  std::vector<AdversarialSetting> adversarial;
  double adversarial_max_error_pct = 0.0;         // interpolation at the adversarial settings
  std::vector<SettingAveraging> averaging;        // per on-grid setting, in fit order
  double scatter_budget_rel = 0.003;              // the scene's circuit.scatter_budget_rel
  // What `--max-error` gates: the larger of the on-grid headline and the off-grid error.
  double gate_error_pct = 0.0;
  double wall_s = 0.0;
  int jobs = 1;
  // Readings whose circuit result came from the cache (e.g. finished by an
  // earlier, interrupted run with the same cache): not recomputed.
  int readings_reused = 0;
};

struct CalibrateOptions {
  int jobs = 2;                    // worker threads
  std::string cache_dir = ".seedsim-cache";   // empty: no cache
  std::optional<double> cache_max_mb;        // cap, MB (pipeline::Pipeline::Options::cache_max_mb)
  std::string reduced_params_path;           // pipeline::Pipeline::Options::reduced_params_path (empty: default)
  // Progress of the sweep ("calibrate", one unit per reading), called from the
  // worker threads (never concurrently). Empty: no progress.
  progress::Callback on_progress;
  // Warnings, one line each, from the calling thread: an outlier (a held-out
  // reading inverted more than 10 % off its κ). Empty: sent to the log sink
  // (base/log.h). The pipelines' own warnings always go to the log sink.
  std::function<void(const std::string&)> on_warning;
};

CalibrationResult Calibrate(const CalibrationPlan& plan, const CalibrateOptions& options);

// The headline measurement error's definition, as written into the report.
extern const char* const kErrorDefinition;

// Writes calibration.csv, errors.csv, readings.csv, global.csv,
// summary.json, report.md and SVG plots into dir.
void WriteCalibrationOutputs(const CalibrationPlan& plan, const CalibrationResult& result, const std::string& dir);

// The committed calibration (calibration/calibration.csv and global.csv),
// for `seedsim measure`.
struct CommittedCalibration {
  struct Curve {
    int seed_type;
    double f_hz, amp_mm;
    int degree;
    std::vector<double> coef;
  };
  std::vector<Curve> curves;
  std::vector<std::pair<int, GlobalModel>> global;  // per seed type
  std::vector<std::pair<int, CurveInterpolator>> interp;  // per seed type (interpolation.csv; may be absent)
  double kappa_min = 0.2, kappa_max = 1.8, f_min = 9, f_max = 13, a_min = 3, a_max = 5;
  // κ̂ for a reading: the setting's own curve on a grid point, else the curve
  // interpolation ("interp") when interpolation.csv was read, else the global model.
  double Estimate(int seed_type, double f_hz, double amp_mm, double reading_v, std::string* model_used) const;
};
// Reads dir/calibration.csv, dir/global.csv and, when present,
// dir/interpolation.csv (regular files, <= 16 MiB).
// Throws TableError (below) for a missing or malformed table.
CommittedCalibration LoadCommittedCalibration(const std::string& dir);
// The same on the files' text; the names are used in errors. An empty
// interpolation_csv means none (off grid: the global model).
CommittedCalibration ParseCommittedCalibration(const std::string& calibration_csv, const std::string& global_csv,
                                               const std::string& calibration_name = "calibration.csv",
                                               const std::string& global_name = "global.csv",
                                               const std::string& interpolation_csv = "",
                                               const std::string& interpolation_name = "interpolation.csv");

// The fit of one calibrated setting as Calibrate makes it: ChooseModel on the
// readings of (seed_type, f_hz, amp_mm) on grid with repeat < fit_repeats,
// reading against Reading::TrueKappa() (the caller checks there are enough).
ModelChoice FitSetting(const std::vector<Reading>& readings, int seed_type, double f_hz, double amp_mm, int fit_repeats);

// A calibration report's readings.csv and averaging.csv read back (the
// columns WriteCalibrationOutputs writes; `name` is used in errors). Throw
// TableError naming the file, line and column.
std::vector<Reading> ParseReadingsCsv(const std::string& text, const std::string& name = "readings.csv");
std::vector<SettingAveraging> ParseAveragingCsv(const std::string& text, const std::string& name = "averaging.csv");
// A table file's text (a regular file of at most 16 MiB); throws TableError.
std::string ReadTableFile(const std::string& path);

// A missing or malformed calibration table: the message names the file, the
// line (1-based; 0 when the whole file is at fault) and the column.
class TableError : public std::runtime_error {
 public:
  TableError(const std::string& file, int line, const std::string& column, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& column() const { return column_; }

 private:
  std::string file_;
  int line_;
  std::string column_;
};

}  // namespace seedsim::calibration
