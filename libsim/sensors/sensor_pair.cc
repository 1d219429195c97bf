#include "sensors/sensor_pair.h"

#include "sensors/noise.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <type_traits>

namespace seedsim::sensors {

namespace {
constexpr double kG = 9.80665;  // m/s²
// Samples between exact re-evaluations of the rotation recurrence of the
// tray's sinusoid (its rounding drift stays at ~1e-13 of the amplitude).
constexpr std::size_t kResyncSamples = 1024;
// Noise samples drawn at once (sensors/noise.h's StandardNormals).
constexpr std::size_t kNoiseBlock = 256;

void Check(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("sensor model: ") + what);
}

// Coefficients of SecondOrderLowPass: H(s) = w0² / (s² + 2 ζ w0 s + w0²),
// bilinear with pre-warping at w0.
struct LowPass2 {
  double b0 = 0, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
  LowPass2() = default;
  LowPass2(double dt_s, double f0_hz, double zeta) {
    Check(dt_s > 0 && f0_hz > 0 && zeta > 0, "low-pass needs dt > 0, f0 > 0, zeta > 0");
    Check(f0_hz < 0.5 / dt_s, "low-pass corner must be below the Nyquist frequency");
    const double w0 = 2 * std::numbers::pi * f0_hz;
    const double k = w0 / std::tan(w0 * dt_s / 2);  // 2/T pre-warped
    const double a0 = k * k + 2 * zeta * w0 * k + w0 * w0;
    b0 = w0 * w0 / a0;
    b1 = 2 * b0;
    b2 = b0;
    a1 = 2 * (w0 * w0 - k * k) / a0;
    a2 = (k * k - 2 * zeta * w0 * k + w0 * w0) / a0;
  }
};

// The state of one LowPass2 (direct form I), started at rest at x0 (the
// steady state of a constant input x0).
struct LowPass2State {
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  void Rest(double x0) { x1 = x2 = y1 = y2 = x0; }
  double Step(const LowPass2& c, double v) {
    const double y = c.b0 * v + c.b1 * x1 + c.b2 * x2 - c.a1 * y1 - c.a2 * y2;
    x2 = x1;
    x1 = v;
    y2 = y1;
    y1 = y;
    return y;
  }
};

// Two LowPass2 filters side by side in one SSE2 register pair: lane by lane
// the same operations in the same order as LowPass2State::Step (the target
// has no fused multiply-add to contract them into), so the same results.
typedef double Lanes2 __attribute__((vector_size(16)));
struct LowPass2Pair {
  Lanes2 b0, b1, b2, a1, a2;
  LowPass2Pair(const LowPass2& l, const LowPass2& r)
      : b0{l.b0, r.b0}, b1{l.b1, r.b1}, b2{l.b2, r.b2}, a1{l.a1, r.a1}, a2{l.a2, r.a2} {}
};
struct LowPass2PairState {
  Lanes2 x1{}, x2{}, y1{}, y2{};
  void Rest(Lanes2 x0) { x1 = x2 = y1 = y2 = x0; }
  Lanes2 Step(const LowPass2Pair& c, Lanes2 v) {
    const Lanes2 y = c.b0 * v + c.b1 * x1 + c.b2 * x2 - c.a1 * y1 - c.a2 * y2;
    x2 = x1;
    x1 = v;
    y2 = y1;
    y1 = y;
    return y;
  }
};

// Streaming delay by delay_s (linear interpolation) of a record of `size`
// samples whose first sample is held before it and whose last is held after
// it: Out(i) is what delaying the whole record at once would give at sample
// i. Samples enter by Push (0, 1, ...); Out(i) needs those up to
// min(size − 1, i + Lookahead()) pushed, and the ring keeps `history`
// samples behind the newest.
class DelayLine {
 public:
  DelayLine(double dt_s, double delay_s, std::size_t size, std::size_t lookahead_all)
      : shift_(delay_s / dt_s), size_(size) {
    const double reach = std::min(std::ceil(std::fabs(shift_)), double(size_));
    std::size_t cap = 1;
    while (cap < std::size_t(reach) + lookahead_all + 4) cap <<= 1;
    ring_.assign(cap, 0.0);
    mask_ = cap - 1;
  }
  // Samples beyond i that Out(i) reads (negative delays read ahead).
  static std::size_t Lookahead(double dt_s, double delay_s, std::size_t size) {
    const double shift = delay_s / dt_s;
    return shift < 0.0 ? std::size_t(std::min(std::ceil(-shift) + 1.0, double(size))) : 0;
  }
  void Push(double x) {
    if (pushed_ == 0) first_ = x;
    ring_[pushed_ & mask_] = x;
    ++pushed_;
  }
  double Out(std::size_t i) const {
    if (shift_ == 0.0) return ring_[i & mask_];
    const double src = double(i) - shift_;
    if (src <= 0.0) return first_;
    if (src >= double(size_ - 1)) return ring_[(size_ - 1) & mask_];
    const std::size_t j = std::size_t(src);
    const double w = src - double(j);
    const double xj = ring_[j & mask_];
    return xj + w * (ring_[(j + 1) & mask_] - xj);
  }

 private:
  double shift_;
  std::size_t size_;
  std::vector<double> ring_;
  std::size_t mask_ = 0, pushed_ = 0;
  double first_ = 0.0;
};

// Adds the output bias and clips at the rails, counting what was clipped.
struct Clipper {
  double bias_v, low_v, high_v;
  double min_v = 1e300, max_v = -1e300;
  std::size_t clipped = 0;
  double operator()(double v) {
    const double x = v + bias_v;
    min_v = std::min(min_v, x);
    max_v = std::max(max_v, x);
    if (x < low_v || x > high_v) {
      ++clipped;
      return std::clamp(x, low_v, high_v);
    }
    return x;
  }
  ClipStats Stats() const {
    ClipStats c;
    c.min_v = min_v;
    c.max_v = max_v;
    c.margin_low_v = min_v - low_v;
    c.margin_high_v = high_v - max_v;
    c.clipped_samples = clipped;
    return c;
  }
};
}  // namespace

void SecondOrderLowPass(std::vector<double>& x, double dt_s, double f0_hz, double zeta, std::optional<double> start) {
  const LowPass2 c(dt_s, f0_hz, zeta);
  if (x.empty()) return;
  // Start at rest at `start` (steady state of a DC input; default the first sample).
  LowPass2State s;
  s.Rest(start.value_or(x[0]));
  for (double& v : x) v = s.Step(c, v);
}

SensorParams AtTemperature(const SensorParams& nominal, double sensitivity_tc_per_k, double temperature_c,
                           double reference_c) {
  SensorParams p = nominal;
  if (temperature_c != reference_c) p.sensitivity_v_per_n *= 1.0 + sensitivity_tc_per_k * (temperature_c - reference_c);
  return p;
}

SensorPairOptions MismatchedPair(const SensorParams& nominal, double sensitivity_rel, double mass_rel,
                                 double natural_freq_rel, double phase_deg, double freq_hz) {
  SensorPairOptions o;
  o.sensor1 = nominal;
  o.sensor2 = nominal;
  o.sensor2.sensitivity_v_per_n *= 1.0 + sensitivity_rel;
  o.sensor2.carried_mass_kg *= 1.0 + mass_rel;
  o.sensor2.natural_freq_hz *= 1.0 + natural_freq_rel;
  o.sensor2.delay_s += phase_deg / 360.0 / freq_hz;
  return o;
}

// One pass over the pre-roll and the record computes every signal at once.
// Per sample: the tray's acceleration (rotation recurrence, re-evaluated
// exactly every kResyncSamples samples); three cantilever responses (sensor
// 1 with the seeds, sensor 1 and sensor 2 on the inertia force alone: sensor
// 2 carries no seeds, so its noisy output and its part of the inertia
// residue share one response); their delays (ring buffers, only if a sensor
// has a delay); each sensor's noise (counter-based normals, noise.h) and its
// band-limit; three front-end low-passes (sensor 1 and sensor 2 with noise,
// and the difference of the inertia parts: the front end is linear and
// time-invariant, and its start at rest at the first sample is linear in the
// input, so its response to the difference is the difference of its
// responses, to rounding); bias and rails. Each filter sees the same samples
// in the same order as when it ran over the whole record separately, so the
// deterministic part differs from that only by the recurrence's rounding.
SensorSignals SimulateSensors(const spice::Waveform& force, const Vibration& vib,
                              const SensorPairOptions& o) {
  Check(force.dt_s > 0 && !force.values.empty(), "force waveform is empty");
  Check(vib.freq_hz > 0 && vib.amp_m >= 0, "vibration needs f > 0 and A >= 0");
  const std::size_t n = force.values.size();
  const double dt = force.dt_s;
  const double w = 2 * std::numbers::pi * vib.freq_hz;
  Check(o.frontend_bandwidth_hz == 0.0 || (o.frontend_bandwidth_hz > 0.0 && o.frontend_bandwidth_hz < 0.5 / dt),
        "front-end bandwidth must be 0 (unlimited) or in (0, Nyquist)");
  Check(o.rail_low_v < o.rail_high_v, "front-end rails need rail_low_v < rail_high_v");
  Check(o.preroll_s >= 0.0, "sensor pre-roll must be >= 0");
  // Samples the filters run before the record (SensorPairOptions::preroll_s).
  const auto pre = std::size_t(std::ceil(o.preroll_s / dt - 1e-9));
  const std::size_t total = pre + n;
  const SensorParams& p1 = o.sensor1;
  const SensorParams& p2 = o.sensor2;
  for (const SensorParams* p : {&p1, &p2})
    Check(p->natural_freq_hz > 0 && p->damping_ratio > 0, "sensor natural frequency and damping must be > 0");
  const LowPass2 mech1(dt, p1.natural_freq_hz, p1.damping_ratio), mech2(dt, p2.natural_freq_hz, p2.damping_ratio);
  const bool noise1 = p1.noise_v_per_sqrt_hz > 0, noise2 = p2.noise_v_per_sqrt_hz > 0;
  const LowPass2 noise_lp = noise1 || noise2 ? LowPass2(dt, o.noise_bandwidth_hz, std::sqrt(0.5)) : LowPass2();
  const bool frontend = o.frontend_bandwidth_hz > 0.0;
  const LowPass2 fe = frontend ? LowPass2(dt, o.frontend_bandwidth_hz, std::sqrt(0.5)) : LowPass2();
  // White noise of density e_n sampled at fs has σ = e_n √(fs/2); then band-limited.
  const double sigma1_v = p1.noise_v_per_sqrt_hz * std::sqrt(0.5 / dt);
  const double sigma2_v = p2.noise_v_per_sqrt_hz * std::sqrt(0.5 / dt);
  const std::uint64_t key1 = NoiseStreamKey(o.noise_seed, 1), key2 = NoiseStreamKey(o.noise_seed, 2);

  SensorSignals s;
  s.sensor1_v = {force.t0_s, dt, std::vector<double>(n)};
  s.sensor2_v = {force.t0_s, dt, std::vector<double>(n)};
  s.residual_inertia_v = {force.t0_s, dt, std::vector<double>(n)};
  s.inertia_n = {force.t0_s, dt, std::vector<double>(n)};
  double* const out1 = s.sensor1_v.values.data();
  double* const out2 = s.sensor2_v.values.data();
  double* const residual = s.residual_inertia_v.values.data();
  double* const inertia = s.inertia_n.values.data();
  const double* const seed_force = force.values.data();
  Clipper clip1{p1.output_bias_v, o.rail_low_v, o.rail_high_v};
  Clipper clip2{p2.output_bias_v, o.rail_low_v, o.rail_high_v};

  const double g = o.include_gravity ? kG : 0.0;
  const double m1 = p1.carried_mass_kg, m2 = p2.carried_mass_kg;
  const double s1 = p1.sensitivity_v_per_n, s2 = p2.sensitivity_v_per_n;
  const double accel_amp = -vib.amp_m * w * w;  // a(t) = d²/dt² of A sin(ωt) = accel_amp sin(ωt)
  const double rot_c = std::cos(w * dt), rot_s = std::sin(w * dt);
  const bool delayed = p1.delay_s != 0.0 || p2.delay_s != 0.0;
  // With a delay, the back end (delay onwards) runs `look` samples behind the
  // cantilevers when a negative delay reads ahead.
  const std::size_t look =
      delayed ? std::max(DelayLine::Lookahead(dt, p1.delay_s, total), DelayLine::Lookahead(dt, p2.delay_s, total)) : 0;
  // A sensor without a delay, when the back end does not run behind, reads
  // its cantilevers directly (a delay line of shift 0 returns the sample
  // just pushed).
  const bool direct1 = p1.delay_s == 0.0 && look == 0, direct2 = p2.delay_s == 0.0 && look == 0;
  std::optional<DelayLine> seeded1, bare1, bare2;
  if (delayed) {
    seeded1.emplace(dt, p1.delay_s, total, look);
    bare1.emplace(dt, p1.delay_s, total, look);
    bare2.emplace(dt, p2.delay_s, total, look);
  }

  // Sensor 1 with the seeds and sensor 2 run side by side, one in each lane
  // of a Lanes2 (their cantilevers, their noise band-limits, their front
  // ends, their bias); sensor 1's bare cantilever and the residue's front end
  // alone.
  auto run = [&](auto with_delay) {
    constexpr bool kDelayed = decltype(with_delay)::value;
    double sn = 0.0, cs = 1.0;  // sin, cos of ω t at the current sample
    const LowPass2Pair mech_pair(mech1, mech2), noise_pair(noise_lp, noise_lp), fe_pair(fe, fe);
    const Lanes2 mass{m1, m2}, sens{s1, s2};
    LowPass2PairState m_seeded1_bare2, nz12, fe_seeded1_noisy2;
    LowPass2State m_bare1, fe_diff;
    Lanes2 y_pair{};       // cantilever outputs at sample k: sensor 1 with the seeds, sensor 2
    double y_bare1 = 0.0;  // sensor 1's cantilever without the seeds
    // The noise of a block of samples, drawn ahead of the block's loop
    // (sigma times the standard normal; the record's first sample 0).
    double noise_block1[kNoiseBlock], noise_block2[kNoiseBlock];
    std::size_t block_end = pre;  // the back end's samples below it have their noise drawn
    for (std::size_t k = 0; k < total + look; ++k) {
      if (k < total) {
        // Cantilevers: m (g + a) (+ the seeds on sensor 1; the record's first
        // sample over the pre-roll), started at rest at the first sample.
        if (k % kResyncSamples == 0) {
          const double t = k < pre ? vib.start_s + force.t0_s - double(pre - k) * dt
                                   : vib.start_s + force.t0_s + double(k - pre) * dt;
          sn = std::sin(w * t);
          cs = std::cos(w * t);
        } else {
          const double next = sn * rot_c + cs * rot_s;
          cs = cs * rot_c - sn * rot_s;
          sn = next;
        }
        const double a = accel_amp * sn;
        const Lanes2 f = mass * (g + a);  // m1 (g + a), m2 (g + a)
        const Lanes2 f_pair{f[0] + seed_force[k < pre ? 0 : k - pre], f[1]};
        if (k == 0) {
          m_seeded1_bare2.Rest(f_pair);
          m_bare1.Rest(f[0]);
        }
        y_pair = m_seeded1_bare2.Step(mech_pair, f_pair);
        y_bare1 = m_bare1.Step(mech1, f[0]);
        if constexpr (kDelayed) {
          if (!direct1) {
            seeded1->Push(y_pair[0]);
            bare1->Push(y_bare1);
          }
          if (!direct2) bare2->Push(y_pair[1]);
        }
        if (k >= pre) inertia[k - pre] = m1 * a;
      }
      if (kDelayed && k < look) continue;
      const std::size_t i = k - look;  // the back end's sample
      Lanes2 v;  // sensor 1 with the seeds, sensor 2 (its inertia part; with its noise below)
      double v_bare1;
      if constexpr (kDelayed) {
        v = sens * Lanes2{direct1 ? y_pair[0] : seeded1->Out(i), direct2 ? y_pair[1] : bare2->Out(i)};
        v_bare1 = s1 * (direct1 ? y_bare1 : bare1->Out(i));
      } else {
        v = sens * y_pair;
        v_bare1 = s1 * y_bare1;
      }
      // The front end is linear: the inertia residue is its response to the
      // difference of the two sensors' inertia parts.
      const double v_diff = v_bare1 - v[1];
      if (i >= pre) {
        // Noise over the record only, its band-limit started at rest at 0
        // (the record's first noise sample is 0).
        const std::size_t r = i - pre;
        if ((noise1 || noise2) && i == block_end) {
          const std::size_t count = std::min(kNoiseBlock, n - r);
          auto draw = [&](std::uint64_t key, double sigma, double* block) {
            StandardNormals(key, r, count, block);
            for (std::size_t j = 0; j < count; ++j) block[j] *= sigma;
            if (r == 0) block[0] = 0.0;
          };
          if (noise1) draw(key1, sigma1_v, noise_block1);
          if (noise2) draw(key2, sigma2_v, noise_block2);
          block_end = i + count;
        }
        const std::size_t b = r % kNoiseBlock;
        if (noise1 && noise2) {
          v += nz12.Step(noise_pair, Lanes2{noise_block1[b], noise_block2[b]});
        } else if (noise1 || noise2) {
          const Lanes2 nz = nz12.Step(noise_pair, Lanes2{noise1 ? noise_block1[b] : 0.0, noise2 ? noise_block2[b] : 0.0});
          if (noise1) v[0] += nz[0];
          if (noise2) v[1] += nz[1];
        }
      }
      Lanes2 out = v;
      double out_diff = v_diff;
      if (frontend) {
        if (i == 0) {
          fe_seeded1_noisy2.Rest(v);
          fe_diff.Rest(v_diff);
        }
        out = fe_seeded1_noisy2.Step(fe_pair, v);
        out_diff = fe_diff.Step(fe, v_diff);
      }
      if (i < pre) continue;
      const std::size_t r = i - pre;
      out1[r] = out[0];  // bias and rails below
      out2[r] = out[1];
      residual[r] = out_diff;
    }
  };
  if (delayed)
    run(std::true_type{});
  else
    run(std::false_type{});
  // Bias and rails in a pass of their own (the same operations in the same
  // order as in the main loop, where the clippers' extremes were a chain
  // through memory).
  auto bias_and_rails = [n](double* x, Clipper& clip) {
    Clipper c = clip;
    for (std::size_t r = 0; r < n; ++r) x[r] = c(x[r]);
    clip = c;
  };
  bias_and_rails(out1, clip1);
  bias_and_rails(out2, clip2);
  s.clip1 = clip1.Stats();
  s.clip2 = clip2.Stats();
  return s;
}

}  // namespace seedsim::sensors
