#include "sensors/noise.h"

#include <array>
#include <bit>
#include <cmath>
#include <numbers>

#include "base/splitmix64.h"

#if defined(__x86_64__) && defined(__GNUC__)
// GCC 12 warns (wrongly) of the deliberately undefined vectors inside the
// AVX-512 intrinsics' own header.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop
#endif

namespace seedsim::sensors {

namespace {

constexpr std::uint64_t kGolden = base::kSplitMix64Increment;  // SplitMix64's Weyl increment

// SplitMix64's output function (a bijection of the 64-bit words).
constexpr std::uint64_t Mix64(std::uint64_t z) { return base::SplitMix64Mix(z); }

// Uniform in [0, 1) from the top 53 bits.
inline double Unit(std::uint64_t bits) { return double(bits >> 11) * 0x1.0p-53; }
// Uniform in (0, 1] from the top 53 bits (for logarithms).
inline double UnitOpenAtZero(std::uint64_t bits) { return double((bits >> 11) + 1) * 0x1.0p-53; }

inline double Density(double x) { return std::exp(-0.5 * x * x); }  // unnormalised normal density

constexpr int kLayers = 256;

// The ziggurat: layer 0 is the base strip (the rectangle [0, r) × [0, f(r))
// and the tail beyond r, together of area v); layer i >= 1 the rectangle of
// width x[i] between heights f(x[i]) and f(x[i+1]), also of area v; x[1] = r,
// x[256] = 0, x[0] = v / f(r).
struct Ziggurat {
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers + 1> f{};  // f[i] = Density(x[i]), i >= 1
  double r = 0.0;

  Ziggurat() {
    // Solve for the r at which the 255 rectangles above the base, each of
    // the base's area v(r), end exactly at the density's top (bisection:
    // too small an r runs out of height before layer 255, too large an r
    // leaves the top layer too big).
    double lo = 3.4, hi = 3.9;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (mid == lo || mid == hi) break;
      (TopExcess(mid) > 0.0 ? hi : lo) = mid;
    }
    r = 0.5 * (lo + hi);
    const double v = Area(r);
    x[1] = r;
    for (int i = 1; i < kLayers - 1; ++i) x[i + 1] = std::sqrt(-2.0 * std::log(Density(x[i]) + v / x[i]));
    x[kLayers] = 0.0;
    x[0] = v / Density(r);
    for (int i = 1; i <= kLayers; ++i) f[i] = Density(x[i]);
    f[0] = 0.0;  // unused: layer 0 has no wedge
  }
  // Area of each layer for a base at r: r f(r) + ∫_r^∞ f.
  static double Area(double r) {
    return r * Density(r) + std::sqrt(std::numbers::pi / 2) * std::erfc(r / std::numbers::sqrt2);
  }
  // x[255] (1 − f(x[255])) − v: the top layer's excess area; −1 if the
  // layers reach the top before layer 255.
  static double TopExcess(double r) {
    const double v = Area(r);
    double xi = r;
    for (int i = 1; i < kLayers - 1; ++i) {
      const double h = Density(xi) + v / xi;
      if (h >= 1.0) return -1.0;
      xi = std::sqrt(-2.0 * std::log(h));
    }
    return xi * (1.0 - Density(xi)) - v;
  }
};

const Ziggurat& Table() {
  static const Ziggurat z;  // built once (thread-safe static initialisation)
  return z;
}

// The slow part of the ziggurat: the base layer's tail, a wedge test, and
// the retries, with further words from the sub-stream of (key, index).
[[gnu::noinline]] double SlowNormal(const Ziggurat& zg, std::uint64_t bits) {
  std::uint64_t sub = Mix64(bits ^ 0xD1B54A32D192ED03ull);  // sub-stream state
  auto next = [&sub] {
    sub += kGolden;
    return Mix64(sub);
  };
  for (;;) {
    const unsigned i = unsigned(bits & (kLayers - 1));
    const bool negative = (bits >> 8) & 1u;
    const double z = Unit(bits) * zg.x[i];
    if (z < zg.x[i + 1]) return negative ? -z : z;
    if (i == 0) {
      // Tail beyond r (Marsaglia 1964): r + a with a = −ln(U1)/r, accepted if
      // 2 (−ln U2) >= a².
      double a, b;
      do {
        a = -std::log(UnitOpenAtZero(next())) / zg.r;
        b = -std::log(UnitOpenAtZero(next()));
      } while (b + b < a * a);
      return negative ? -(zg.r + a) : zg.r + a;
    }
    // Wedge: a uniform height within the layer against the density at z.
    const double y = zg.f[i] + Unit(next()) * (zg.f[i + 1] - zg.f[i]);
    if (y < Density(z)) return negative ? -z : z;
    bits = next();
  }
}

}  // namespace

std::uint64_t NoiseStreamKey(std::uint64_t noise_seed, std::uint64_t stream) {
  return Mix64(Mix64(noise_seed + kGolden) ^ (stream * 0xC2B2AE3D27D4EB4Full + 0x165667B19E3779F9ull));
}

namespace {
// Draw `index` of stream `key`. Fast path (about 99 % of draws): the point
// lies in the layer's part wholly under the density.
inline double Draw(const Ziggurat& zg, std::uint64_t key, std::uint64_t index) {
  const std::uint64_t bits = Mix64(key + index * kGolden);
  const unsigned i = unsigned(bits & (kLayers - 1));
  const double z = Unit(bits) * zg.x[i];
  if (z < zg.x[i + 1]) [[likely]]  // the sign from bit 8, without a branch (it is a coin toss)
    return std::bit_cast<double>(std::bit_cast<std::uint64_t>(z) ^ (((bits >> 8) & 1u) << 63));
  return SlowNormal(zg, bits);
}
}  // namespace

double StandardNormal(std::uint64_t key, std::uint64_t index) { return Draw(Table(), key, index); }

namespace {
#if defined(__x86_64__) && defined(__GNUC__)
// Eight draws at a time with AVX-512 (F + DQ: 64-bit multiplies and
// conversions), where the processor has it: the same operations lane by lane
// as Draw's fast path (Mix64's integer steps; an exact conversion of 53 bits,
// an exact scaling by 2^-53 and one rounded product with x[i]; the
// comparison; the sign bit), so the same values; a lane outside the fast
// path goes to SlowNormal as in Draw. Returns the draws made (a multiple of 8).
[[gnu::target("avx512f,avx512dq")]] std::size_t DrawsAvx512(const Ziggurat& zg, std::uint64_t key, std::uint64_t first,
                                                            std::size_t count, double* out) {
  const __m512i golden = _mm512_set1_epi64(std::int64_t(kGolden));
  const __m512i m1 = _mm512_set1_epi64(std::int64_t(0xBF58476D1CE4E5B9ull));
  const __m512i m2 = _mm512_set1_epi64(std::int64_t(0x94D049BB133111EBull));
  const __m512i lane = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
  const __m512i layer_mask = _mm512_set1_epi64(kLayers - 1);
  const __m512i one = _mm512_set1_epi64(1);
  const __m512d scale = _mm512_set1_pd(0x1.0p-53);
  const std::size_t whole = count & ~std::size_t(7);
  for (std::size_t j = 0; j < whole; j += 8) {
    const __m512i index = _mm512_add_epi64(_mm512_set1_epi64(std::int64_t(first + j)), lane);
    __m512i z = _mm512_add_epi64(_mm512_set1_epi64(std::int64_t(key)), _mm512_mullo_epi64(index, golden));
    z = _mm512_mullo_epi64(_mm512_xor_si512(z, _mm512_srli_epi64(z, 30)), m1);
    z = _mm512_mullo_epi64(_mm512_xor_si512(z, _mm512_srli_epi64(z, 27)), m2);
    const __m512i bits = _mm512_xor_si512(z, _mm512_srli_epi64(z, 31));
    const __m512i i = _mm512_and_si512(bits, layer_mask);
    const __m512d x_i = _mm512_i64gather_pd(i, zg.x.data(), 8);
    const __m512d x_next = _mm512_i64gather_pd(_mm512_add_epi64(i, one), zg.x.data(), 8);
    const __m512d u = _mm512_mul_pd(_mm512_cvtepu64_pd(_mm512_srli_epi64(bits, 11)), scale);
    const __m512d v = _mm512_mul_pd(u, x_i);
    const __mmask8 fast = _mm512_cmp_pd_mask(v, x_next, _CMP_LT_OQ);
    const __m512i sign = _mm512_slli_epi64(_mm512_and_si512(_mm512_srli_epi64(bits, 8), one), 63);
    _mm512_storeu_pd(out + j, _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(v), sign)));
    if (fast != 0xFF) [[unlikely]] {
      alignas(64) std::uint64_t b[8];
      _mm512_store_si512(b, bits);
      for (int q = 0; q < 8; ++q)
        if (!((fast >> q) & 1)) out[j + q] = SlowNormal(zg, b[q]);
    }
  }
  return whole;
}

bool HasAvx512() {
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
  return has;
}
#endif
}  // namespace

void StandardNormals(std::uint64_t key, std::uint64_t first, std::size_t count, double* out) {
  const Ziggurat& zg = Table();
  std::size_t j = 0;
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx512()) j = DrawsAvx512(zg, key, first, count, out);
#endif
  for (; j < count; ++j) out[j] = Draw(zg, key, first + j);
}

}  // namespace seedsim::sensors
