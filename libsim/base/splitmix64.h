// SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number
// generators", OOPSLA 2014): the one copy of its constants in seedsim. Used to
// derive seeds and counter-based draws (montecarlo/counter_rng.h,
// sensors/noise.h, calibration seeds, dem::Rng seeding).
//
// Thread-safety: pure constexpr functions.
#pragma once

#include <cstdint>

namespace seedsim::base {

// The generator's state increment (the golden ratio's 64-bit Weyl constant).
inline constexpr std::uint64_t kSplitMix64Increment = 0x9E3779B97F4A7C15ull;

// SplitMix64's output function: a bijection of the 64-bit words.
constexpr std::uint64_t SplitMix64Mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// One generator step from state x: the output for state x + increment.
constexpr std::uint64_t SplitMix64(std::uint64_t x) { return SplitMix64Mix(x + kSplitMix64Increment); }

}  // namespace seedsim::base
