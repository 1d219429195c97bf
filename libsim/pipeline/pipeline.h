// seedsim::pipeline — runs a scene: force → sensors → circuit → measurement
// → outputs, doing only the stages the requested outputs need and reusing
// cached results (force waveforms in dem::ForceCache, circuit results in
// ContentCache), both keyed by content hashes of every input.
//
// Untrusted scenes stay data: the bench netlist is confined and read as a
// circuit only (circuit/netlist_check.h), circuit.params names must be
// instances of the loaded circuit, and a convergence failure goes through a
// recovery ladder before it is reported (scenes/README.md).
//
// Thread-safety: a Pipeline is used from one thread; it owns its ngspice
// engine (a private copy of libngspice).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <seedsim/analysis/scatter.h>
#include <seedsim/dem/force_model.h>
#include <seedsim/pipeline/manifest.h>
#include <seedsim/progress/progress.h>
#include <seedsim/scene/scene.h>

namespace seedsim::pipeline {

// What a stage did for a point. StageStatusName gives the spelling of the
// JSON outputs: "computed", "reused" or "skipped".
enum class StageStatus { kComputed, kReused, kSkipped };
const char* StageStatusName(StageStatus status);

struct StageRecord {
  std::string stage;   // "force", "sensors", "circuit", "measurement", "outputs"
  StageStatus status = StageStatus::kSkipped;
  double wall_s = 0.0;
  std::string key;     // content hash (cached stages)
};

// The sensor outputs against the front-end's rails (both sensors, before
// clipping), V; a clipped sensor makes the reading unreliable and adds a warning.
struct SensorMargins {
  double min_v = 0.0, max_v = 0.0;
  double margin_low_v = 0.0, margin_high_v = 0.0;
  long clipped_samples = 0;
};

// Phase of the seed force's fundamental against the inertia force's, and
// the inertia residue after the difference amplifier.
struct SpectraFigures {
  double psi_deg = 0.0;
  double residual_inertia_v = 0.0;    // amplitude at f in the diff-amp output, inertia-only drive
  double seed_signal_v = 0.0;         // amplitude at f in the diff-amp output from the seeds
  double residual_inertia_rel = 0.0;  // residual / seed signal
};

struct PointResult {
  double sma_g_cm2 = 0.0;
  // Whether the measurement ran (outputs.reading): reading_v is then the
  // chain's reading, V. (A flag rather than std::optional: reading_v is read
  // by calibration, Monte Carlo and the benches as a number.)
  bool has_reading = false;
  double reading_v = 0.0;
  bool settled = false;
  int cycles_simulated = 0;
  long time_points = 0;           // ngspice time points the reading took (all its runs)
  long ac_points = 0;             // split readings: the front end's .ac frequency points
  // How the reading was computed: "split", "shooting" or "fixed_point"
  // (scene key circuit.reading_method); a split reading that fell back to
  // shooting says why in reading_path_note (the linearity guard, a bench
  // without a split description, node waveforms or spectra requested).
  std::string reading_path;
  std::string reading_path_note;
  double guard_margin_v = 0.0;    // split readings: least margin of a stage 1-3 output to its rails, V
  double reading_error_estimate_v = 0.0;  // the reading's own estimate of its remaining error, V
  double weight_n = 0.0;          // seeds carried by sensor 1, N
  // The bed's actual seed mass per unit area, g/cm²: whole seeds (seed_count ×
  // seed mass over the patch), so it differs from the requested sma_g_cm2 by
  // the rounding to whole seeds (up to ±1.5 % on thin beds). It is what the
  // instrument weighs, and the truth that calibration errors are taken against.
  double sma_bed_g_cm2 = 0.0;
  double mean_force_n = 0.0;      // mean seed force on sensor 1 over whole cycles, N
  int seed_count = 0;             // seeds in the DEM / reduced-model patch
  bool in_validated_range = true;
  std::string range_note;
  // With the circuit stage: the sensors against the front-end's rails.
  std::optional<SensorMargins> sensor_margins;
  // Each stage output's (min, max) over the reading's last block, V, by node
  // name (out_diff, out_lpf, out_bias, out_env, out); filled with a reading.
  std::map<std::string, std::pair<double, double>> stage_swing_v;
  // The reading's scatter from the bed's cycle-to-cycle momentum delivery
  // (analysis/scatter.h), estimated from the force record's whole cycles:
  // one cycle's relative scatter, the lag-one correlation, the relative
  // scatter (1 σ, of the seed signal) of a reading averaging the scene's
  // circuit.average_cycles, and the cycles a reading must average to meet
  // circuit.scatter_budget_rel. scatter_cycles = 0: not estimated.
  int scatter_cycles = 0;
  double cycle_scatter_rel = 0.0, scatter_lag1 = 0.0;
  double reading_scatter_rel = 0.0;
  int average_cycles_for_budget = 0;
  double average_s_for_budget = 0.0;  // the same as a time, s
  // The averaging the reading used: "fixed" (circuit.average_cycles) or
  // "auto" (circuit.averaging: the fewest cycles within [average_cycles,
  // max_average_cycles] meeting the budget on a pilot record's estimate of
  // scatter_pilot_cycles; scatter_cycles is then the pilot's). average_cycles
  // and average_s are what the reading averaged; budget_met: its
  // reading_scatter_rel is within scatter_budget_rel.
  std::string averaging = "fixed";
  int average_cycles = 0;
  double average_s = 0.0;
  double scatter_budget_rel = 0.0;
  bool budget_met = false;
  std::vector<std::string> warnings;     // conditions that make this point's result doubtful
  std::optional<SpectraFigures> spectra;  // when outputs.spectra asks for them
  std::vector<StageRecord> stages;
  std::vector<std::string> files;        // outputs written
};

struct RunResult {
  std::vector<PointResult> points;
  double wall_s = 0.0;
  std::map<std::string, double> stage_wall_s;  // summed per stage name
  bool engine_started = false;                 // whether ngspice was loaded at all
  std::size_t evicted_entries = 0;             // cache entries removed to stay under the cap
};

class Pipeline {
 public:
  struct Options {
    std::string out_dir = "reports/run";  // outputs go to <out_dir>/<scene name>/
    // Cache folder (force/ and circuit/ inside; pipeline/cache_limit.h).
    // Empty: no cache at all (nothing read, nothing written anywhere).
    std::string cache_dir = ".seedsim-cache";
    // Size cap of the cache folder, MB, enforced after each Run by evicting
    // the least recently used entries; 0 = no cap. Unset: kDefaultCacheMaxMb,
    // and the scene's cache.max_mb (if > 0) evicts, least recently used
    // first, only entries that Run wrote (a scene cannot evict what it did
    // not write). The cap used is recorded for `seedsim cache info`.
    std::optional<double> cache_max_mb;
    // Progress: one unit per κ point of the scene (task "run <scene name>"),
    // with the running stage as the note; a full-DEM force run reports its
    // own task ("DEM settling", "DEM vibration"). Empty: no progress.
    progress::Callback on_progress;
    // Warnings about a point's result (front-end clipping, a reading that
    // did not settle), one line each, also kept in PointResult::warnings.
    // Called from the thread running Run. Empty: sent to the log sink (base/log.h).
    std::function<void(const std::string&)> on_warning;
    // Monte Carlo (every reading unique): false = the circuit stage neither
    // reads nor writes its cache, and computed force waveforms are not stored.
    bool cache_circuit = true;
    bool store_forces = true;
    // Reduced-model parameter file; empty: the data folder's
    // (dem::DefaultReducedParamsPath). For fits of the reduced model against
    // full-DEM readings (bench/transfer_fit.cc).
    std::string reduced_params_path;
  };
  explicit Pipeline(Options options);
  ~Pipeline();

  RunResult Run(const scene::Scene& scene);
  // Files are written into `dir` (a staging folder, see OutputFolder) while
  // results still name them under <out_dir>/<scene name>/. Empty: no redirection.
  void WriteInto(std::string dir);
  // Lower-case names of the instances of `scene`'s bench circuit that
  // circuit.params may alter (EXTERNAL sensor inputs excluded); loads the
  // circuit. Throws scene::SceneError for a bench that fails its checks.
  std::set<std::string> AlterableInstances(const scene::Scene& scene);

  // What a reading of `scene` at κ = sma_g_cm2 feeds the chain: the two
  // sensors' force-proportional voltages (the bench adds the sensors' bias),
  // V, from the scene's force model (through the force cache) and sensors.
  // For checks of the circuit stage against other simulators (the record of
  // fixed averaging, circuit.average_cycles, in either averaging mode).
  struct ChainInputs {
    spice::Waveform sensor1_v, sensor2_v;
    double weight_n = 0.0;  // seeds carried by sensor 1
    int average_cycles = 0; // the cycles the reading averages (its block; the skipping-bed rule included)
  };
  ChainInputs ChainInputsFor(const scene::Scene& scene, double sma_g_cm2);
  // The force record (one patch, N) a fixed-mode reading of `scene` at κ =
  // sma_g_cm2 is cut from, from the scene's force model through the force
  // cache (the same entry a Run uses).
  dem::ForceWaveform ReadingForce(const scene::Scene& scene, double sma_g_cm2);

  // The estimate auto averaging chooses its cycles from: the cycle scatter
  // (analysis/scatter.h) of the seed force on sensor 1 over a pilot record
  // of circuit.scatter_pilot_cycles whole cycles (at least the cycles the
  // circuit replays) of `scene` at κ = sma_g_cm2, from the scene's force
  // model through the force cache. Any averaging mode.
  analysis::CycleScatter PilotScatter(const scene::Scene& scene, double sma_g_cm2);
  // The cycles auto averaging picks for that estimate: the fewest meeting
  // circuit.scatter_budget_rel, within [average_cycles, max_average_cycles].
  static int AutoAverageCycles(const analysis::CycleScatter& scatter, const scene::Scene& scene);

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes `text` to `path` through a temporary file and a rename, so a
// half-written file never appears under the final name. Throws
// std::filesystem::filesystem_error (with the errno) when it cannot.
void WriteFileAtomically(const std::string& path, const std::string& text);

// An output folder written as a whole: files go into a temporary sibling
// "<parent>/.<name>.partial-<pid>-<random>"; Commit() puts it in place in one step
// (an atomic exchange with the old folder when there is one, which is then
// removed), so the folder is always either the old run or the new one, never
// a mixture. Without Commit() the staging folder is removed. Stale staging
// folders of dead processes are removed on construction.
// Commit() writes the folder's manifest (pipeline/manifest.h) last. An
// existing final folder is only ever replaced when it is seedsim's (its
// manifest lists every entry in it; checked on construction and again on
// Commit); otherwise OutputRefused is thrown. Stale staging folders are only
// removed when they carry seedsim's staging mark; the staging folder's name
// ends in a random part (mkdtemp).
// Thread-safety: one object per folder, used from one thread.
class OutputFolder {
 public:
  explicit OutputFolder(std::string final_dir);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  const std::string& staging() const { return staging_; }
  const std::string& final_dir() const { return final_; }
  void Commit();

 private:
  std::string final_, staging_;
  bool committed_ = false;
};

// Empty when `dir` can be used as an output folder's parent (it exists or
// can be created, is a directory and is writable), else the reason.
std::string OutputParentProblem(const std::string& dir);

}  // namespace seedsim::pipeline
