// micro_bench: Google Benchmark micro-benchmarks of the hot loops of a
// reading. Benchmarks, never timed tests: run by hand,
//   ./build/bench/micro_bench [--benchmark_filter=REGEX]
//  - StepLimiter: the limiter's call per ngspice time point (peak and
//    filtered modes) on a sensor-like waveform with impacts and ringing;
//  - FirstOrderPeriodicStart: the shooting step's periodic state of one slow
//    mode over a block's time points;
//  - HertzMindlin: the DEM contact kernel (one seed–seed contact);
//  - ReducedModel: one reduced-model force waveform (8 cycles at 11 Hz).
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "circuit/reading.h"
#include "dem/contact.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"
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

}  // namespace

BENCHMARK_MAIN();
