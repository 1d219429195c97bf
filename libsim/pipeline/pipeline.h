// seedsim::pipeline — runs a scene: force → sensors → circuit → measurement
// → outputs, doing only the stages the requested outputs need and reusing
// cached results (force waveforms in dem::ForceCache, circuit results in
// ContentCache), both keyed by content hashes of every input.
//
// Thread-safety: a Pipeline is used from one thread; it owns its ngspice
// engine (a private copy of libngspice).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace seedsim::pipeline {

struct StageRecord {
  std::string stage;   // "force", "sensors", "circuit", "measurement", "outputs"
  std::string status;  // "computed", "reused" or "skipped"
  double wall_s = 0.0;
  std::string key;     // content hash (cached stages)
};

struct PointResult {
  double sma_g_cm2 = 0.0;
  bool has_reading = false;
  double reading_v = 0.0;
  bool settled = false;
  int cycles_simulated = 0;
  double weight_n = 0.0;          // seeds carried by sensor 1, N
  double mean_force_n = 0.0;      // mean seed force on sensor 1 over whole cycles, N
  int seed_count = 0;             // seeds in the DEM / reduced-model patch
  bool in_validated_range = true;
  std::string range_note;
  // Spectra (when requested): phase of the seed force's fundamental against
  // the inertia force's, and the inertia residue after the difference amplifier.
  bool has_spectra = false;
  double psi_deg = 0.0;
  double residual_inertia_v = 0.0;       // amplitude at f in the diff-amp output, inertia-only drive
  double seed_signal_v = 0.0;            // amplitude at f in the diff-amp output from the seeds
  double residual_inertia_rel = 0.0;     // residual / seed signal
  std::vector<StageRecord> stages;
  std::vector<std::string> files;        // outputs written
};

struct RunResult {
  std::vector<PointResult> points;
  double wall_s = 0.0;
  std::map<std::string, double> stage_wall_s;  // summed per stage name
  bool engine_started = false;                 // whether ngspice was loaded at all
};

class Pipeline {
 public:
  struct Options {
    std::string out_dir = "reports/run";  // outputs go to <out_dir>/<scene name>/
    std::string cache_dir = ".seedsim-cache";  // empty: a fresh folder, nothing reused
    bool progress = false;                // progress lines on standard error
    // Monte Carlo (every reading unique): false = the circuit stage neither
    // reads nor writes its cache, and computed force waveforms are not stored.
    bool cache_circuit = true;
    bool store_forces = true;
  };
  explicit Pipeline(Options options);
  ~Pipeline();

  RunResult Run(const scene::Scene& scene);

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes `text` to `path` through a temporary file and a rename, so a
// half-written file never appears under the final name.
void WriteFileAtomically(const std::string& path, const std::string& text);

}  // namespace seedsim::pipeline
