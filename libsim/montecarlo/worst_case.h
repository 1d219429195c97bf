// seedsim::montecarlo — worst-case corners by optimisation over the
// tolerance box, then simulated; yield against spec with intervals, sample-
// size advice and the --ci-width stopping rule.
//
// Corner variables. A corner is a point t ∈ [−1, 1]^m of the independent
// variables of the draw (tolerance.h), mapped to the inputs the way
// DrawSample maps its draws: one variable per lot (d_lot = t·limit, shared by
// every member: a reel deviates once, not once per part), one per
// correlation group (its common factor z_g = 3t) and one per input (its own
// deviation: d = t·limit; in a group its own factor z = 3t, combined as
// √ρ·z_g + √(1−ρ)·z and mapped through the input's distribution, capped at
// its limit). Limits are Deviation::Limit(): tol, or 3σ for an untruncated
// normal. Every corner is therefore a draw the sampling could produce (up to
// the 3σ cap), never the infeasible "every member of a lot at its own
// extreme".
//
// Search (MaximiseOverBox), on a model f(inputs) (a surrogate of the
// samples): the sign pattern of f's gradient at the centre gives the linear
// optimum (a vertex); the signs of the `enumerate_top` variables with the
// largest gradient are then enumerated (2^k vertices) to catch interactions;
// coordinate sweeps refine the best vertex for quadratic terms (per
// variable, the best of both ends and of the stationary point of the
// parabola through t = −1, 0, 1); variables the optimum does not need away
// from nominal end at 0. Deterministic; f is only evaluated.
//
// Per mode and validation point the corners of +error and −error are
// searched on the point's quadratic surrogate (surrogate.h) fitted to the
// samples' signed errors; the corners of the largest predicted |error| are
// then simulated (real readings through the same Evaluator the samples use,
// one fixed noise seed, kWorstCaseNoiseIndex) and reported with their
// predicted and simulated error, their part values and whether they meet
// the spec.
//
// Thread-safety: pure functions, except SimulateInForkedWorkers (forks; call
// from one thread).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <seedsim/montecarlo/record.h>
#include <seedsim/montecarlo/results.h>
#include <seedsim/montecarlo/tolerance.h>

namespace seedsim::montecarlo {

// Sensor-noise index of the simulated corners (below the GUM ones).
constexpr std::uint64_t kWorstCaseNoiseIndex = 0x7FFFFFFFFFFFF000ull;

struct CornerVariable {
  enum class Kind { kLot, kGroup, kInstance };
  Kind kind = Kind::kInstance;
  std::string name;      // "lot NAME", "group NAME" or the input's target
  std::string key;       // the lot or group name; the target for an input
  std::size_t input = 0; // plan.tolerances index (kInstance)
};

// Lots (name order), then groups (name order), then inputs (plan order).
std::vector<CornerVariable> CornerVariables(const MonteCarloPlan& plan);

// Input values (plan order, SI) of corner t (one entry per CornerVariables
// entry, each in [−1, 1]; std::invalid_argument for a wrong size).
std::vector<double> CornerInputs(const MonteCarloPlan& plan, const std::vector<double>& t);

struct CornerOptions {
  std::size_t enumerate_top = 10;  // variables whose sign patterns are enumerated; default 10 (1,024 vertices)
  int refine_sweeps = 20;          // coordinate sweeps at most; default 20
};

struct Corner {
  std::vector<double> t;       // corner variables, [−1, 1]
  std::vector<double> values;  // CornerInputs(t)
  double objective = 0.0;      // f(values)
};

// The corner of the tolerance box that maximises f (see the file comment).
Corner MaximiseOverBox(const MonteCarloPlan& plan, const std::function<double(const std::vector<double>&)>& f,
                       const CornerOptions& options = {});

// One worst-case candidate: the corner of mode `mode` that maximises
// sign·error at validation point `validation` (index in
// ValidationPointIndices).
struct WorstCaseCandidate {
  std::string mode;
  std::size_t validation = 0;
  int point = 0;                   // plan.points index
  Corner corner;
  double predicted_pct = NAN;      // signed error at the point on the surrogate, % of reading
  // The causes: (corner variable, predicted error change when that variable
  // alone goes back to nominal), largest |change| first; variables at 0 omitted.
  std::vector<std::pair<std::size_t, double>> causes;
  double surrogate_rms_loo_pct = NAN;
  bool simulated = false;
  std::string status;              // of the simulation ("ok"/"failed"), reason below
  std::string reason;
  double simulated_pct = NAN;      // signed error at the point, simulated
  double simulated_worst_pct = NAN;  // the simulated instrument's worst |error| over all points (this mode)
  bool within_spec = false;        // simulated_worst_pct ≤ spec
};

struct WorstCaseAnalysis {
  bool supported = false;
  std::string why;                         // when not supported
  std::vector<WorstCaseCandidate> candidates;  // per mode, per validation point: the worse sign
  std::vector<std::size_t> to_simulate;    // indices into candidates, per mode the worst first
};

struct WorstCaseOptions {
  std::size_t simulate_per_mode = 3;  // distinct corners simulated per mode; default 3
  CornerOptions search;
};

// Fits the surrogates (needs 2p + 2 ok samples with finite errors, else
// supported = false) and searches the corners.
WorstCaseAnalysis FindWorstCases(const MonteCarloPlan& plan, const std::vector<SampleRecord>& samples,
                                 const WorstCaseOptions& options = {});

// Reads instruments: one record per value vector, in order (failed records
// carry the reason).
using InstrumentSimulator = std::function<std::vector<SampleRecord>(const std::vector<std::vector<double>>& values)>;

// Simulates analysis.to_simulate with `simulate` and fills their simulated fields.
void SimulateWorstCases(const MonteCarloPlan& plan, WorstCaseAnalysis& analysis, const InstrumentSimulator& simulate);

// A simulator that reads the instruments in up to `jobs` forked child
// processes (each its own Evaluator and libngspice copy; the caller stays
// free of ngspice), all points, noise index kWorstCaseNoiseIndex, master
// seed `seed`, force cache `cache_dir`. A child that dies fails its
// instruments with the reason. Holds `plan` by reference: it must outlive
// the simulator. Throws std::runtime_error when a pipe or fork fails.
InstrumentSimulator SimulateInForkedWorkers(const MonteCarloPlan& plan, std::uint64_t seed, std::string cache_dir, int jobs);

// ---- yield against spec, sample size, --ci-width ----

// Width of the Wilson 95 % interval, percentage points, for `passed` of `n`.
double WilsonWidthPct(std::uint64_t passed, std::uint64_t n);

// The smallest sample count whose Wilson 95 % interval at yield `yield`
// (fraction) is at most `width_pct` percentage points wide (continuous in
// the passed count); 0 for width_pct ≤ 0.
std::uint64_t SamplesForWidth(double yield, double width_pct);

// Per sample: passes in each mode of plan.modes (status ok, worst error ≤ spec).
std::vector<bool> PassesByMode(const MonteCarloPlan& plan, const SampleRecord& r);

// True when, over these n samples' pass counts (one per mode of
// plan.modes), every mode's Wilson 95 % interval is ≤ width_pct wide.
bool CiWidthReached(const std::vector<std::uint64_t>& passed, std::uint64_t n, double width_pct);

struct YieldAtSpec {
  std::string mode;
  double spec_pct = 0;
  std::uint64_t passed = 0, samples = 0;
  double yield_pct = NAN, lo_pct = NAN, hi_pct = NAN;  // Wilson 95 %
};
// Per mode: the yield at spec limits spec × {0.25, 0.5, 0.75, 1, 1.25, 1.5,
// 2, 3, 5} and at the sampled errors' p50/p90/p95/p99/max (failed samples
// never pass), spec ascending.
std::vector<YieldAtSpec> YieldVsSpecTable(const MonteCarloPlan& plan, const std::vector<SampleRecord>& samples);

// The report sections "Worst case by optimisation" (simulated when
// info.simulate is set) and "Yield against spec" (with sample-size advice);
// writes worst_case.csv and yield_vs_spec.csv into dir; returns the markdown.
std::string WorstCaseAndYieldSections(const MonteCarloPlan& plan, const ResultInfo& info,
                                      const std::vector<SampleRecord>& samples, const std::string& dir);

}  // namespace seedsim::montecarlo
