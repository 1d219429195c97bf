// seedsim::montecarlo::SampleRecord — the result of one Monte Carlo sample
// (or GUM sensitivity run) as stored and merged (montecarlo/store.h).
// Thread-safety: a plain value.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace seedsim::montecarlo {

// Result of one sample (or of one GUM sensitivity run).
struct SampleRecord {
  std::int64_t index = 0;
  std::string status = "ok";          // "ok" or "failed"
  int attempts = 1;
  std::string reason;                 // why it failed
  std::vector<double> values;         // toleranced inputs, plan order
  std::vector<double> readings_v;     // every point of the plan (NaN where not read)
  std::vector<double> err_nominal_pct;  // validation points (NaN where not evaluated)
  std::vector<double> err_factory_pct;
  double worst_nominal_pct = NAN, worst_factory_pct = NAN;
  int unsettled = 0;                  // readings that did not settle
  double wall_s = 0.0;                // not part of the reproducible row
};

}  // namespace seedsim::montecarlo
