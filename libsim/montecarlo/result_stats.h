// seedsim::montecarlo — the statistics of a Monte Carlo result, as plain
// structs, apart from the files that show them (results.cc writes CSV, JSON,
// Markdown; result_plots.h the SVGs).
//
//  - ResultSet: the records split into ok / failed, the GUM runs by task.
//  - YieldStats: one mode's worst errors, yield with its Wilson interval,
//    percentiles with order-statistic intervals, the yield-vs-spec curve.
//  - ModeRanking: variance shares per input and per lot/group set (regression
//    on the signed per-point errors, averaged over the validation points with
//    their error variances as weights).
//  - GumBudget: the JCGM 100 budget at the GUM point and its JCGM 101 check.
//  - WorstInstrument: the samples with the largest error and their largest
//    deviations in standard uncertainties.
//
// Every error figure is % of reading. Thread-safety: pure functions; the
// structs hold pointers into the records passed in (valid while those live).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "montecarlo/gum_repeatability.h"
#include "montecarlo/order_stats.h"
#include "montecarlo/results.h"
#include "montecarlo/sensitivity.h"

namespace seedsim::montecarlo {

double Mean(const std::vector<double>& v);  // NaN when empty
double Sd(const std::vector<double>& v);    // sample sd; NaN with fewer than 2

struct ResultSet {
  const MonteCarloPlan* plan = nullptr;
  const std::vector<SampleRecord>* mc = nullptr;
  std::vector<const SampleRecord*> ok;              // status "ok", sample order
  std::uint64_t failed = 0;
  std::vector<int> vidx;                            // validation point indices (ValidationPointIndices)
  std::map<std::int64_t, const SampleRecord*> gum;  // GUM runs by task index
  bool gum_complete = false;                        // plan.gum and every GUM task present
  std::size_t gum_v = 0;                            // the GUM point's validation index
};
ResultSet SplitRecords(const MonteCarloPlan& plan, const std::vector<SampleRecord>& mc, const std::vector<SampleRecord>& gum);

// A sample's worst error / its signed error at validation index v, in a mode
// ("nominal" or "factory").
double WorstError(const SampleRecord& r, const std::string& mode);
double PointError(const SampleRecord& r, const std::string& mode, std::size_t v);

struct YieldStats {
  std::string mode;
  std::uint64_t passed = 0, evaluated = 0;  // evaluated: every sample (failed ones never pass)
  std::vector<double> worst;                // worst errors of the ok samples that have one, sample order
  double yield_pct = 0;
  WilsonInterval ci{0, 1};                  // fractions
  double mean = 0, sd = 0, p1 = 0, p50 = 0, p95 = 0, p99 = 0, max = 0;
  QuantileInterval p95_ci, p99_ci;
  std::vector<std::pair<double, double>> yield_vs_spec;  // (error %, yield fraction), order_stats.h
};
YieldStats ComputeYield(const ResultSet& rs, const std::string& mode);

struct ModeRanking {
  bool supported = false;
  std::string method;              // as reported (with how the points were combined when supported)
  std::vector<double> share;       // per input, >= 0
  std::vector<double> sign;        // per input: +1 / -1 / 0 (the error grows / falls with the input)
  std::vector<InputSet> sets;      // the plan's lots and groups
  std::vector<double> set_share;   // per set
  double r2 = 0;                   // variance-weighted; NaN without a varying point
  double noise_floor = 0;          // share an input without effect gets by chance; NaN when unsupported
  double share_sum = 0;
};
std::vector<InputSet> PlanSets(const MonteCarloPlan& plan);
ModeRanking RankMode(const ResultSet& rs, const std::string& mode);

struct GumRow {
  std::size_t input = 0;
  double u = 0, c = 0, u_y = 0;  // SI, %/SI, %
  bool below_floor = false;       // its run pair moved no reading by more than the numerical floor
};
struct GumBudget {
  std::string mode;
  double y0 = 0, uc2 = 0, uc = 0, nu_eff = 0, k95 = 0, U = 0;
  bool runs_ok = true;
  std::vector<double> rep_y;  // Type A repeats
  TypeA type_a;
  double floor_v = 0;
  std::vector<GumRow> rows;   // by u_y descending
  std::vector<double> signed_share;  // per input (plan order): sign(c)·u_y²/u_c²
  // The same quantity from the Monte Carlo samples, and the JCGM 101 check.
  std::vector<double> ymc;
  double ylo = 0, yhi = 0, delta = 0, dlo = 0, dhi = 0, s_end = 0;
  bool agree = false, disagree = false;
  ContributionRanking mc_rank;  // single-point ranking from the samples
  int floored = 0;
  double corner = 0;            // linear worst-case half-width (%), inputs at their limits
};
// Needs rs.gum_complete.
GumBudget ComputeGum(const ResultSet& rs, const std::string& mode);

struct WorstInstrument {
  std::int64_t index = 0;
  double error = 0;
  std::vector<std::pair<double, std::size_t>> deviations;  // (deviation in u, input), largest |.| first, all inputs
};
// The plan.corners samples with the largest worst error in a mode.
std::vector<WorstInstrument> WorstInstruments(const ResultSet& rs, const std::string& mode);

}  // namespace seedsim::montecarlo
