// micro_bench: Google Benchmark micro-benchmarks of the hot loops of a
// reading. Benchmarks, never timed tests: run by hand,
//   ./build/bench/micro_bench [--benchmark_filter=REGEX]
//  - StepLimiter: the limiter's call per ngspice time point (peak and
//    filtered modes) on a sensor-like waveform with impacts and ringing;
//  - FirstOrderPeriodicStart: the shooting step's periodic state of one slow
//    mode over a block's time points;
//  - HertzMindlin: the DEM contact kernel (one seed–seed contact);
//  - ReducedModel: one reduced-model force waveform (8 cycles at 11 Hz);
//  - ReducedShape / ReducedShape_Reference: one calibration reading's
//    expected force record (reduced model, 9 cycles at 11 Hz / 4 mm, κ 1.0,
//    50 kHz), by the library and by a copy of its earlier implementation;
//  - SimulateSensors / SimulateSensors_Reference: the sensor pair over that
//    record with the calibration scene's sensor settings (noise 2 µV/√Hz
//    band-limited at 500 Hz, 200 Hz front-end, rails, one cycle of
//    pre-roll), matched or with a mismatch (sensitivity 1 %, phase 0.5°),
//    by the library and by a copy of its earlier implementation.
// The _Reference copies are the baselines of the speed-up (issue 23), kept
// here only, so both are measured in one run of one binary:
//   ./build/bench/micro_bench --benchmark_filter='Sensors|ReducedShape'
//       --benchmark_repetitions=5 --benchmark_report_aggregates_only=true  (one line)
// Each call returns fresh record-length arrays; with glibc's default
// thresholds the heap is trimmed between iterations and those pages are
// faulted in again on every call. main() sets the allocator as the seedsim
// program does (apps/seedsim/main.cc), which keeps them; --plain_allocator
// runs with glibc's defaults instead (add it to the command above for the
// plain-allocator figures).
// Figures at e31192f (CPU time, median of 5, one run each, a shared 2-core
// host under load ~4-5), ms, library vs _Reference:
//   seedsim's allocator: ReducedShape 0.52 vs 1.77 (fluctuating 0.52 vs 2.72),
//     SimulateSensors 1.02 vs 4.59 (mismatch 1.34 vs 4.88): force + sensors
//     of an expected record 4.1x (with the mismatched pair 3.6x);
//   --plain_allocator: ReducedShape 3.45 vs 7.21, SimulateSensors 5.55 vs
//     14.0 (mismatch 5.88 vs 16.4): 2.4x, the rest page faults of the
//     returned arrays.
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "circuit/reading.h"
#include "dem/clump.h"
#include "dem/contact.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"
#include "dem/rng.h"
#include "sensors/sensor_pair.h"
#include "spice/step_limiter.h"

namespace {

using seedsim::spice::StepLimiter;
using seedsim::spice::Waveform;

// 8 cycles at 11 Hz, 50 kHz: a half-sine impact per cycle ringing at 800 Hz.
Waveform SensorLike() {
  Waveform w;
  w.dt_s = 20e-6;
  const double f = 11.0, period = 1.0 / f;
  const std::size_t n = std::size_t(8 * period / w.dt_s);
  w.values.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) * w.dt_s;
    const double since = std::fmod(t, period) - 0.8 * period;
    double v = 0.05 * std::sin(2 * std::numbers::pi * f * t);
    if (since > 0) v += 2.8 * std::exp(-since / 4e-3) * std::sin(2 * std::numbers::pi * 800 * since);
    w.values[i] = v;
  }
  return w;
}

void BM_StepLimiter(benchmark::State& state) {
  const bool filtered = state.range(0) != 0;
  StepLimiter lim(SensorLike(), 1e-4, filtered ? 4e-3 : 0.0);
  const double end = lim.waveform().end_s();
  double t = 0.0;
  long steps = 0;
  for (auto _ : state) {
    const double d = lim.Limit(t, 0.5e-3);
    benchmark::DoNotOptimize(d);
    t += d;
    ++steps;
    if (t >= end) {
      t = 0.0;
      lim.Restart(0.0);
    }
  }
  state.SetItemsProcessed(steps);
}
BENCHMARK(BM_StepLimiter)->Arg(0)->Arg(1)->ArgNames({"filtered"});

void BM_FirstOrderPeriodicStart(benchmark::State& state) {
  // A block's worth of time points (about 9,400 at the default accuracy).
  const std::size_t n = std::size_t(state.range(0));
  std::vector<double> t(n), u(n);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(0.2, 1.8);
  double now = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    t[i] = now;
    u[i] = std::sin(2 * std::numbers::pi * 11 * now);
    now += jitter(rng) * 0.727 / double(n);
  }
  for (auto _ : state) benchmark::DoNotOptimize(seedsim::circuit::FirstOrderPeriodicStart(t, u, 0.2));
  state.SetItemsProcessed(state.iterations() * long(n));
}
BENCHMARK(BM_FirstOrderPeriodicStart)->Arg(9400);

void BM_HertzMindlin(benchmark::State& state) {
  const seedsim::dem::PairLaw law = seedsim::dem::SeedSeedLaw();
  double xi[3] = {1e-7, 0, 0};
  double delta = 2e-6;
  for (auto _ : state) {
    const auto o = seedsim::dem::HertzMindlin(law, delta, 0.6e-3, 14e-6, 0, 0, 1, 0.01, 0.002, -0.05, xi, 1e-6);
    benchmark::DoNotOptimize(o);
    delta = delta < 4e-6 ? delta + 1e-9 : 2e-6;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_HertzMindlin);

void BM_ReducedModel(benchmark::State& state) {
  const seedsim::dem::ReducedParams params =
      seedsim::dem::LoadReducedParams(seedsim::dem::DefaultReducedParamsPath());
  seedsim::dem::ForceRequest req;
  req.freq_hz = 11;
  req.amp_m = 4e-3;
  req.duration_s = 8 / 11.0;
  req.sample_hz = 50000;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    req.seed = seed++;
    benchmark::DoNotOptimize(seedsim::dem::RunReducedModel(req, params));
  }
}
BENCHMARK(BM_ReducedModel)->Unit(benchmark::kMillisecond);


// --- Baselines: verbatim copies of the implementations before the speed-up
// (sensor_pair.cc and reduced_model.cc at 92b31b1), for the ratios only.
namespace baseline_sensors {
using namespace seedsim::sensors;
namespace spice = seedsim::spice;
constexpr double kG = 9.80665;  // m/s²

[[maybe_unused]] void Check(bool ok, const char* what) {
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
void SecondOrderLowPass(std::vector<double>& x, double dt_s, double f0_hz, double zeta, std::optional<double> start = std::nullopt) {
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

}  // namespace baseline_sensors

namespace baseline_reduced {
using namespace seedsim::dem;
constexpr int kTransientCycles = 40;
// Share of the momentum withheld by the post-impact dip that arrives in the
// late hump; the rest goes into the landing impulse (through the balance
// factor). Structural constant read off the DEM waveforms (thick beds, 11 Hz).
constexpr double kHumpShare = 0.35;
constexpr double kTwoPi = 2 * kPi;

struct Event {
  double t_land;    // s (undelayed), impulse time
  double impulse;   // N s (before the balance factor)
  double t_off;     // s, end of the contact phase that follows (== t_land if none)
};

// Completely inelastic bouncing ball, in phase φ = ωt. Returns events whose
// landing lies in [φ_from, φ_to).
std::vector<Event> Bounce(double gamma, double omega, double amp, double mass, double phi_to) {
  std::vector<Event> ev;
  const double s_off = 1.0 / gamma;  // take-off when sin φ ≥ 1/Γ
  if (gamma <= 1.0) return ev;       // never leaves: caller handles pure contact
  const double asin_off = std::asin(s_off);
  // First take-off from rest (vibration starts at φ = 0, bed at rest on the plate).
  double phi0 = asin_off;
  const double dth = kTwoPi / 2000;
  while (phi0 < phi_to) {
    const double s0 = std::sin(phi0), c0 = std::cos(phi0);
    auto h = [&](double th) { return s0 + th * c0 - th * th / (2 * gamma) - std::sin(phi0 + th); };
    double a = 0, b = dth;
    // Skip the double/triple root at θ = 0: march until h > 0 once, then to the sign change.
    while (h(b) <= 0 && b < 4 * dth) {
      a = b;
      b += dth;
    }
    while (h(b) > 0) {
      a = b;
      b += dth;
      if (b > 1e4) throw std::runtime_error("reduced model: no landing found");
    }
    for (int k = 0; k < 60; ++k) {
      const double m = 0.5 * (a + b);
      (h(m) > 0 ? a : b) = m;
    }
    const double th = b;
    const double phl = phi0 + th;
    const double v = c0 - th / gamma - std::cos(phl);  // ball minus plate, units A ω (< 0)
    Event e;
    e.t_land = phl / omega;
    e.impulse = mass * amp * omega * std::fabs(v);
    // Contact after landing?
    double phm = std::fmod(phl, kTwoPi);
    double next_off;
    if (std::sin(phl) >= s_off && phm >= asin_off && phm <= kPi - asin_off) {
      next_off = phl;  // leaves at once
    } else {
      // next φ ≥ phl with φ mod 2π = asin_off
      const double base = phl - phm;
      next_off = base + asin_off;
      if (next_off <= phl) next_off += kTwoPi;
    }
    e.t_off = next_off / omega;
    ev.push_back(e);
    phi0 = next_off;
  }
  return ev;
}

// Adds ∫ f over [a, b) into sample bins of width 1/R starting at t0, using the
// antiderivative F (so bins get exact integrals).
template <class Anti>
void AddSegment(std::vector<double>& bins, double t0, double R, double a, double b, Anti F) {
  const double ua = (a - t0) * R, ub = (b - t0) * R;
  long k0 = std::max<long>(0, static_cast<long>(std::floor(ua)));
  const long k1 = std::min<long>(static_cast<long>(bins.size()) - 1, static_cast<long>(std::floor(ub)));
  double prev_t = std::max(a, t0 + k0 / R), prev = F(prev_t);  // each boundary evaluated once
  for (long k = k0; k <= k1; ++k) {
    const double hi = std::min(b, t0 + (k + 1) / R);
    if (hi > prev_t) {
      const double v = F(hi);
      bins[k] += v - prev;
      prev = v;
      prev_t = hi;
    }
  }
}

ForceWaveform RunReducedShape(const ForceRequest& req, const ReducedShape& shape) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (req.seed_type != 1 && req.seed_type != 2) throw std::invalid_argument("seed type must be 1 or 2");
  if (!(req.freq_hz > 0 && req.amp_m >= 0 && req.sma_g_cm2 > 0 && req.duration_s > 0))
    throw std::invalid_argument("reduced model: f, A, SMA and duration must be positive");
  if (!(req.sample_hz >= 1e3 && req.sample_hz <= 1e6)) throw std::invalid_argument("sample rate out of range");
  ForceWaveform out;
  out.model = "reduced";
  const int n = SeedCount(req.seed_type, req.sma_g_cm2, req.patch_m);
  const double M = n * SeedType(req.seed_type).Mass();
  const double W = M * kGravity;
  const double omega = kTwoPi * req.freq_hz, A = req.amp_m;
  const double gamma = Gamma(req.freq_hz, A);
  const double T = 1.0 / req.freq_hz;
  const double R = req.sample_hz;
  // Written window: starts after kTransientCycles cycles of the model, with
  // req.window_in_flight half a cycle after the centre of the last landing
  // pulse before it (in the flight phase), so no pulse straddles the
  // window's ends and each of its whole cycles holds one whole landing.
  double start_phase = 0.0;
  if (req.window_in_flight && gamma > 1.0) {
    const double t_first = kTransientCycles * T;
    const std::vector<Event> pre = Bounce(gamma, omega, A, M, omega * (t_first + 2 * T + std::fabs(shape.delay_s)));
    double centre = -1.0;
    for (const Event& e : pre) {
      const double c = e.t_land + shape.delay_s + 0.5 * shape.width_s;
      if (c < t_first) centre = c;
    }
    if (centre >= 0.0) {
      start_phase = centre / T + 0.5;
      start_phase -= std::floor(start_phase);
    }
  }
  const double t0 = (kTransientCycles + start_phase) * T;
  const int whole = static_cast<int>(std::floor(req.duration_s * req.freq_hz + 1e-9));
  const long nsamp = static_cast<long>(std::ceil(req.duration_s * R - 1e-9));  // rounded up to whole samples
  const double t_end = t0 + nsamp / R;
  const double t_whole = t0 + std::max(whole, 0) * T;
  std::vector<double> contact(nsamp, 0.0), pulses(nsamp, 0.0);
  auto contact_anti = [&](double t) { return W * (t + gamma * std::cos(omega * t) / omega); };
  double C = 0, P = 0;  // over the whole-cycle window
  const double delay = shape.delay_s, width = shape.width_s;
  std::vector<double> pulse_t, pulse_w, pulse_j;
  if (gamma <= 1.0) {
    AddSegment(contact, t0, R, t0, t_end, contact_anti);
    C = contact_anti(t_whole) - contact_anti(t0);
  } else {
    const std::vector<Event> ev = Bounce(gamma, omega, A, M, omega * (t_end + 2 * T + delay));
    Rng rng(req.seed ^ 0x5EEDF0CEull);
    Rng jrng(req.seed ^ 0x1A7D1E77ull);  // landing jitter: its own stream, so the width draws stay the same
    const bool jitter = req.stored_momentum && shape.landing_jitter_s > 0;
    for (size_t k = 0; k < ev.size(); ++k) {
      const Event& e = ev[k];
      double xi = rng.Normal();
      xi = std::clamp(xi, -2.5, 2.5);
      const double wk = req.width_scatter ? width * std::max(0.3, 1 + shape.scatter * xi) : width;
      const double tl = e.t_land + delay;
      // The landing pulse (not the contact phase) shifted by the jitter.
      const double tp = jitter ? tl + shape.landing_jitter_s * std::clamp(jrng.Normal(), -2.5, 2.5) : tl;
      if (e.t_off > tl) {
        AddSegment(contact, t0, R, tl, e.t_off, contact_anti);
        const double a = std::max(tl, t0), b = std::min(e.t_off, t_whole);
        if (b > a) C += contact_anti(b) - contact_anti(a);
        // Post-impact dip: the in-contact force is reduced by
        // d (1 − (t − tl)/τ) W (1 − Γ sin ωt) over [tl, tl + τ]; kHumpShare of
        // that momentum arrives later as a half-sine hump over [tl + τ/2, tl + 3τ/2]
        // (the upper, dilated part of the bed landing after the bottom), the
        // rest with the landing impulse.
        const double d = shape.dip, tau = shape.recover_s;
        if (d > 0) {
          const double de = std::min(e.t_off, tl + tau);
          auto dip_anti = [&](double t) {
            const double sd = t - tl;
            return W * d * ((t - sd * sd / (2 * tau)) +
                            gamma * ((1 - sd / tau) * std::cos(omega * t) / omega + std::sin(omega * t) / (omega * omega * tau)));
          };
          AddSegment(contact, t0, R, tl, de, [&](double t) { return -dip_anti(t); });
          const double da = std::max(tl, t0), db = std::min(de, t_whole);
          if (db > da) C -= dip_anti(db) - dip_anti(da);
          const double jh = kHumpShare * (dip_anti(de) - dip_anti(tl));
          const double h0 = tl + 0.5 * tau;
          auto hump_anti = [&](double t) {
            const double u = std::clamp((t - h0) / tau, 0.0, 1.0);
            return jh * 0.5 * (1 - std::cos(kPi * u));
          };
          AddSegment(contact, t0, R, h0, h0 + tau, hump_anti);
          C += hump_anti(t_whole) - hump_anti(t0);
        }
      }
      pulse_t.push_back(tp);
      pulse_w.push_back(wk);
      pulse_j.push_back(e.impulse);
      // Share of this pulse inside the whole-cycle window.
      auto cdf = [&](double t) {
        const double u = std::clamp((t - tp) / wk, 0.0, 1.0);
        return 0.5 * (1 - std::cos(kPi * u));
      };
      P += e.impulse * (cdf(t_whole) - cdf(t0));
    }
  }
  double factor = 1;
  if (whole > 0 && P > 0) factor = (W * (t_whole - t0) - C) / P;
  // Stored momentum (optional): landing k delivers J_k + q_{k−1} − q_k, with
  // q_k the momentum the bed carries past landing k, independent normal draws
  // of standard deviation momentum_sd × W T from their own stream of the
  // request's seed, each bounded by 45 % of the smaller neighbouring impulse
  // (so every impulse stays positive). The q terms telescope: a window's
  // impulse differs from W × its length by the q at its two ends only, so the
  // mean over n cycles scatters as 1/n, as the bed's stored momentum makes it.
  std::vector<double> pulse_q(pulse_j.size() + 1, 0.0);  // q before landing k: pulse_q[k]
  if ((req.stored_momentum || req.momentum_transfer) && shape.momentum_sd > 0 && pulse_j.size() > 1) {
    Rng qrng(req.seed ^ 0x5107EDB0ull);
    for (size_t k = 0; k + 1 < pulse_j.size(); ++k) {
      const double bound = 0.45 * factor * std::min(pulse_j[k], pulse_j[k + 1]);
      pulse_q[k + 1] = std::clamp(shape.momentum_sd * W * T * qrng.Normal(), -bound, bound);
    }
  }
  double Pq = 0;  // change of the whole-cycle window's impulse from the q terms
  for (size_t k = 0; k < pulse_t.size(); ++k) {
    const double dq = pulse_q[k] - pulse_q[k + 1];
    if (dq == 0) continue;
    const double tl = pulse_t[k], wk = pulse_w[k];
    auto cdf = [&](double t) {
      const double u = std::clamp((t - tl) / wk, 0.0, 1.0);
      return 0.5 * (1 - std::cos(kPi * u));
    };
    Pq += dq * (cdf(t_whole) - cdf(t0));
  }
  out.range_note.clear();
  for (size_t k = 0; k < pulse_t.size(); ++k) {
    const double tl = pulse_t[k], wk = pulse_w[k], J = pulse_j[k] * factor + pulse_q[k] - pulse_q[k + 1];
    if (tl + wk < t0 || tl > t_end) continue;
    AddSegment(pulses, t0, R, tl, tl + wk, [&](double t) {
      const double u = std::clamp((t - tl) / wk, 0.0, 1.0);
      return J * 0.5 * (1 - std::cos(kPi * u));
    });
  }
  out.sample_hz = R;
  out.force_n.resize(nsamp);
  out.t_s.resize(nsamp);
  out.floor_z_m.resize(nsamp);
  // Tray position by a rotation recurrence, re-synchronised every 1024 samples.
  const double cs = std::cos(omega / R), sn = std::sin(omega / R);
  double zs = 0, zc = 1;
  for (long k = 0; k < nsamp; ++k) {
    out.force_n[k] = (contact[k] + pulses[k]) * R;
    // Time from the tray's phase 0 of the first written cycle (so z = A sin ωt).
    out.t_s[k] = start_phase * T + (k + 0.5) / R;
    if ((k & 1023) == 0) {
      zs = std::sin(omega * (out.t_s[k] + kTransientCycles * T));
      zc = std::cos(omega * (out.t_s[k] + kTransientCycles * T));
    } else {
      const double ns = zs * cs + zc * sn;
      zc = zc * cs - zs * sn;
      zs = ns;
    }
    out.floor_z_m[k] = A * zs;
  }
  out.seed_count = n;
  out.seed_mass_kg = M;
  out.patch_area_m2 = req.patch_m * req.patch_m;
  out.weight_n = W;
  out.whole_cycles = whole;
  // Whole cycles: exact by construction. Shorter window: its own mean.
  if (whole > 0) {
    out.mean_force_n = (C + P * factor + Pq) / (t_whole - t0);
  } else {
    double s = 0;
    for (long k = 0; k < nsamp; ++k) s += out.force_n[k];
    out.mean_force_n = nsamp > 0 ? s / nsamp : W;
  }
  out.balance_factor = factor;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

}  // namespace baseline_reduced

// One calibration reading's expected force request (pipeline's
// ForceRequestFor): seed type 1, 11 Hz / 4 mm, κ 1.0 g/cm², 20 mm patch,
// 9 cycles (8 averaged + 1 for the flight-phase cut) at 50 kHz.
seedsim::dem::ForceRequest ReadingRequest() {
  seedsim::dem::ForceRequest req;
  req.freq_hz = 11;
  req.amp_m = 4e-3;
  req.sma_g_cm2 = 1.0;
  req.duration_s = 9 / 11.0;
  req.sample_hz = 50000;
  req.width_scatter = false;
  req.stored_momentum = false;
  req.momentum_transfer = true;
  return req;
}

seedsim::dem::ReducedShape ReadingShape(const seedsim::dem::ForceRequest& req) {
  const seedsim::dem::ReducedParams params =
      seedsim::dem::LoadReducedParams(seedsim::dem::DefaultReducedParamsPath());
  return params.Shape(req.seed_type, seedsim::dem::Gamma(req.freq_hz, req.amp_m), req.sma_g_cm2);
}

template <seedsim::dem::ForceWaveform (*Run)(const seedsim::dem::ForceRequest&, const seedsim::dem::ReducedShape&)>
void ReducedShapeBench(benchmark::State& state) {
  seedsim::dem::ForceRequest req = ReadingRequest();
  req.width_scatter = state.range(0) != 0;  // 1: the fluctuating record (pilot)
  req.stored_momentum = req.window_in_flight = req.width_scatter;
  const seedsim::dem::ReducedShape shape = ReadingShape(req);
  std::uint64_t seed = 1;
  for (auto _ : state) {
    req.seed = seed++;
    benchmark::DoNotOptimize(Run(req, shape));
  }
  state.SetItemsProcessed(state.iterations() * long(std::ceil(req.duration_s * req.sample_hz - 1e-9)));
}
void BM_ReducedShape(benchmark::State& state) { ReducedShapeBench<seedsim::dem::RunReducedShape>(state); }
void BM_ReducedShape_Reference(benchmark::State& state) { ReducedShapeBench<baseline_reduced::RunReducedShape>(state); }
BENCHMARK(BM_ReducedShape)->Arg(0)->Arg(1)->ArgNames({"fluctuating"})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReducedShape_Reference)->Arg(0)->Arg(1)->ArgNames({"fluctuating"})->Unit(benchmark::kMillisecond);

// The calibration scene's sensor options (scene defaults + calibration/default.toml
// [sensors] + the pipeline's SensorOptions): mismatch 1 % sensitivity and
// 0.5° phase at 11 Hz if `mismatch`.
seedsim::sensors::SensorPairOptions CalibrationSensors(bool mismatch) {
  seedsim::sensors::SensorParams p;
  p.noise_v_per_sqrt_hz = 2e-6;
  seedsim::sensors::SensorPairOptions o =
      seedsim::sensors::MismatchedPair(p, mismatch ? 0.01 : 0.0, 0.0, 0.0, mismatch ? 0.5 : 0.0, 11.0);
  o.noise_bandwidth_hz = 500;
  o.noise_seed = 7;
  o.frontend_bandwidth_hz = 200;
  o.rail_low_v = 0.05;
  o.rail_high_v = 4.95;
  o.preroll_s = 1 / 11.0;
  return o;
}

using SimulateFn = seedsim::sensors::SensorSignals (*)(const Waveform&, const seedsim::sensors::Vibration&,
                                                        const seedsim::sensors::SensorPairOptions&);
template <SimulateFn Simulate>
void SimulateSensorsBench(benchmark::State& state) {
  const seedsim::dem::ForceRequest req = ReadingRequest();
  const seedsim::dem::ForceWaveform force = seedsim::dem::RunReducedShape(req, ReadingShape(req));
  // The patch force scaled to the 100 cm² tray (the pipeline's ScaledForce).
  const double area_scale = 100e-4 / force.patch_area_m2;
  Waveform w{force.t_s.front(), 1.0 / force.sample_hz, force.force_n};
  for (double& v : w.values) v *= area_scale;
  const seedsim::sensors::Vibration vib{req.freq_hz, req.amp_m};
  seedsim::sensors::SensorPairOptions o = CalibrationSensors(state.range(0) != 0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(Simulate(w, vib, o));
    ++o.noise_seed;
  }
  state.SetItemsProcessed(state.iterations() * long(w.values.size()));
}
void BM_SimulateSensors(benchmark::State& state) { SimulateSensorsBench<seedsim::sensors::SimulateSensors>(state); }
void BM_SimulateSensors_Reference(benchmark::State& state) {
  SimulateSensorsBench<baseline_sensors::SimulateSensors>(state);
}
BENCHMARK(BM_SimulateSensors)->Arg(0)->Arg(1)->ArgNames({"mismatch"})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimulateSensors_Reference)->Arg(0)->Arg(1)->ArgNames({"mismatch"})->Unit(benchmark::kMillisecond);

}  // namespace

// The allocator as the seedsim program sets it (apps/seedsim/main.cc: freed
// record-length arrays stay in the heap, so a call does not fault its pages
// in again), unless --plain_allocator is given (glibc's defaults: most of the
// force and sensor figures are then page faults).
int main(int argc, char** argv) {
  bool plain = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::string_view(argv[i]) == "--plain_allocator")
      plain = true;
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  if (!plain) {
    mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
    mallopt(M_TRIM_THRESHOLD, 64 * 1024 * 1024);
  }
  benchmark::AddCustomContext("allocator", plain ? "glibc defaults (--plain_allocator)"
                                                 : "seedsim's (mmap threshold 32 MB, trim threshold 64 MB)");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
