#include "sensors/sensor_pair.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace seedsim::sensors {

namespace {
constexpr double kG = 9.80665;  // m/s²

void Check(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("sensor model: ") + what);
}

// Delays samples by delay_s (linear interpolation; the first sample is held).
void Delay(std::vector<double>& x, double dt_s, double delay_s) {
  if (delay_s == 0.0 || x.empty()) return;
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
      const double w = src - double(j);
      y[i] = x[j] + w * (x[j + 1] - x[j]);
    }
  }
  x.swap(y);
}
}  // namespace

void SecondOrderLowPass(std::vector<double>& x, double dt_s, double f0_hz, double zeta, std::optional<double> start) {
  Check(dt_s > 0 && f0_hz > 0 && zeta > 0, "low-pass needs dt > 0, f0 > 0, zeta > 0");
  Check(f0_hz < 0.5 / dt_s, "low-pass corner must be below the Nyquist frequency");
  if (x.empty()) return;
  // H(s) = w0² / (s² + 2 ζ w0 s + w0²), bilinear with pre-warping at w0.
  const double w0 = 2 * std::numbers::pi * f0_hz;
  const double k = w0 / std::tan(w0 * dt_s / 2);  // 2/T pre-warped
  const double a0 = k * k + 2 * zeta * w0 * k + w0 * w0;
  const double b0 = w0 * w0 / a0, b1 = 2 * b0, b2 = b0;
  const double a1 = 2 * (w0 * w0 - k * k) / a0;
  const double a2 = (k * k - 2 * zeta * w0 * k + w0 * w0) / a0;
  // Start at rest at `start` (steady state of a DC input; default the first sample).
  const double x0 = start.value_or(x[0]);
  double x1 = x0, x2 = x0, y1 = x0, y2 = x0;
  for (double& v : x) {
    const double y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = v;
    y2 = y1;
    y1 = y;
    v = y;
  }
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

SensorSignals SimulateSensors(const spice::Waveform& force, const Vibration& vib,
                              const SensorPairOptions& o) {
  Check(force.dt_s > 0 && !force.values.empty(), "force waveform is empty");
  Check(vib.freq_hz > 0 && vib.amp_m >= 0, "vibration needs f > 0 and A >= 0");
  const std::size_t n = force.values.size();
  const double w = 2 * std::numbers::pi * vib.freq_hz;
  std::vector<double> accel(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = vib.start_s + force.t0_s + double(i) * force.dt_s;
    accel[i] = -vib.amp_m * w * w * std::sin(w * t);  // d²/dt² of A sin(ωt)
  }
  Check(o.frontend_bandwidth_hz == 0.0 || (o.frontend_bandwidth_hz > 0.0 && o.frontend_bandwidth_hz < 0.5 / force.dt_s),
        "front-end bandwidth must be 0 (unlimited) or in (0, Nyquist)");
  Check(o.rail_low_v < o.rail_high_v, "front-end rails need rail_low_v < rail_high_v");
  Check(o.preroll_s >= 0.0, "sensor pre-roll must be >= 0");
  // Samples the filters run before the record (SensorPairOptions::preroll_s).
  const auto pre = std::size_t(std::ceil(o.preroll_s / force.dt_s - 1e-9));
  // Deviation from the output bias, V, up to the front-end's band limit.
  auto sensor = [&](const SensorParams& p, bool with_seeds, bool with_noise, std::uint64_t stream) {
    Check(p.natural_freq_hz > 0 && p.damping_ratio > 0, "sensor natural frequency and damping must be > 0");
    std::vector<double> f(pre + n);
    for (std::size_t j = 0; j < pre; ++j) {
      const double t = vib.start_s + force.t0_s - double(pre - j) * force.dt_s;
      f[j] = p.carried_mass_kg * ((o.include_gravity ? kG : 0.0) - vib.amp_m * w * w * std::sin(w * t)) +
             (with_seeds ? force.values[0] : 0.0);
    }
    for (std::size_t i = 0; i < n; ++i)
      f[pre + i] = p.carried_mass_kg * ((o.include_gravity ? kG : 0.0) + accel[i]) +
                   (with_seeds ? force.values[i] : 0.0);
    SecondOrderLowPass(f, force.dt_s, p.natural_freq_hz, p.damping_ratio);
    Delay(f, force.dt_s, p.delay_s);
    std::vector<double> v(pre + n);
    for (std::size_t i = 0; i < pre + n; ++i) v[i] = p.sensitivity_v_per_n * f[i];
    if (with_noise && p.noise_v_per_sqrt_hz > 0) {
      // White noise of density e_n sampled at fs has σ = e_n √(fs/2); then band-limited.
      std::mt19937_64 rng(o.noise_seed * 0x9E3779B97F4A7C15ull + stream);
      std::normal_distribution<double> normal(0.0, p.noise_v_per_sqrt_hz * std::sqrt(0.5 / force.dt_s));
      std::vector<double> noise(n);
      for (double& e : noise) e = normal(rng);
      noise[0] = 0.0;
      SecondOrderLowPass(noise, force.dt_s, o.noise_bandwidth_hz, std::sqrt(0.5));
      for (std::size_t i = 0; i < n; ++i) v[pre + i] += noise[i];
    }
    if (o.frontend_bandwidth_hz > 0.0) SecondOrderLowPass(v, force.dt_s, o.frontend_bandwidth_hz, std::sqrt(0.5));
    v.erase(v.begin(), v.begin() + std::ptrdiff_t(pre));
    return v;
  };
  // Adds the output bias and clips at the rails, counting what was clipped.
  auto output = [&](std::vector<double> v, const SensorParams& p, ClipStats& c) {
    c.min_v = 1e300;
    c.max_v = -1e300;
    for (double& x : v) {
      x += p.output_bias_v;
      c.min_v = std::min(c.min_v, x);
      c.max_v = std::max(c.max_v, x);
      if (x < o.rail_low_v || x > o.rail_high_v) {
        ++c.clipped_samples;
        x = std::clamp(x, o.rail_low_v, o.rail_high_v);
      }
    }
    c.margin_low_v = c.min_v - o.rail_low_v;
    c.margin_high_v = o.rail_high_v - c.max_v;
    return v;
  };
  SensorSignals s;
  s.sensor1_v = {force.t0_s, force.dt_s, output(sensor(o.sensor1, true, true, 1), o.sensor1, s.clip1)};
  s.sensor2_v = {force.t0_s, force.dt_s, output(sensor(o.sensor2, false, true, 2), o.sensor2, s.clip2)};
  std::vector<double> r1 = sensor(o.sensor1, false, false, 0), r2 = sensor(o.sensor2, false, false, 0);
  s.residual_inertia_v = {force.t0_s, force.dt_s, std::vector<double>(n)};
  for (std::size_t i = 0; i < n; ++i) s.residual_inertia_v.values[i] = r1[i] - r2[i];
  s.inertia_n = {force.t0_s, force.dt_s, std::vector<double>(n)};
  for (std::size_t i = 0; i < n; ++i) s.inertia_n.values[i] = o.sensor1.carried_mass_kg * accel[i];
  return s;
}

}  // namespace seedsim::sensors
