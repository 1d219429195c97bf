#include "montecarlo/counter_rng.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "base/splitmix64.h"

namespace seedsim::montecarlo {

std::uint64_t SplitMix64(std::uint64_t x) { return base::SplitMix64(x); }

std::uint64_t CounterHash(std::uint64_t seed, std::uint64_t index, std::uint64_t id) {
  std::uint64_t h = SplitMix64(seed ^ 0x6A09E667F3BCC908ull);
  h = SplitMix64(h ^ index);
  h = SplitMix64(h ^ SplitMix64(id + 0xBB67AE8584CAA73Bull));
  return h;
}

std::uint64_t NameId(const std::string& name) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : name) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return SplitMix64(h);
}

double CounterUniform(std::uint64_t seed, std::uint64_t index, std::uint64_t id) {
  const std::uint64_t bits = CounterHash(seed, index, id) >> 11;  // 53 bits
  return (double(bits) + 0.5) * 0x1.0p-53;
}

double NormalCdf(double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); }

double NormalQuantile(double u) {
  if (!(u > 0.0)) return -std::numeric_limits<double>::infinity();
  if (!(u < 1.0)) return std::numeric_limits<double>::infinity();
  // Rational approximations (central region and tails), relative error ~1e-9.
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425;
  double x;
  if (u < lo) {
    const double q = std::sqrt(-2 * std::log(u));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (u <= 1 - lo) {
    const double q = u - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - u));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  // One Halley step against the exact CDF.
  const double e = NormalCdf(x) - u;
  const double g = e * std::sqrt(2 * std::numbers::pi) * std::exp(x * x / 2);
  return x - g / (1 + x * g / 2);
}

std::uint64_t PermuteIndex(std::uint64_t i, std::uint64_t n, std::uint64_t key) {
  if (n <= 1) return 0;
  int bits = 0;
  while ((std::uint64_t(1) << bits) < n) ++bits;
  const int half = (bits + 1) / 2;
  const std::uint64_t mask = (std::uint64_t(1) << half) - 1;
  std::uint64_t x = i;
  // Balanced Feistel network on 2*half bits; cycle walking keeps it in [0, n).
  do {
    std::uint64_t l = x >> half, r = x & mask;
    for (std::uint64_t round = 0; round < 4; ++round) {
      const std::uint64_t f = SplitMix64(key ^ (round * 0x9E3779B97F4A7C15ull) ^ r) & mask;
      const std::uint64_t nl = r;
      r = l ^ f;
      l = nl;
    }
    x = (l << half) | r;
  } while (x >= n);
  return x;
}

const char* SamplingName(Sampling sampling) {
  switch (sampling) {
    case Sampling::kPlain: return "mc";
    case Sampling::kLatinHypercube: return "lhs";
    case Sampling::kLatinHypercubeIc: return "lhs_ic";
  }
  return "?";
}

double SampleUniform(Sampling sampling, std::uint64_t seed, std::uint64_t index, std::uint64_t n, std::uint64_t id) {
  if (sampling == Sampling::kLatinHypercubeIc)
    throw std::invalid_argument("SampleUniform: lhs_ic strata depend on every parameter; use DrawSample");
  const double u = CounterUniform(seed, index, id);
  if (sampling == Sampling::kPlain || n <= 1) return u;
  const std::uint64_t key = CounterHash(seed, 0xFFFFFFFFFFFFFFFFull, id);
  const std::uint64_t stratum = PermuteIndex(index, n, key);
  return (double(stratum) + u) / double(n);
}

}  // namespace seedsim::montecarlo
