// Sensor pair: the cantilever response against its transfer function, the
// inertia cancellation and the residue each kind of mismatch predicts.
#include "sensors/sensor_pair.h"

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
