// seedsim::montecarlo — `montecarlo --method surrogate`: yield, tails and the
// JCGM 101 adaptive procedure on response surfaces fitted to a design of
// real readings, verified against held-out real samples and by simulating
// some of the instruments they predict to fail.
//
// Design of experiments: the run's ordinary direct samples (all `--samples`
// of them, drawn with the scene's sampling: the design is a direct run). Every
// tenth of them (index mod 10 = 9; none when fewer than 20) is held out; one
// quadratic response surface (surrogate.h) per mode and validation point is
// fitted to the others' signed errors. Its error: the leave-one-out RMS on
// the training samples and the RMS / max difference between predicted and
// real signed errors on the held-out ones; the larger of the leave-one-out
// and hold-out RMS is the surrogate's error e.
//
// Draws: `draws` instruments by plain Monte Carlo with their own seed
// (SurrogateDrawSeed), draw i's inputs SurrogateDrawValues(plan, seed, i):
// pure functions of (seed, i), so the results are the same for any number of
// threads. Per mode: yield at spec with its Wilson interval (the sampling
// error of the draws only), yield with the spec moved by ∓ 2e (the
// surrogate's error carried into the yield), p95 / p99 of the worst |error|.
//
// Real-sample check (SelectCheckDraws): per mode, the first draws (by index)
// the surrogate says fail (worst > spec) and the first it puts within 2e of
// the spec, up to `checks` instruments in all, are simulated like ordinary
// samples (store kind "check", index = the draw index, noise index
// kCheckNoiseBase + draw index); the report compares their predicted and real
// pass/fail and worst errors.
//
// Thread-safety: pure functions; BuildSurrogateStudy runs `threads` std::threads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <seedsim/montecarlo/record.h>
#include <seedsim/montecarlo/surrogate.h>
#include <seedsim/montecarlo/tolerance.h>

namespace seedsim::montecarlo {

// Noise index of the check readings: far from the samples' (< 10^7) and the GUM runs' (near 2^63).
constexpr std::uint64_t kCheckNoiseBase = 0x4000000000000000ull;

// Bounds of --surrogate-draws and --surrogate-checks.
constexpr std::uint64_t kMinSurrogateDraws = 1000, kMaxSurrogateDraws = 10'000'000;
constexpr int kMaxSurrogateChecks = 1000;

struct SurrogateMethodOptions {
  std::uint64_t draws = 1'000'000;  // instruments drawn on the surrogates; default 10^6
  int checks = 10;                  // real-sample checks of predicted failures / boundary draws; default 10
  int threads = 1;                  // draw threads; results do not depend on it
};

std::uint64_t SurrogateDrawSeed(std::uint64_t seed);
// Inputs of surrogate draw i (plain Monte Carlo, own seed; lots and groups as in DrawSample).
std::vector<double> SurrogateDrawValues(const MonteCarloPlan& plan, std::uint64_t seed, std::uint64_t i);

// The inputs of surrogate draws, fast: DrawSample's plain Monte Carlo with the
// parameter ids and truncation bounds computed once (bit-identical to
// SurrogateDrawValues, tested). Thread-safe (const).
class SurrogateDrawer {
 public:
  SurrogateDrawer(const MonteCarloPlan& plan, std::uint64_t draw_seed);
  void Draw(std::uint64_t i, std::vector<double>* x) const;

  // Implementation detail, public for the file's helpers.
  struct Dev {
    Deviation d;
    double a = 0, b = 0;  // truncated normal: the CDF at ∓ tol/σ
  };
  struct Input {
    std::uint64_t id;
    Dev dev;
    int lot = -1, group = -1;
    double rho = 0, nominal = 0;
    bool relative = true;
  };
 private:
  std::uint64_t seed_;
  std::vector<std::pair<std::uint64_t, Dev>> lots_;
  std::vector<std::uint64_t> groups_;
  std::vector<Input> inputs_;
};

// Worst |signed error| over the validation points of several surrogates that
// share one input standardization (fitted on the same rows), fast: the
// inputs are standardized once per draw. Thread-safe (const).
class SurrogateSet {
 public:
  explicit SurrogateSet(std::vector<Surrogate> points);
  const std::vector<Surrogate>& points() const { return points_; }
  // Fills y (one signed error per point) and returns the worst |y|.
  double Worst(const std::vector<double>& x, std::vector<double>* z, std::vector<double>* y) const;

 private:
  std::vector<Surrogate> points_;
  bool shared_ = true;
};

struct SurrogateModeStudy {
  std::string mode;
  std::vector<Surrogate> points;           // per validation point
  double max_rms_loo = 0, min_q2 = 1;      // over the points
  std::size_t holdout_n = 0;
  double holdout_rms = NAN, holdout_max = NAN;  // predicted − real signed error on the held-out samples, over points
  double holdout_worst_rms = NAN;          // predicted − real worst |error| on them
  int holdout_passfail_agree = 0;          // held-out samples with the same pass/fail as predicted
  double error = NAN;                      // e = max(max_rms_loo, holdout_rms)
  std::uint64_t draws = 0, passed = 0, passed_sure = 0, passed_maybe = 0;
  double p50 = NAN, p95 = NAN, p99 = NAN, max = NAN;  // worst |error| on the draws, %
};

struct SurrogateStudy {
  bool available = false;
  std::string why;                         // when not available
  std::uint64_t seed = 0, draw_seed = 0;
  std::size_t design = 0, training = 0, holdout = 0;
  std::vector<std::int64_t> holdout_indices;
  std::vector<SurrogateModeStudy> modes;
  std::vector<std::uint64_t> check_draws;  // ascending
  double draw_wall_s = 0;                  // time of the draws
  SurrogateMethodOptions options;
};

// From the run's direct samples (failed ones are skipped). Never throws for
// too few samples: available = false with why.
SurrogateStudy BuildSurrogateStudy(const MonteCarloPlan& plan, std::uint64_t seed, const std::vector<SampleRecord>& mc,
                                   const SurrogateMethodOptions& options);

// The report section (markdown) and per-mode JSON ("surrogate_method" under
// summary.json's modes) of a study, with its checks (records of kind "check")
// and the GUM budget's JSON (summary.json's "gum", for the JCGM 101
// validation on the surrogate; may be empty). `out` gets one object per mode.
// In surrogate_report.cc.
std::string SurrogateMethodSection(const MonteCarloPlan& plan, const SurrogateStudy& study,
                                   const std::vector<SampleRecord>& checks, const nlohmann::json& gum_j, nlohmann::json* out);

}  // namespace seedsim::montecarlo
