// seedsim::montecarlo — Latin hypercube with rank-correlation control
// (Iman & Conover, Commun. Statist. B11, 1982), sampling = "lhs_ic".
//
// A plain Latin hypercube pairs the strata of its parameters at random, so
// at small N the independent draws come out correlated (max |r| ≈ 0.5 among
// 39 parameters at N = 40) and a regression cannot tell the inputs apart.
// Here the strata of all k independent draws of a run (lots, groups,
// instances) are chosen together:
//   1. start from the keyed permutations of plain LHS (counter_rng.h);
//   2. scores s_ij = stratum_ij − (N − 1)/2 (centred ranks: the rank
//      correlation is what is controlled; normal scores left 0.05 at N = 200,
//      p = 10 where ranks leave 0.005); T = their correlation matrix,
//      T = L·Lᵀ (Cholesky); s* = s·L⁻ᵀ has identity sample correlation;
//   3. the new stratum of sample i for parameter j is the rank of s*_ij in
//      column j (ties by sample index);
//   4. repeat from 2 (options.iterations passes); the pass with the smallest
//      max |off-diagonal rank correlation| is kept (plain LHS included).
// Each column stays a permutation of [0, N): still a Latin hypercube, each
// marginal exact. The result is a pure function of (seed, N, parameter ids):
// every worker, shard and MPI rank computes the same table (same binary,
// same arithmetic), so draws do not depend on the worker count or on which
// samples a process evaluates. A sample's uniform for parameter j is
// (stratum + CounterUniform(seed, index, id_j)) / N, as in plain LHS.
//
// With k ≥ N the k columns cannot all be uncorrelated; the Cholesky is then
// taken of T + εI (ε grown until it succeeds), which still lowers the
// correlations. Above options.max_samples the table (N·k·4 bytes) is not
// built and the plain LHS strata are used (random pairing correlations are
// O(1/√N) there, ≈ 0.003 at 10⁵).
//
// Thread-safety: DecorrelatedStrata is a pure function; CachedDecorrelatedStrata
// keeps the last table per process behind a mutex (safe from any thread).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace seedsim::montecarlo {

struct DecorrelatedLhsOptions {
  // Iman–Conover passes (each re-whitens and re-ranks); default 20 (at N = 40,
  // p = 39: max |r| 0.55 plain, 0.12 after 20 passes, 0.13 after 8).
  int iterations = 20;
  // Largest N with a correlation-controlled table; default 100000 (≈ 18 MB
  // for 45 parameters). Above it the strata are plain keyed LHS.
  std::uint64_t max_samples = 100000;
};

// strata[j][i]: stratum in [0, n) of sample i for parameter ids[j]; every
// strata[j] a permutation of [0, n).
using Strata = std::vector<std::vector<std::uint32_t>>;

Strata DecorrelatedStrata(std::uint64_t seed, std::uint64_t n, const std::vector<std::uint64_t>& ids,
                          const DecorrelatedLhsOptions& options = {});

// The same, cached: the last (seed, n, ids) table of the process is reused.
std::shared_ptr<const Strata> CachedDecorrelatedStrata(std::uint64_t seed, std::uint64_t n,
                                                       const std::vector<std::uint64_t>& ids,
                                                       const DecorrelatedLhsOptions& options = {});

// Largest |Spearman rank correlation| between two columns of a table (0 for
// fewer than 2 columns); for tests and reports.
double MaxRankCorrelation(const Strata& strata);

}  // namespace seedsim::montecarlo
