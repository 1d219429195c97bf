// seedsim::montecarlo — the JCGM 101 adaptive Monte Carlo procedure (§7.9)
// and the validation of a GUM uncertainty framework result against it (§8).
//
// Adaptive procedure (JCGM 101:2008 §7.9.4): batches of M model values; per
// batch r the estimate y⁽ʳ⁾ (mean), its standard uncertainty u(y⁽ʳ⁾) (sample
// sd) and the ends y_low⁽ʳ⁾, y_high⁽ʳ⁾ of the probabilistically symmetric
// coverage interval for probability p. After h ≥ 2 batches, s_q is the
// standard deviation of the average of the h batch values of statistic q,
// s_q² = Σ (q⁽ʳ⁾ − q̄)² / (h (h − 1)). u(y) from all h·M values gives the
// numerical tolerance δ (§7.9.2: u(y) written as c × 10^l with c an integer
// of ndig digits, δ = 10^l / 2). The procedure stops when 2 s_y, 2 s_u,
// 2 s_low and 2 s_high are all ≤ δ; the results are then taken from all h·M
// values. It gives up (converged = false) after max_batches batches. The
// standard allows a stop after h = 2; s from one degree of freedom is too
// unreliable for that, so the stop is checked from min_batches on (default 10;
// 2 gives the standard's minimum).
//
// Validation (§8.2): the GUM interval y_gum ∓ U_p is compared with the Monte
// Carlo interval: d_low = |y_gum − U_p − y_low|, d_high = |y_gum + U_p −
// y_high|, δ_val the numerical tolerance of the GUM u(y) (ndig digits).
// Verdict "validated" when both are ≤ δ_val, "not validated" when one is
// larger, "inconclusive" only when the adaptive procedure did not converge or
// the GUM result is not a finite positive uncertainty (`why` says which).
// `borderline` marks a verdict that a d within 2 s_low / 2 s_high (the Monte
// Carlo ends' own numerical uncertainty) of δ_val could flip: run the Monte
// Carlo with one more digit (ndig + 1) to settle it.
//
// Draws: model(i) is the model value of draw i (i = 0, 1, 2, …; batch r holds
// draws r·M … r·M + M − 1), a pure function of i (e.g. from the counter RNG):
// the results are the same for any `threads` (batches are evaluated on that
// many std::threads, each value into its own slot). model must be thread-safe.
//
// Thread-safety: pure functions of their inputs (model called concurrently).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace seedsim::montecarlo {

// §7.9.2: u written as c × 10^l with c an ndig-digit integer; δ = 10^l / 2.
// NaN for u not finite or ≤ 0, or ndig < 1.
double NumericalTolerance(double u, int ndig);

struct AdaptiveOptions {
  int ndig = 2;                        // significant digits of u(y) to stabilise; default 2
  double coverage = 0.95;              // p; default 0.95
  std::uint64_t batch = 10000;         // M; default 10^4 (JCGM 101: max(100/(1 − p), 10^4))
  std::uint64_t max_batches = 1000;    // gives up after this many; default 1000 (10^7 draws)
  std::uint64_t min_batches = 10;      // the stopping rule is checked from here on; default 10
  int threads = 1;                     // evaluation threads; results do not depend on it
};

struct BatchStats {
  double y = NAN, u = NAN, low = NAN, high = NAN;
};

struct AdaptiveResult {
  bool converged = false;
  std::uint64_t batches = 0, draws = 0;
  double y = NAN, u = NAN, low = NAN, high = NAN;  // from all draws; units of the model
  double delta = NAN;                              // numerical tolerance from u (ndig digits)
  double s_y = NAN, s_u = NAN, s_low = NAN, s_high = NAN;  // sd of the batch averages
  std::vector<BatchStats> per_batch;
};

// Throws std::invalid_argument for batch < 100/(1 − p) (the interval ends need
// at least that), coverage not in (0, 1), ndig < 1, max_batches < 2 or
// threads < 1, min_batches < 2 or > max_batches. A NaN model value makes the batch statistics NaN and the
// procedure does not converge.
AdaptiveResult RunAdaptiveMonteCarlo(const std::function<double(std::uint64_t)>& model, const AdaptiveOptions& options = {});

struct GumValidation {
  double delta = NAN;                  // δ_val from the GUM u(y), ndig digits
  double d_low = NAN, d_high = NAN;
  std::string verdict;                 // "validated", "not validated" or "inconclusive"
  std::string why;                     // for "inconclusive"
  bool borderline = false;             // |d − δ_val| ≤ 2 s of that end
};

// y_gum, u_gum, U_gum: the GUM estimate, standard and expanded uncertainty (for
// the same coverage probability as mc).
GumValidation ValidateGum(double y_gum, double u_gum, double U_gum, const AdaptiveResult& mc, int ndig = 2);

}  // namespace seedsim::montecarlo
