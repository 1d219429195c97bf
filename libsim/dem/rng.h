// seedsim::dem::Rng — small, fully specified PRNG (splitmix64 seeding +
// xoshiro256**), so a recorded seed gives the same numbers on every platform
// (std:: distributions are implementation-defined).
#pragma once

#include <cmath>
#include <cstdint>

#include "base/splitmix64.h"

namespace seedsim::dem {

class Rng {
 public:
  explicit Rng(uint64_t seed) {
    uint64_t x = seed;
    for (auto& v : s_) {
      x += base::kSplitMix64Increment;
      v = base::SplitMix64Mix(x);
    }
  }
  uint64_t Next() {
    const uint64_t r = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return r;
  }
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Standard normal (Box–Muller, one value per call).
  double Normal() {
    double u1 = Uniform();
    while (u1 <= 0) u1 = Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // Uniformly distributed unit quaternion (Shoemake), (w, x, y, z).
  void Quaternion(double q[4]) {
    const double u1 = Uniform(), u2 = 6.283185307179586 * Uniform(), u3 = 6.283185307179586 * Uniform();
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    q[0] = a * std::sin(u2);
    q[1] = a * std::cos(u2);
    q[2] = b * std::sin(u3);
    q[3] = b * std::cos(u3);
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

}  // namespace seedsim::dem
