// seedsim::pipeline stage results: what the circuit stage computes and the
// circuit cache stores, as a struct, and its versioned serialisation.
//
// The entry is a Blob (pipeline/content_cache.h: authenticated, keyed by the
// full key text) whose fields are written and read by one schema function
// (stage_results.cc), so writer and reader cannot disagree on a name; an
// entry of another schema version, or missing a field, or carrying one the
// schema does not know, decodes to nothing (a miss), never to zeros.
//
// Internal header (not installed). Plain values.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/content_cache.h"

namespace seedsim::pipeline {

// Version of CircuitResult's serialisation; bump with any change of its fields.
constexpr int kCircuitResultSchema = 1;

// Spectra over the reading's last whole cycles (outputs.spectra): amplitude
// by signal name (force_n, inertia_n, sensor1_v, sensor2_v, out_diff_v, ...)
// on freq_hz, and the figures of the inertia residue.
struct CircuitSpectra {
  std::vector<double> freq_hz;
  std::map<std::string, std::vector<double>> amplitude;
  double psi_deg = 0.0;             // seed force's fundamental against the inertia force's
  double residual_inertia_v = 0.0;  // diff-amp output at f, inertia-only drive, V
  double seed_signal_v = 0.0;       // diff-amp output at f from the seeds, V
  bool operator==(const CircuitSpectra&) const = default;
};

struct CircuitResult {
  // The reading (circuit/reading.h, split_reading.h).
  double reading_v = 0.0;
  bool settled = false;
  int cycles_simulated = 0;
  long time_points = 0;
  long ac_points = 0;
  double circuit_wall_s = 0.0;
  double error_estimate_v = 0.0;
  int recovery_rung = 0;               // convergence recovery ladder rung that succeeded
  std::string reading_path = "shooting";  // "split", "shooting" or "fixed_point"
  std::string reading_path_note;
  std::optional<double> guard_margin_v;       // split readings
  std::optional<double> guard_slew_fraction;  // split readings
  std::map<std::string, std::pair<double, double>> stage_swing_v;  // node -> (min, max), V
  // outputs.node_waveforms: the last transient's time and each vector.
  std::vector<double> node_time_s;
  std::map<std::string, std::vector<double>> node_values;
  std::optional<CircuitSpectra> spectra;
  // The force stage's figures, so a reused result reports them too.
  bool force_in_validated_range = true;
  std::string force_range_note;
  double weight_n = 0.0;
  double mean_force_n = 0.0;
  int seed_count = 0;
  // Auto averaging: the cycles chosen (absent with fixed averaging).
  std::optional<int> averaged_cycles;
  // The cycle scatter (analysis/scatter.h) the reading's figures come from.
  int scatter_cycles = 0;
  double cycle_scatter_rel = 0.0;
  double scatter_lag1 = 0.0;
  // The sensors' outputs against the front-end rails, V.
  double sensor1_min_v = 0.0, sensor1_max_v = 0.0;
  double sensor2_min_v = 0.0, sensor2_max_v = 0.0;
  long sensor_clipped_samples = 0;
  bool operator==(const CircuitResult&) const = default;
};

Blob EncodeCircuitResult(const CircuitResult& r);
// Nothing, and the reason in *why, unless `b` is a complete entry of schema kCircuitResultSchema.
std::optional<CircuitResult> DecodeCircuitResult(const Blob& b, std::string* why = nullptr);
// How many of CircuitResult's members (and CircuitSpectra's) the schema
// stores: a test compares them with the structs' member counts.
std::size_t CircuitResultSchemaMembers();
std::size_t CircuitSpectraSchemaMembers();

}  // namespace seedsim::pipeline
