// seedsim::montecarlo — counter-based random draws.
//
// Every draw is a pure function of (master seed, sample index, parameter id):
// the triple is hashed with SplitMix64 finalisers (three chained rounds), so a
// sample's draws do not depend on any other sample, on the number of
// workers, on their order or on sharding. Normal deviates come from the
// inverse normal CDF (no rejection, no state). The Latin hypercube stratum of
// a sample is a keyed pseudo-random permutation of [0, N) evaluated at the
// sample index (a Feistel network with cycle walking), so it is derived
// counter-wise from the seed too.
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <string>

namespace seedsim::montecarlo {

std::uint64_t SplitMix64(std::uint64_t x);
// Hash of the triple; distinct triples give independent-looking outputs.
std::uint64_t CounterHash(std::uint64_t seed, std::uint64_t index, std::uint64_t id);
// Stable 64-bit id of a name (FNV-1a then SplitMix64): parameter ids are
// derived from the target's name, so adding a tolerance does not change the
// draws of the others.
std::uint64_t NameId(const std::string& name);
// Uniform in the open interval (0, 1), 53 bits.
double CounterUniform(std::uint64_t seed, std::uint64_t index, std::uint64_t id);

// Standard normal CDF and its inverse (Acklam's rational approximation
// refined by one Halley step on erfc: |error| < 1e-15 in practice).
double NormalCdf(double z);
double NormalQuantile(double u);

// The keyed permutation of [0, n): a bijection, evaluated at i < n.
std::uint64_t PermuteIndex(std::uint64_t i, std::uint64_t n, std::uint64_t key);

// kLatinHypercubeIc: Latin hypercube with Iman–Conover rank-correlation
// control (montecarlo/decorrelated_lhs.h); its strata depend on every
// parameter of the run, so SampleUniform cannot give them (DrawSample does).
enum class Sampling { kPlain, kLatinHypercube, kLatinHypercubeIc };

// The scene/store name of a sampling: "mc", "lhs", "lhs_ic".
const char* SamplingName(Sampling sampling);

// The uniform in (0, 1) used for parameter `id` of sample `index` out of
// `n` samples: plain Monte Carlo or Latin hypercube (stratum
// PermuteIndex(index, n, key(seed, id)) plus a uniform offset inside it).
// Throws std::invalid_argument for kLatinHypercubeIc.
double SampleUniform(Sampling sampling, std::uint64_t seed, std::uint64_t index, std::uint64_t n, std::uint64_t id);

}  // namespace seedsim::montecarlo
