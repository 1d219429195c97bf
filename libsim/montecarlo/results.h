// seedsim::montecarlo — statistics and the files of a Monte Carlo result:
// samples.csv, points.csv, summary.json, report.md, histogram and tornado SVGs.
//
// Every error figure is % of reading: (κ̂ − κ)/κ × 100 at a validation point;
// a sample's error is the worst |error| over its validation points.
// Yield = share of samples (failed ones count as not passing) whose error is
// ≤ spec_pct, with the Wilson score 95 % interval. Contribution ranking:
// share of the error variance per toleranced input, from the samples
// (squared standardised regression coefficients when there are at least
// inputs + 10 samples, else squared correlation coefficients), on each
// validation point's signed error, averaged over the points with their error
// variances as weights (|error| is not linear in the inputs). GUM
// (JCGM 100) budget of the signed error at one validation point from central
// differences, checked against the Monte Carlo distribution of the same
// quantity as JCGM 101 §8 asks (numerical tolerance from u_c to 2
// significant digits).
//
// Thread-safety: pure functions of their inputs.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <seedsim/montecarlo/sample.h>

namespace seedsim::montecarlo {

struct SurrogateStudy;  // surrogate_method.h

struct WilsonInterval {
  double lo, hi;  // fractions
};
WilsonInterval Wilson(std::uint64_t passed, std::uint64_t n, double z = 1.959963984540054);

// Linear-interpolated percentile (q in [0, 100]) of unsorted values.
double Percentile(std::vector<double> v, double q);

struct ResultInfo {
  std::uint64_t seed = 0;
  std::uint64_t samples = 0;   // requested
  std::string sampling;
  double wall_s = 0.0;         // of the run, if known (0: not reported)
  // Reads instruments (one record per value vector) for the simulated
  // worst-case corners (worst_case.h); unset: the corners are not simulated.
  std::function<std::vector<SampleRecord>(const std::vector<std::vector<double>>&)> simulate;
  // --method surrogate (surrogate_method.h): the study and its check records
  // (kind "check"); not owned, null in direct mode.
  const SurrogateStudy* surrogate = nullptr;
  const std::vector<SampleRecord>* surrogate_checks = nullptr;
};

// The entries a `montecarlo`/`merge` --out folder holds (the store and its
// SQLite side files, the default cache folder, the result files), for the
// folder's manifest (pipeline::ClaimOutputFolder).
std::vector<std::string> RunFolderEntries();

// Writes the result files into dir and returns summary.json's object.
nlohmann::json WriteResults(const MonteCarloPlan& plan, const ResultInfo& info, const std::vector<SampleRecord>& mc,
                            const std::vector<SampleRecord>& gum, const std::string& dir);

// One samples.csv row (no newline) and the header: exactly what the run stored.
std::string SamplesCsvHeader(const MonteCarloPlan& plan);
std::string SamplesCsvRow(const MonteCarloPlan& plan, const SampleRecord& r);

}  // namespace seedsim::montecarlo
