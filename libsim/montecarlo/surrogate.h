// seedsim::montecarlo — quadratic response surfaces of a validation point's
// error in the toleranced inputs, and yield estimated on them.
//
// Model (inputs standardized by the design's mean and sd, z_j):
//   ŷ = b0 + Σ b_j z_j + Σ b_jj z_j² + Σ_(j,k) b_jk z_j z_k
// Squares are in when options.squares; pairwise interactions are added in
// order of |SRC_j·SRC_k| of a first linear fit (the pairs of the inputs that
// matter most), as many as keep the term count ≤ options.max_terms_per_sample
// × N. Least squares with a small ridge (options.ridge × mean diagonal of
// AᵀA, none on b0) through a Cholesky factorization (Eigen). The
// leave-one-out error is exact for this linear smoother: e_i/(1 − h_ii), h
// the hat matrix' diagonal; its RMS is the surrogate's error, q² = 1 −
// PRESS/SS_y its predictive R².
//
// Yield on surrogates: an instrument's error is the worst |ŷ_v| over the
// validation points; the yield is counted over many cheap draws, and the
// surrogate's error is carried into it as a band: the yields with the spec
// moved by ∓ 2·max_v(rms_loo_v) (an instrument passes for sure / may pass).
//
// Thread-safety: plain values; Predict is const and thread-safe.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace seedsim::montecarlo {

struct SurrogateOptions {
  bool squares = true;                // z_j² terms; default on
  bool interactions = true;           // selected z_j·z_k terms; default on
  double max_terms_per_sample = 0.5;  // terms ≤ this × design size N; default 0.5
  double ridge = 1e-8;                // relative ridge; default 1e-8 (numerical safety only)
};

struct Surrogate {
  std::vector<double> mean, sd;        // input standardization (sd 0: input constant, unused)
  std::vector<std::pair<int, int>> terms;  // (-1,-1) constant, (j,-1) linear, (j,j) square, (j,k) interaction
  std::vector<double> coef;
  std::size_t design_samples = 0;
  double rms_fit = NAN;                // RMS of the residuals on the design, units of y
  double rms_loo = NAN;                // RMS of the leave-one-out residuals, units of y
  double q2 = NAN;                     // 1 − PRESS/SS_y
  double Predict(const std::vector<double>& x) const;
};

// x: N rows of p inputs; y: N outputs (NaN rows are skipped). Throws
// std::invalid_argument when fewer rows than 2p + 2 remain.
Surrogate FitSurrogate(const std::vector<std::vector<double>>& x, const std::vector<double>& y,
                       const SurrogateOptions& options = {});

struct SurrogateYield {
  std::uint64_t samples = 0, passed = 0;
  double yield = NAN;                  // fraction passing on the surrogates
  double yield_sure = NAN;             // passing with the spec tightened by 2·max rms_loo
  double yield_maybe = NAN;            // passing with the spec widened by 2·max rms_loo
  double error_margin = NAN;           // that 2·max rms_loo, units of y
  std::vector<double> worst;           // worst |ŷ| per draw (kept when keep_worst)
};

// draw(i) gives the inputs of draw i (e.g. DrawSample with its own seed and
// N = samples); one surrogate per validation point.
SurrogateYield SurrogateYieldOf(const std::vector<Surrogate>& points, const std::function<std::vector<double>(std::uint64_t)>& draw,
                                std::uint64_t samples, double spec, bool keep_worst = false);

}  // namespace seedsim::montecarlo
