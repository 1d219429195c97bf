// seedsim::budget — the uncertainty budget (JCGM 100) of the measured seed
// mass per unit area κ̂, per operating setting (seed type, f, A) and per κ.
//
// Inputs and where each comes from (no fit, inversion or statistics routine
// of its own: the calibration's, the pipeline's and the Monte Carlo's):
//   calibration curve   the setting's fitted curve (calibration::FitSetting on
//                       the report's readings.csv, checked against its
//                       calibration.csv): the prediction band's standard
//                       uncertainty of a reading, ν = n − p;
//   interpolation       off grid only: the curve interpolation's own error
//                       estimate (CurveInterpolator::ErrorEstimatePct), 1 sd;
//   sensor noise        repeatability of readings at the averaging time that
//                       differ only in their sensor-noise seed (Type A, ν = N − 1);
//   bed fluctuation     the bed's cycle-to-cycle scatter at the cycles the
//                       reading averages (the calibration report's averaging
//                       study, averaging.csv, SettingAveraging::RelativeScatter);
//   part tolerances     per mode (nominal tables / after factory calibration):
//                       a Monte Carlo run's summary.json, either the Monte
//                       Carlo standard deviation of the signed error at its GUM
//                       point with its sensor-noise repeatability taken out
//                       (ν = samples − 1), or the GUM's Type B rows (ν = ∞);
//   supply              the bench's supply source altered by ± its tolerance
//                       (circuit.params), the sensitivity by central difference
//                       (same force and noise seeds), u from the scene's
//                       tolerance and distribution (ν = ∞);
//   temperature         readings at the ends of the scene's operating range
//                       (circuit.temperature_c), the sensitivity by their
//                       difference, T uniform over the range (ν = ∞); without
//                       a range, "not evaluated";
//   numerical error     the reading's numerical error from the benchmark
//                       figure in the scene (a half-width, rectangular, ν = ∞).
// Every contribution is |c_i| u_i in % of κ; u_c² = Σ contributions²; ν_eff by
// Welch–Satterthwaite; k = t_p(ν_eff) with p = 95.45 %, which is 2 for large ν
// (JCGM 100 G.6.6); U = k u_c, against the specification.
//
// Thread-safety: LoadBudgetPlan and the pure functions are reentrant;
// ComputeBudget runs its own worker threads, each with its own pipeline.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "progress/progress.h"
#include "scene/scene.h"

namespace seedsim::budget {

struct Setting {
  int seed_type = 1;
  double f_hz = 11, amp_mm = 4;
};

// The supply: the bench's voltage source `element` at nominal_v, toleranced
// ± tolerance_rel (nominal tables) and ± factory_tolerance_rel (what is left
// after factory calibration, which calibrates a static supply error out).
struct SupplyInput {
  bool given = false;
  std::string element = "vdd";
  double nominal_v = 5.0;
  double tolerance_rel = 0.0;
  double factory_tolerance_rel = 0.0;
  std::string dist = "uniform";   // "uniform" (u = tol/√3) or "normal" (u = tol/2, tol a 2 σ bound)
  std::string source;             // where the tolerance comes from (a data sheet)
  double step_rel = 0.0;          // the ± step of the sensitivity runs, relative (0: tolerance_rel)
};

// The operating temperature range: the readings are repeated at min_c and
// max_c (circuit.temperature_c, ngspice's .temp: every part's temperature
// model in the netlists), the sensitivity by their difference, and the
// temperature is taken uniform over [min_c, max_c] around the calibration's
// circuit temperature (the scene's circuit.temperature_c): u = |c| times the
// RMS deviation from it, which includes the offset of a range not centred on it.
struct TemperatureInput {
  bool given = false;
  double min_c = 0, max_c = 40;
  std::string source;
};

struct BudgetPlan {
  scene::Scene base;                   // the instrument (sensors, circuit, force model); [budget] below
  std::string calibration_dir;         // resolved: readings.csv, calibration.csv, global.csv, interpolation.csv
  std::string calibration_label;       // as written in the scene
  std::string averaging_csv;           // resolved (default <calibration_dir>/averaging.csv)
  int fit_repeats = 2;                 // the calibration's fitting repeats
  // Settings: every (seed type, f, A) of the product; empty lists: the
  // calibration grid (from calibration.csv).
  std::vector<int> seed_types;
  std::vector<double> freqs_hz, amps_mm;
  std::vector<double> kappas = {0.2, 1.0, 1.8};  // g/cm²
  double averaging_time_s = 2.0;       // the reading's averaging time, s (cycles = ceil(T f))
  double spec_pct = 3.5;               // expanded uncertainty allowed, % of κ
  int noise_repeats = 4;               // readings per point for the noise repeatability (>= 2)
  std::uint64_t force_seed = 20261220; // force and noise seeds derive from it
  std::vector<std::string> modes = {"factory", "nominal"};
  // Part tolerances: a Monte Carlo summary.json (resolved; empty: not evaluated).
  std::string montecarlo_summary, montecarlo_label;
  std::string tolerance_source = "monte_carlo";  // or "gum"
  SupplyInput supply;
  TemperatureInput temperature;
  double numerical_error_v = 0.0;      // half-width of the reading's numerical error, V (0: not evaluated)
  std::string numerical_source;
  std::vector<Setting> Settings(const calibration::CommittedCalibration& cal) const;
};

// Reads a budget scene: an ordinary scene with a [budget] table (keys in
// scenes/README.md, "Uncertainty budget"). Throws scene::SceneError naming
// the file, line and key.
BudgetPlan LoadBudgetPlan(const std::string& path);

// One row of a budget.
struct Row {
  std::string key;                 // "curve", "interp", "noise", "bed", "tolerance", "supply", "temperature", "numerical"
  std::string input;               // what the row is, for tables
  bool evaluated = true;           // false: not evaluated (note says why); adds nothing
  double u = 0;                    // standard uncertainty of the input, in u_unit
  std::string u_unit;              // "V", "% of kappa", ...
  double c = 0;                    // sensitivity: % of κ per u_unit
  std::string c_unit;
  double contribution_pct = 0;     // |c| u, % of κ
  double dof = std::numeric_limits<double>::infinity();
  std::string note;                // source of the figure
};

struct Combined {
  double u_c_pct = 0;              // √Σ contribution², % of κ
  double nu_eff = std::numeric_limits<double>::infinity();
  double k = 2;                    // t_p(ν_eff), p = 95.45 %
  double U_pct = 0;                // k u_c
  std::string dominant;            // key of the largest contribution
};
// Combines evaluated rows (pure).
Combined Combine(const std::vector<Row>& rows);
// k for ν_eff: t_p(ν) with p = 95.45 % (2.00 for ν = ∞; JCGM 100 Table G.2).
double CoverageFactor(double nu_eff);

// The raw figures of one (setting, κ) from which its rows follow at any
// averaging (cycles): what ComputeBudget measured and read.
struct PointInputs {
  Setting setting;
  bool on_grid = true;
  double kappa = 1.0, kappa_bed = 1.0;      // requested and the bed's whole seeds, g/cm²
  double slope_v_per_kappa = 0;              // g'(κ_bed), V per g/cm²
  double seed_signal_v = 0;                  // g(κ_bed) − g(0), V
  double curve_u_v = 0, curve_dof = 0;       // prediction band, 1 sd, V
  double interp_pct = 0, interp_dof = 0;     // off grid
  double noise_u_v = 0;                      // sd of the noise repeats at `cycles`
  int noise_dof = 0;
  int cycles = 0;                            // the cycles the readings averaged
  bool have_averaging = false;
  calibration::SettingAveraging averaging;   // the averaging study's row of the setting
  double supply_c_v_per_v = 0;               // d reading / d VDD
  double supply_u_v[2] = {0, 0};             // u(VDD) per mode (factory, nominal), V
  bool supply_evaluated = false;
  double tolerance_pct[2] = {0, 0};          // per mode (factory, nominal), % of κ
  double tolerance_dof[2] = {0, 0};
  bool tolerance_evaluated[2] = {false, false};
  std::string tolerance_note[2];
  bool temperature_evaluated = false;
  double temperature_c_v_per_k = 0;          // d reading / d T
  double temperature_u_k = 0;                // RMS deviation of T from the calibration's, K
  double numerical_u_v = 0;
  std::string numerical_note, supply_note, temperature_note;
};
// The rows at `cycles` averaged cycles (noise scaled by √(cycles_measured /
// cycles), the bed's scatter from the averaging study) for mode index m
// (0 factory, 1 nominal). Pure.
std::vector<Row> RowsAt(const PointInputs& in, int cycles, int mode);

struct PointBudget {
  PointInputs inputs;
  std::string mode;                // "factory" or "nominal"
  std::vector<Row> rows;
  Combined combined;
};

struct SettingBudget {
  Setting setting;
  bool on_grid = true;
  int cycles = 0;                  // the readings' averaged cycles
  std::string mode;
  std::vector<PointBudget> points; // per κ
  double worst_U_pct = 0;          // over κ
  double worst_kappa = 0;
  std::string dominant;            // at the worst κ
  // The shortest averaging time whose expanded uncertainty meets the spec at
  // every κ (searched over 1..4096 cycles); NaN: not reachable (floor_U_pct,
  // the expanded uncertainty with noise and bed terms at 4096 cycles, is above it).
  double time_for_spec_s = 0;
  int cycles_for_spec = 0;
  double floor_U_pct = 0;
};

struct BudgetOptions {
  int jobs = 2;                                // worker threads, each with its own pipeline
  std::string cache_dir = ".seedsim-cache";    // empty: no cache
  std::optional<double> cache_max_mb;
  progress::Callback on_progress;              // "budget", one unit per reading; from worker threads (never concurrently)
};

struct BudgetResult {
  std::vector<SettingBudget> settings;         // per mode, per setting
  int readings = 0;
  double wall_s = 0;
  double worst_U_pct[2] = {0, 0};              // per mode (factory, nominal)
};

// Reads the calibration, averaging study and Monte Carlo summary, runs the
// readings (noise repeats and the supply steps) and builds every budget.
// Throws scene::SceneError or calibration::TableError for bad inputs.
BudgetResult ComputeBudget(const BudgetPlan& plan, const BudgetOptions& options);

// The part-tolerance figure of mode ("factory" / "nominal") from a Monte
// Carlo summary.json's text: % of κ, its ν and the note. Throws
// calibration::TableError (file, line 0, the JSON key) for a bad summary.
struct ToleranceFigure {
  bool evaluated = false;
  double u_pct = 0, dof = 0;
  std::string note;
};
//
// `counted_elsewhere`: inputs the budget has rows of its own for (the
// supply): with source "gum" their rows are left out; with "monte_carlo"
// their GUM rows (the linear estimate of what they add to the sample sd) are
// taken out of the sd in quadrature, so no input is counted twice.
ToleranceFigure ToleranceFromSummary(const std::string& json_text, const std::string& name, const std::string& mode,
                                     const std::string& source, const std::vector<std::string>& counted_elsewhere = {});

}  // namespace seedsim::budget
