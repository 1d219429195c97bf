// Synthetic Monte Carlo records for the results golden test (results_test.cc):
// three runs of the small test scene with GUM runs, whose errors are known
// functions of the drawn inputs (no simulation), covering every branch of the
// report: a ranking from the samples (with a failed sample and a nonlinear
// term), too few samples (the GUM ranking instead), incomplete GUM runs.
// The files under testdata/results_golden/ are what WriteResults wrote for
// them before statistics and writers were split (commit b95ba18).
#pragma once

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "montecarlo/gum_repeatability.h"
#include "montecarlo/results.h"
#include "montecarlo/sample.h"
#include "montecarlo/tolerance.h"

namespace seedsim::montecarlo::golden {

struct Run {
  std::string name;
  int samples;
  bool gum_complete;
};
inline std::vector<Run> Runs() { return {{"ranked", 60, true}, {"few", 12, true}, {"no_gum", 30, false}}; }

// The small scene with GUM runs, written to `scene_path`, loaded; its path as
// reported is "small.toml" (independent of where the test runs).
inline MonteCarloPlan Plan(const std::string& source_dir, const std::string& scene_path) {
  std::ifstream in(source_dir + "/libsim/montecarlo/testdata/small.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.find("gum = false"), 11, "gum = true");
  std::ofstream(scene_path) << text;
  MonteCarloPlan plan = LoadMonteCarloPlan(scene_path);
  plan.base.path = "small.toml";
  return plan;
}

// Error (%) of an instrument with inputs v: mostly the op-amp offset and the
// lot-shared rf, a little sensor mismatch, a square term the regression misses.
inline double Error(const MonteCarloPlan& p, const std::vector<double>& v) {
  const double rf = v[1] / p.tolerances[1].nominal - 1.0;
  return 900.0 * v[2] - 300.0 * rf + 40.0 * v[3] + 2e4 * v[2] * v[2] + 0.2;
}

inline SampleRecord Record(const MonteCarloPlan& plan, std::int64_t index, const std::vector<double>& values) {
  SampleRecord r;
  r.index = index;
  r.values = values;
  const double y = Error(plan, values);
  r.readings_v.assign(plan.points.size(), 0.0);
  for (std::size_t q = 0; q < plan.points.size(); ++q) r.readings_v[q] = 2.5 + 1e-3 * y + 0.1 * double(q);
  r.err_nominal_pct = {y};
  r.err_factory_pct = {0.05 * y - 0.01};
  r.worst_nominal_pct = std::fabs(y);
  r.worst_factory_pct = std::fabs(0.05 * y - 0.01);
  return r;
}

inline void Records(const MonteCarloPlan& plan, const Run& run, std::vector<SampleRecord>* mc, std::vector<SampleRecord>* gum) {
  for (int i = 0; i < run.samples; ++i) {
    SampleRecord r = Record(plan, i, DrawSample(plan, 5, std::uint64_t(i), std::uint64_t(run.samples)));
    if (i == 7) {  // a failed sample: counts as not passing
      r.status = "failed";
      r.reason = "simulation failed: timestep too small";
      r.err_nominal_pct = {NAN};
      r.err_factory_pct = {NAN};
      r.worst_nominal_pct = r.worst_factory_pct = NAN;
    }
    mc->push_back(r);
  }
  const int tasks = run.gum_complete ? GumTaskCount(plan) : GumTaskCount(plan) - 2;
  const int first = GumFirstRepeatTask(plan);
  for (int t = 0; t < tasks; ++t) {
    SampleRecord r = Record(plan, t, GumTaskValues(plan, t));
    if (t >= first) {  // repeats: sensor noise on the nominal instrument
      const double e = 0.01 * (double(t - first) - 2.0);
      r.err_nominal_pct[0] += e;
      r.err_factory_pct[0] += 0.5 * e;
    }
    gum->push_back(r);
  }
}

}  // namespace seedsim::montecarlo::golden
