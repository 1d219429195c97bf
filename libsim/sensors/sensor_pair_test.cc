// Sensor pair: the cantilever response against its transfer function, the
// inertia cancellation and the residue each kind of mismatch predicts.
#include "sensors/sensor_pair.h"
#include "sensors/noise.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

namespace seedsim::sensors {
namespace {

// Amplitude of the f_hz component of x over whole periods at the end.
double Amplitude(const std::vector<double>& x, double dt, double f_hz, double from_s) {
  const std::size_t i0 = std::size_t(from_s / dt);
  const double period = 1.0 / f_hz;
  const std::size_t n = std::size_t(std::floor((double(x.size() - 1 - i0) * dt) / period) * period / dt);
  double c = 0, s = 0;
  for (std::size_t i = i0; i < i0 + n; ++i) {
    const double t = double(i) * dt;
    c += x[i] * std::cos(2 * std::numbers::pi * f_hz * t);
    s += x[i] * std::sin(2 * std::numbers::pi * f_hz * t);
  }
  return 2.0 * std::hypot(c, s) / double(n);
}

std::vector<double> Sine(double f, double dt, std::size_t n) {
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = std::sin(2 * std::numbers::pi * f * double(i) * dt);
  return x;
}

TEST(SecondOrderLowPass, MatchesTransferFunction) {
  const double dt = 2e-5, f0 = 800.0, zeta = 0.05;
  for (double f : {11.0, 200.0, 800.0, 3000.0}) {
    std::vector<double> x = Sine(f, dt, 100000);
    SecondOrderLowPass(x, dt, f0, zeta);
    // The bilinear transform pre-warped at f0 maps digital f to analog
    // f0 tan(pi f dt) / tan(pi f0 dt): exact at f0 and at DC.
    const double r = std::tan(std::numbers::pi * f * dt) / std::tan(std::numbers::pi * f0 * dt);
    const double expected = 1.0 / std::sqrt((1 - r * r) * (1 - r * r) + (2 * zeta * r) * (2 * zeta * r));
    EXPECT_NEAR(Amplitude(x, dt, f, 1.0), expected, 0.01 * expected) << "f=" << f;
  }
  std::vector<double> dc(1000, 3.0);
  SecondOrderLowPass(dc, dt, f0, zeta);
  EXPECT_NEAR(dc.back(), 3.0, 1e-12);
}

spice::Waveform SeedForce(double f, double dt, std::size_t n, double weight) {
  spice::Waveform w{0.0, dt, std::vector<double>(n)};
  for (std::size_t i = 0; i < n; ++i)
    w.values[i] = weight * (1.0 + 0.8 * std::sin(2 * std::numbers::pi * f * double(i) * dt + 1.0));
  return w;
}

TEST(SensorPair, MatchedSensorsCancelInertiaExactly) {
  SensorParams p;
  SensorPairOptions o;
  o.sensor1 = o.sensor2 = p;
  Vibration v{13.0, 5e-3};
  SensorSignals s = SimulateSensors(SeedForce(13.0, 2e-5, 50001, 0.5), v, o);
  double max_residual = 0;
  for (double r : s.residual_inertia_v.values) max_residual = std::max(max_residual, std::fabs(r));
  EXPECT_EQ(max_residual, 0.0);
  // The difference is the seed force through the sensor: mean S * W.
  double mean = 0;
  for (std::size_t i = 0; i < s.sensor1_v.values.size(); ++i)
    mean += s.sensor1_v.values[i] - s.sensor2_v.values[i];
  mean /= double(s.sensor1_v.values.size());
  EXPECT_NEAR(mean, p.sensitivity_v_per_n * 0.5, 2e-3 * p.sensitivity_v_per_n * 0.5);
  // The inertia force is m A ω² in amplitude.
  const double w = 2 * std::numbers::pi * 13.0;
  EXPECT_NEAR(Amplitude(s.inertia_n.values, 2e-5, 13.0, 0.2), p.carried_mass_kg * 5e-3 * w * w, 1e-3);
}

TEST(SensorPair, SensitivityDriftsByItsTempco) {
  SensorParams p;
  const SensorParams same = AtTemperature(p, 5e-5, 27.0);
  EXPECT_EQ(same.sensitivity_v_per_n, p.sensitivity_v_per_n);
  const SensorParams hot = AtTemperature(p, 5e-5, 67.0);
  EXPECT_DOUBLE_EQ(hot.sensitivity_v_per_n, p.sensitivity_v_per_n * (1.0 + 5e-5 * 40.0));
  EXPECT_EQ(hot.carried_mass_kg, p.carried_mass_kg);
  // Through the simulation: the seed part of the difference scales with S.
  auto seed_mean = [](const SensorParams& s) {
    SensorPairOptions o;
    o.sensor1 = o.sensor2 = s;
    const SensorSignals sig = SimulateSensors(SeedForce(13.0, 2e-5, 50001, 0.5), Vibration{13.0, 5e-3}, o);
    double mean = 0;
    for (std::size_t i = 0; i < sig.sensor1_v.values.size(); ++i) mean += sig.sensor1_v.values[i] - sig.sensor2_v.values[i];
    return mean / double(sig.sensor1_v.values.size());
  };
  EXPECT_NEAR(seed_mean(hot) / seed_mean(p), 1.0 + 5e-5 * 40.0, 1e-9);
}

TEST(SensorPair, MismatchResidueFollowsAnalysis) {
  SensorParams p;
  const double f = 11.0, amp = 4e-3, w = 2 * std::numbers::pi * f;
  const double inertia_v = p.sensitivity_v_per_n * p.carried_mass_kg * amp * w * w;
  Vibration v{f, amp};
  const spice::Waveform force = SeedForce(f, 2e-5, 50001, 0.5);
  struct Case {
    double ds, dm, dfn, phase_deg, expected_rel;
  };
  // Below the natural frequency the mechanical response is ~1, so:
  //   δS or δm of ε -> residue ε S m A ω²; a phase error φ -> 2 sin(φ/2) S m A ω²;
  //   a δf_n of ε changes H(f) = 1/(1 − r² + 2jζr) (r = f/f_n): residue |ΔH|.
  auto H = [&](double fn) {
    const double r = f / fn;
    return 1.0 / std::complex<double>(1 - r * r, 2 * p.damping_ratio * r);
  };
  const double dH = std::abs(H(p.natural_freq_hz * 1.01) - H(p.natural_freq_hz));
  const Case cases[] = {{0.01, 0, 0, 0, 0.01},
                        {0, 0.01, 0, 0, 0.01},
                        {0, 0, 0, 1.0, 2 * std::sin(0.5 * std::numbers::pi / 180.0)},
                        {0, 0, 0.01, 0, dH}};
  for (const Case& c : cases) {
    SensorSignals s = SimulateSensors(force, v, MismatchedPair(p, c.ds, c.dm, c.dfn, c.phase_deg, f));
    const double got = Amplitude(s.residual_inertia_v.values, 2e-5, f, 0.2) / inertia_v;
    EXPECT_NEAR(got, c.expected_rel, 0.05 * c.expected_rel)
        << "dS=" << c.ds << " dm=" << c.dm << " dfn=" << c.dfn << " phase=" << c.phase_deg;
  }
}

TEST(SensorPair, NoiseIsBandLimitedWithTheStatedDensity) {
  SensorPairOptions o;
  o.sensor1.noise_v_per_sqrt_hz = 1e-5;
  o.noise_bandwidth_hz = 1000.0;
  o.noise_seed = 42;
  const double dt = 2e-5;
  spice::Waveform zero{0.0, dt, std::vector<double>(400001, 0.0)};
  o.include_gravity = false;
  SensorSignals s = SimulateSensors(zero, Vibration{11.0, 0.0}, o);
  double sum2 = 0;
  for (double x : s.sensor1_v.values) sum2 += (x - o.sensor1.output_bias_v) * (x - o.sensor1.output_bias_v);
  const double sigma = std::sqrt(sum2 / double(s.sensor1_v.values.size()));
  // 2nd-order Butterworth: noise-equivalent bandwidth = f0 (π/4)/sin(π/4).
  const double expected = 1e-5 * std::sqrt(1000.0 * (std::numbers::pi / 4) / std::sin(std::numbers::pi / 4));
  EXPECT_NEAR(sigma, expected, 0.03 * expected);
  // Same seed, same numbers; another seed, other numbers.
  SensorSignals again = SimulateSensors(zero, Vibration{11.0, 0.0}, o);
  EXPECT_EQ(s.sensor1_v.values, again.sensor1_v.values);
  o.noise_seed = 43;
  SensorSignals other = SimulateSensors(zero, Vibration{11.0, 0.0}, o);
  EXPECT_NE(s.sensor1_v.values, other.sensor1_v.values);
}

}  // namespace
}  // namespace seedsim::sensors

namespace seedsim::sensors {
namespace {

// The front-end's bandwidth: a seed force at frequency f reaches sensor 1
// attenuated by the cantilever's and the front-end's responses in series;
// at the front-end's corner the Butterworth alone gives 1/√2.
TEST(SensorFrontEnd, BandwidthIsASecondOrderButterworth) {
  const double dt = 2e-5, f_fe = 200.0;
  for (double f : {11.0, 200.0, 1000.0}) {
    SensorPairOptions o;
    o.include_gravity = false;
    o.sensor1.carried_mass_kg = o.sensor2.carried_mass_kg = 0.0;  // seeds only
    o.frontend_bandwidth_hz = f_fe;
    spice::Waveform force{0.0, dt, Sine(f, dt, 100000)};
    const SensorSignals s = SimulateSensors(force, {11.0, 0.0}, o);
    std::vector<double> v = s.sensor1_v.values;
    for (double& x : v) x -= o.sensor1.output_bias_v;
    auto lowpass = [&](double f0, double zeta) {
      const double r = std::tan(std::numbers::pi * f * dt) / std::tan(std::numbers::pi * f0 * dt);
      return 1.0 / std::sqrt((1 - r * r) * (1 - r * r) + (2 * zeta * r) * (2 * zeta * r));
    };
    const double expected = o.sensor1.sensitivity_v_per_n * lowpass(o.sensor1.natural_freq_hz, o.sensor1.damping_ratio) *
                            lowpass(f_fe, std::sqrt(0.5));
    EXPECT_NEAR(Amplitude(v, dt, f, 1.0), expected, 0.01 * expected) << "f=" << f;
    if (f == f_fe) EXPECT_NEAR(lowpass(f_fe, std::sqrt(0.5)), std::sqrt(0.5), 1e-9);
  }
}

// Outputs beyond the rails are clipped and counted; the margins say by how
// much, and the inertia residue (a linear figure) is not clipped.
TEST(SensorFrontEnd, RailsClipAndReportTheirMargins) {
  const double dt = 2e-5;
  spice::Waveform force{0.0, dt, std::vector<double>(20000, 0.0)};
  for (std::size_t i = 5000; i < 5050; ++i) force.values[i] = 200.0;  // a 1 ms, 200 N impact
  SensorPairOptions o;
  o.rail_low_v = 0.05;
  o.rail_high_v = 4.95;
  o.frontend_bandwidth_hz = 200.0;
  const SensorSignals s = SimulateSensors(force, {11.0, 4e-3}, o);
  EXPECT_GT(s.clip1.clipped_samples, 0u);
  EXPECT_GT(s.clip1.max_v, 4.95);
  EXPECT_NEAR(s.clip1.margin_high_v, 4.95 - s.clip1.max_v, 1e-12);
  EXPECT_LT(s.clip1.margin_high_v, 0.0);
  const double top = *std::max_element(s.sensor1_v.values.begin(), s.sensor1_v.values.end());
  EXPECT_DOUBLE_EQ(top, 4.95);
  EXPECT_EQ(s.clip2.clipped_samples, 0u);  // sensor 2 carries no seeds
  EXPECT_GT(s.clip2.margin_high_v, 0.0);
  EXPECT_GT(s.clip2.margin_low_v, 0.0);
  // A tenth of the impact stays inside: nothing clipped, margins positive and exact.
  for (double& x : force.values) x *= 0.1;
  const SensorSignals q = SimulateSensors(force, {11.0, 4e-3}, o);
  EXPECT_EQ(q.clip1.clipped_samples, 0u);
  const double peak = *std::max_element(q.sensor1_v.values.begin(), q.sensor1_v.values.end());
  EXPECT_DOUBLE_EQ(q.clip1.max_v, peak);
  EXPECT_NEAR(q.clip1.margin_high_v, 4.95 - peak, 1e-12);
  // The filtered impact is lower and later than the raw one would be.
  o.frontend_bandwidth_hz = 0.0;
  const SensorSignals raw = SimulateSensors(force, {11.0, 4e-3}, o);
  EXPECT_GT(raw.clip1.max_v, q.clip1.max_v);
  // Bad rails or bandwidth are refused.
  o.rail_low_v = 5.0;
  EXPECT_THROW(SimulateSensors(force, {11.0, 4e-3}, o), std::invalid_argument);
  o.rail_low_v = 0.05;
  o.frontend_bandwidth_hz = 30000.0;  // above Nyquist at 50 kHz
  EXPECT_THROW(SimulateSensors(force, {11.0, 4e-3}, o), std::invalid_argument);
}

}  // namespace
}  // namespace seedsim::sensors

// --- The one-pass implementation against a straightforward one ------------
namespace seedsim::sensors {
namespace {

// The sensor model written the plain way, one filter at a time over the
// whole pre-roll + record, with std::sin per sample, without noise: each
// sensor's force through its cantilever, delay, sensitivity and front end,
// the residue as the difference of the two inertia-only outputs.
struct Plain {
  std::vector<double> sensor1_v, sensor2_v, residual_v, inertia_n;
};
void PlainDelay(std::vector<double>& x, double dt_s, double delay_s) {
  if (delay_s == 0.0) return;
  std::vector<double> y(x.size());
  const double shift = delay_s / dt_s;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double src = double(i) - shift;
    if (src <= 0.0) {
      y[i] = x.front();
    } else if (src >= double(x.size() - 1)) {
      y[i] = x.back();
    } else {
      const std::size_t j = std::size_t(src);
      y[i] = x[j] + (src - double(j)) * (x[j + 1] - x[j]);
    }
  }
  x.swap(y);
}
Plain PlainSensors(const spice::Waveform& force, const Vibration& vib, const SensorPairOptions& o) {
  const std::size_t n = force.values.size();
  const std::size_t pre = std::size_t(std::ceil(o.preroll_s / force.dt_s - 1e-9));
  const double w = 2 * std::numbers::pi * vib.freq_hz, g = o.include_gravity ? 9.80665 : 0.0;
  auto accel = [&](std::size_t k) {  // k over pre-roll + record
    const double t = vib.start_s + force.t0_s + (double(k) - double(pre)) * force.dt_s;
    return -vib.amp_m * w * w * std::sin(w * t);
  };
  auto sensor = [&](const SensorParams& p, bool with_seeds) {
    std::vector<double> f(pre + n);
    for (std::size_t k = 0; k < pre + n; ++k)
      f[k] = p.carried_mass_kg * (g + accel(k)) + (with_seeds ? force.values[k < pre ? 0 : k - pre] : 0.0);
    SecondOrderLowPass(f, force.dt_s, p.natural_freq_hz, p.damping_ratio);
    PlainDelay(f, force.dt_s, p.delay_s);
    for (double& x : f) x *= p.sensitivity_v_per_n;
    if (o.frontend_bandwidth_hz > 0) SecondOrderLowPass(f, force.dt_s, o.frontend_bandwidth_hz, std::sqrt(0.5));
    return std::vector<double>(f.begin() + std::ptrdiff_t(pre), f.end());
  };
  Plain r;
  r.sensor1_v = sensor(o.sensor1, true);
  r.sensor2_v = sensor(o.sensor2, false);
  const std::vector<double> bare1 = sensor(o.sensor1, false);
  r.residual_v.resize(n);
  r.inertia_n.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.residual_v[i] = bare1[i] - r.sensor2_v[i];
    r.inertia_n[i] = o.sensor1.carried_mass_kg * accel(pre + i);
    r.sensor1_v[i] = std::clamp(r.sensor1_v[i] + o.sensor1.output_bias_v, o.rail_low_v, o.rail_high_v);
    r.sensor2_v[i] = std::clamp(r.sensor2_v[i] + o.sensor2.output_bias_v, o.rail_low_v, o.rail_high_v);
  }
  return r;
}

double MaxAbs(const std::vector<double>& x) {
  double m = 0;
  for (double v : x) m = std::max(m, std::fabs(v));
  return m;
}
double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

// Without noise, SimulateSensors is the plain model to rounding (1e-12 of
// each signal's scale): the recurrence for the sinusoid, the shared
// cantilever response of sensor 2 and the front end applied to the
// difference for the residue change nothing else. Over calibration-like
// settings (pre-roll, front end, rails), mismatches with positive and
// negative delays (the latter reads ahead), a delay longer than the record,
// no pre-roll, a record starting part-way into a cycle.
TEST(SensorPair, MatchesThePlainModelWithoutNoise) {
  const double dt = 2e-5, f = 11.0;
  spice::Waveform force = SeedForce(f, dt, 9 * 4545, 0.5);
  for (std::size_t i = 0; i < force.values.size(); i += 4545)  // a landing per cycle
    for (std::size_t j = i + 3000; j < std::min(i + 3040, force.values.size()); ++j) force.values[j] += 20.0;
  force.t0_s = 0.4e-3;
  struct Case {
    double ds, dm, dfn, phase_deg, preroll_s, frontend_hz, start_s;
  };
  const Case cases[] = {{0, 0, 0, 0, 1 / f, 200, 0},         {0.01, 0, 0, 0.5, 1 / f, 200, 0},
                        {0.01, 0.02, 0.03, -0.7, 1 / f, 200, 0}, {0, 0, 0.01, 2000, 1 / f, 0, 0.013},
                        {0.005, 0, 0, 0.3, 0, 0, 0},          {0, -0.01, 0, -200, 0.5 / f, 300, 0.05}};
  for (const Case& c : cases) {
    SensorParams p;
    SensorPairOptions o = MismatchedPair(p, c.ds, c.dm, c.dfn, c.phase_deg, f);
    o.preroll_s = c.preroll_s;
    o.frontend_bandwidth_hz = c.frontend_hz;
    o.rail_low_v = -20;
    o.rail_high_v = 20;
    const Vibration vib{f, 4e-3, c.start_s};
    const SensorSignals s = SimulateSensors(force, vib, o);
    const Plain r = PlainSensors(force, vib, o);
    double scale_v = 0;  // the signals' scale: sensor 1's largest deviation from its bias, V
    for (double x : r.sensor1_v) scale_v = std::max(scale_v, std::fabs(x - o.sensor1.output_bias_v));
    const std::string what = "dS=" + std::to_string(c.ds) + " phase=" + std::to_string(c.phase_deg);
    EXPECT_LE(MaxAbsDiff(s.sensor1_v.values, r.sensor1_v), 1e-12 * scale_v) << what;
    EXPECT_LE(MaxAbsDiff(s.sensor2_v.values, r.sensor2_v), 1e-12 * scale_v) << what;
    EXPECT_LE(MaxAbsDiff(s.residual_inertia_v.values, r.residual_v), 1e-12 * scale_v) << what;
    EXPECT_LE(MaxAbsDiff(s.inertia_n.values, r.inertia_n), 1e-12 * MaxAbs(r.inertia_n)) << what;
  }
}

}  // namespace
}  // namespace seedsim::sensors

// --- The noise: statistics of the generator and of the band-limited output -
namespace seedsim::sensors {
namespace {

// Tolerances are 5 standard errors of each estimate at the sample size (a
// fixed seed: the test is deterministic; 5σ keeps an honest generator well
// inside and catches a wrong one).
constexpr double kSigmas = 5.0;

TEST(NoiseGenerator, IsStandardNormal) {
  const std::size_t n = 2'000'000;
  const std::uint64_t key = NoiseStreamKey(42, 1);
  std::vector<double> z(n);
  for (std::size_t i = 0; i < n; ++i) z[i] = StandardNormal(key, i);
  double m1 = 0, m2 = 0, m4 = 0, lag1 = 0;
  std::size_t within1 = 0, beyond3 = 0, beyond_r = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = z[i];
    m1 += x;
    m2 += x * x;
    m4 += x * x * x * x;
    if (i > 0) lag1 += x * z[i - 1];
    within1 += std::fabs(x) < 1.0;
    beyond3 += std::fabs(x) > 3.0;
    beyond_r += std::fabs(x) > 3.7;  // the ziggurat's tail (beyond r = 3.654) only
  }
  const double N = double(n);
  m1 /= N;
  m2 /= N;
  m4 /= N;
  lag1 /= N - 1;
  // Mean 0 (sd 1/√N), variance 1 (sd √(2/N)), kurtosis 3 (sd √(24/N)),
  // no lag-1 correlation (sd 1/√N).
  EXPECT_NEAR(m1, 0.0, kSigmas / std::sqrt(N));
  EXPECT_NEAR(m2, 1.0, kSigmas * std::sqrt(2.0 / N));
  EXPECT_NEAR(m4 / (m2 * m2), 3.0, kSigmas * std::sqrt(24.0 / N));
  EXPECT_NEAR(lag1, 0.0, kSigmas / std::sqrt(N));
  // Probabilities of |z| < 1, |z| > 3 and |z| > 3.7 (binomial sd).
  auto two_sided = [](double x) { return std::erfc(x / std::sqrt(2.0)); };  // P(|z| > x)
  for (auto [count, p] : {std::pair{within1, 1.0 - two_sided(1.0)}, std::pair{beyond3, two_sided(3.0)},
                          std::pair{beyond_r, two_sided(3.7)}})
    EXPECT_NEAR(double(count) / N, p, kSigmas * std::sqrt(p * (1 - p) / N)) << "p=" << p;
  // Kolmogorov–Smirnov distance to Φ: √N D < 1.95 holds with probability 0.999.
  std::sort(z.begin(), z.end());
  double d = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double phi = 0.5 * std::erfc(-z[i] / std::sqrt(2.0));
    d = std::max({d, std::fabs(phi - double(i) / N), std::fabs(double(i + 1) / N - phi)});
  }
  EXPECT_LT(std::sqrt(N) * d, 1.95);
}

TEST(NoiseGenerator, StreamsAreIndependentAndCounterBased) {
  const std::size_t n = 1'000'000;
  const std::uint64_t k1 = NoiseStreamKey(7, 1), k2 = NoiseStreamKey(7, 2), k3 = NoiseStreamKey(8, 1);
  double c12 = 0, c13 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = StandardNormal(k1, i);
    c12 += a * StandardNormal(k2, i);
    c13 += a * StandardNormal(k3, i);
  }
  EXPECT_NEAR(c12 / double(n), 0.0, kSigmas / std::sqrt(double(n)));
  EXPECT_NEAR(c13 / double(n), 0.0, kSigmas / std::sqrt(double(n)));
  // A sample is a function of (key, index) alone: any order gives the same numbers.
  std::vector<double> forward(1000), backward(1000);
  for (std::size_t i = 0; i < 1000; ++i) forward[i] = StandardNormal(k1, i);
  for (std::size_t i = 1000; i-- > 0;) backward[i] = StandardNormal(k1, i);
  EXPECT_EQ(forward, backward);
}

// StandardNormals (the sensor model's block draws; eight at a time with
// AVX-512 where the processor has it) gives StandardNormal's values, bit for
// bit: blocks of every length mod 8, unaligned starts, and enough draws for
// lanes outside the ziggurat's fast path (tail and wedge, ~1 % of draws).
TEST(NoiseGenerator, BlockDrawsAreTheSingleDraws) {
  const std::uint64_t key = NoiseStreamKey(7, 2);
  std::vector<double> block(300'000);
  StandardNormals(key, 0, block.size(), block.data());
  std::size_t outside_fast_path = 0;
  for (std::size_t i = 0; i < block.size(); ++i) {
    ASSERT_EQ(block[i], StandardNormal(key, i)) << "draw " << i;
    if (std::fabs(block[i]) > 3.6541528853610092) ++outside_fast_path;  // at least the tail
  }
  EXPECT_GT(outside_fast_path, 10u);
  for (std::size_t first : {1u, 5u, 1000u, 77777u})
    for (std::size_t count : {0u, 1u, 7u, 8u, 9u, 15u, 16u, 17u, 255u, 256u}) {
      std::vector<double> part(count + 1, -1.0);
      StandardNormals(key, first, count, part.data());
      for (std::size_t j = 0; j < count; ++j) ASSERT_EQ(part[j], StandardNormal(key, first + j)) << first << "+" << j;
      EXPECT_EQ(part[count], -1.0);  // nothing written beyond
    }
}

// The sensors' noise after its band-limit: a white sequence of σ = e_n √(fs/2)
// through the 2nd-order Butterworth at noise_bandwidth_hz has the variance
// σ² Σ h_k² (h: the filter's impulse response), whose estimate over N
// samples has the standard deviation σ_y² √(2 Σ_k ρ_k² / N) (ρ: the
// autocorrelation of the filtered noise, Σ over all lags); sensor 1's and
// sensor 2's noises are uncorrelated, their sample correlation's sd is
// √(Σ_k ρ_k² / N).
TEST(SensorPair, NoiseHasTheStatisticsOfItsFilteredDensity) {
  const double dt = 2e-5, e_n = 2e-6, bw = 500.0;
  SensorPairOptions o;
  o.sensor1.noise_v_per_sqrt_hz = o.sensor2.noise_v_per_sqrt_hz = e_n;
  o.noise_bandwidth_hz = bw;
  o.include_gravity = false;
  o.preroll_s = 1 / 11.0;
  o.noise_seed = 20261212;
  const std::size_t n = 2'000'000;
  const spice::Waveform zero{0.0, dt, std::vector<double>(n, 0.0)};
  const SensorSignals s = SimulateSensors(zero, Vibration{11.0, 0.0}, o);
  // The impulse response and its autocorrelation.
  std::vector<double> h(20000, 0.0);
  h[1] = 1.0;
  SecondOrderLowPass(h, dt, bw, std::sqrt(0.5), 0.0);
  h.erase(h.begin());
  double h2 = 0;
  for (double v : h) h2 += v * v;
  double rho2 = 0;  // Σ over all lags of ρ_k²
  for (std::size_t lag = 0; lag < 2000; ++lag) {
    double c = 0;
    for (std::size_t j = 0; j + lag < h.size(); ++j) c += h[j] * h[j + lag];
    rho2 += (lag == 0 ? 1.0 : 2.0) * (c / h2) * (c / h2);
  }
  const double sigma_white = e_n * std::sqrt(0.5 / dt);
  const double var_expected = sigma_white * sigma_white * h2;
  // Skip the filter's start (it starts at rest; 20 ms is > 60 time constants).
  const std::size_t skip = 1000;
  const double N = double(n - skip);
  double m1 = 0, v1 = 0, v2 = 0, c12 = 0;
  for (std::size_t i = skip; i < n; ++i) {
    const double a = s.sensor1_v.values[i] - o.sensor1.output_bias_v;
    const double b = s.sensor2_v.values[i] - o.sensor2.output_bias_v;
    m1 += a;
    v1 += a * a;
    v2 += b * b;
    c12 += a * b;
  }
  m1 /= N;
  v1 /= N;
  v2 /= N;
  // The mean of the filtered noise (DC gain 1) has the white noise's σ/√N.
  EXPECT_NEAR(m1, 0.0, kSigmas * sigma_white / std::sqrt(N));
  for (double v : {v1, v2}) EXPECT_NEAR(v, var_expected, kSigmas * var_expected * std::sqrt(2 * rho2 / N));
  EXPECT_NEAR(c12 / N / std::sqrt(v1 * v2), 0.0, kSigmas * std::sqrt(rho2 / N));
  // And the analog figure: noise-equivalent bandwidth (π/4)/sin(π/4) f_c of
  // the Butterworth, so σ_y² ≈ e_n² 1.1107 f_c while f_c ≪ fs (here 1 %).
  EXPECT_NEAR(var_expected, e_n * e_n * bw * (std::numbers::pi / 4) / std::sin(std::numbers::pi / 4),
              0.01 * var_expected);
}

// Counter-based noise: a shorter record holds the same samples as the
// start of a longer one (the draws depend on the sample index only).
TEST(SensorPair, NoiseOfAShorterRecordIsItsPrefix) {
  SensorPairOptions o;
  o.sensor1.noise_v_per_sqrt_hz = o.sensor2.noise_v_per_sqrt_hz = 2e-6;
  o.noise_bandwidth_hz = 500;
  o.frontend_bandwidth_hz = 200;
  o.preroll_s = 1 / 11.0;
  const spice::Waveform force = SeedForce(11.0, 2e-5, 20000, 0.5);
  spice::Waveform shorter = force;
  shorter.values.resize(7000);
  const SensorSignals a = SimulateSensors(force, Vibration{11.0, 4e-3}, o);
  const SensorSignals b = SimulateSensors(shorter, Vibration{11.0, 4e-3}, o);
  for (std::size_t i = 0; i < 7000; ++i) {
    ASSERT_EQ(a.sensor1_v.values[i], b.sensor1_v.values[i]) << i;
    ASSERT_EQ(a.sensor2_v.values[i], b.sensor2_v.values[i]) << i;
  }
}

}  // namespace
}  // namespace seedsim::sensors
