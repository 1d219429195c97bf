// seedsim::montecarlo — contribution ranking from Monte Carlo samples.
//
// Variance shares of an output y among the inputs x_1..x_p from a linear
// regression on the standardized inputs, decomposed by Johnson's relative
// weights (J. W. Johnson, Multivariate Behavioral Research 35, 2000): the
// standardized inputs Z are replaced by their closest orthonormal
// counterpart Z* = Z·R^{-1/2} (R the inputs' correlation matrix), y is
// regressed on Z* (coefficients b*), and input j gets
//   share_j = Σ_k (R^{1/2})_{jk}² · b*_k².
// The shares are ≥ 0 and add up to the regression's R² exactly (Σ_j
// (R^{1/2})_{jk}² = R_kk = 1); with uncorrelated inputs they are the
// squared standardized regression coefficients (SRC²); with correlated
// inputs they approximate the LMG/Shapley decomposition without its 2^p
// regressions, where SRC² or r² would add up to more than R².
//
// The sign of a row is the sign of its standardized regression coefficient
// (the direction y moves when the input grows). Sets of inputs (the members
// of a lot or of a correlation group) get their own rows: the sum of their
// members' shares, which is what the set explains jointly in this
// decomposition.
//
// Noise floor: an input with no effect still gets a share from chance
// correlation, with the residual and with the inputs that matter; its
// single-input r² with y has expectation 1/(N − 1) whatever the model, and
// that is the floor reported. Shares below a few times it cannot be told
// from zero.
//
// Below options.min_extra_samples + p samples the regression is not fitted
// (supported = false, the reason in `method`): callers show another ranking
// (the GUM budget) instead.
//
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace seedsim::montecarlo {

struct InputSet {
  std::string name;                  // e.g. "lot thick_film_reel"
  std::vector<std::size_t> members;  // input columns
};

struct ContributionRanking {
  bool supported = false;        // false: too few samples or no variation (shares all 0)
  std::string method;            // what was computed, or why nothing was
  std::size_t samples = 0, inputs = 0;
  double r2 = 0.0;               // of the linear model; = Σ share
  double r2_adjusted = 0.0;      // 1 − (1 − R²)(N − 1)/(N − p − 1)
  double noise_floor_share = 0.0;  // 1/(N − 1): the share of an input with no effect is of this order
  std::vector<double> share;     // per input, ≥ 0, Σ = r2
  std::vector<double> src;       // standardized regression coefficient per input (signed)
  std::vector<double> set_share; // per InputSet: Σ of its members' shares
};

struct ContributionOptions {
  // The regression needs at least p + min_extra_samples samples (p inputs
  // that vary); default 10, the usual rule of thumb for a stable fit.
  std::size_t min_extra_samples = 10;
  // Eigenvalues of the inputs' correlation matrix below this times the
  // largest are treated as zero (collinear inputs share their column);
  // default 1e-10.
  double rank_tolerance = 1e-10;
};

// x: N rows of p input values (same p in every row); y: N outputs. Constant
// input columns get share 0 and are not counted in p.
ContributionRanking RankContributions(const std::vector<std::vector<double>>& x, const std::vector<double>& y,
                                      const std::vector<InputSet>& sets = {}, const ContributionOptions& options = {});

}  // namespace seedsim::montecarlo
