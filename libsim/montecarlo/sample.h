// seedsim::montecarlo — one built instrument, read at the validation points.
//
// A sample's instrument (its toleranced inputs drawn by DrawSample) is read
// through the pipeline at every point of the plan. Mode "nominal": each
// validation reading is inverted with the committed nominal calibration tables
// (the setting's curve). Mode "factory": the instrument's own calibration,
// fitted on its readings at the reference loads (montecarlo.factory_kappas) of
// the same setting (polynomial of degree min(2, loads − 1)), inverts its
// validation readings. Error of a point = (κ̂ − κ)/κ × 100 (% of reading);
// the sample's error = the worst |error| over its validation points.
//
// Seeds: the force seed of a point is fixed per point (from
// montecarlo.force_seed and the point index: every instrument is tested on the
// same loads), the sensor-noise seed comes from (master seed, sample index,
// point index).
//
// Thread-safety: an Evaluator owns a Pipeline (one ngspice copy): one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "montecarlo/record.h"
#include "montecarlo/tolerance.h"
#include "pipeline/pipeline.h"

namespace seedsim::montecarlo {

// Index of the validation point `v` (0-based, in plan order) in plan.points.
std::vector<int> ValidationPointIndices(const MonteCarloPlan& plan);

// Sensor-noise seed used by the GUM sensitivity runs (common to all of them).
constexpr std::uint64_t kGumNoiseIndex = 0x7FFFFFFFFFFFFFFFull;

class Evaluator {
 public:
  struct Options {
    std::string cache_dir;  // force waveforms of the validation points (read and written)
  };
  Evaluator(const MonteCarloPlan& plan, Options options);
  ~Evaluator();

  // Reads instrument `values` at the given plan points (all when empty) and
  // fills readings and errors; `noise_index` selects the noise seeds.
  // Throws what the pipeline throws.
  SampleRecord Evaluate(const std::vector<double>& values, std::uint64_t seed, std::uint64_t noise_index,
                        const std::vector<int>& points = {});

 private:
  const MonteCarloPlan& plan_;
  std::unique_ptr<pipeline::Pipeline> pipe_;
  calibration::CommittedCalibration nominal_;
  bool have_nominal_ = false;
};

// The GUM sensitivity runs: task 0 is the nominal instrument, task 2i+1 has
// input i at nominal − u_i, task 2i+2 at nominal + u_i (u_i its standard
// uncertainty), every other input nominal. Only the GUM point's setting is read.
std::vector<double> GumTaskValues(const MonteCarloPlan& plan, int task);
std::vector<int> GumPoints(const MonteCarloPlan& plan);
int GumTaskCount(const MonteCarloPlan& plan);

}  // namespace seedsim::montecarlo
