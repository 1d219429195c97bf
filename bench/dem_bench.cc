// dem_bench — speed of the full DEM (1 and 2 threads) and of the reduced model.
//
// Scene: seed #1, 5-sphere clumps, κ = 1 g/cm² on a 29.2 mm patch (299 seeds,
// 1495 sub-spheres), f = 11 Hz, A = 4 mm (Γ = 1.95), dt = 0.2 T_Rayleigh.
// Reported: sphere-steps per wall second and simulated seconds per wall
// second of the vibrated part (settling excluded, and reported separately),
// the reduced model's speed ratio to the full DEM per simulated second, and
// its error against this DEM run (|H1..H3| and the 40 Hz low-passed peak).
//
// Usage: dem_bench [--cycles N] [--quick]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "dem/force_model.h"
#include "dem/reduced_model.h"

using namespace seedsim::dem;

int main(int argc, char** argv) {
  int cycles = 6;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--cycles") && i + 1 < argc) cycles = std::atoi(argv[++i]);
    if (!std::strcmp(argv[i], "--quick")) cycles = 2;
  }
  ForceRequest r;
  r.seed_type = 1;
  r.spheres_per_seed = 5;
  r.freq_hz = 11;
  r.amp_m = 0.004;
  r.sma_g_cm2 = 1.0;
  r.patch_m = 0.0292;
  r.duration_s = cycles / r.freq_hz;
  r.warmup_cycles = 2;
  r.seed = 1;
  std::printf("scene: seed #1, 5-sphere clumps, kappa 1 g/cm^2, patch 29.2 mm, f 11 Hz, A 4 mm, %d+2 cycles\n", cycles);
  std::printf("%-8s %8s %8s %10s %14s %14s %12s %10s\n", "threads", "seeds", "spheres", "dt_us", "Msphere-steps/s",
              "sim_s/wall_s", "settle_wall", "mean/W");
  ForceWaveform w[2];
  for (int t = 1; t <= 2; ++t) {
    r.threads = t;
    w[t - 1] = RunFullDem(r);
    const ForceWaveform& x = w[t - 1];
    std::printf("%-8d %8d %8d %10.3f %14.2f %14.5f %11.2fs %10.5f\n", t, x.seed_count, x.sphere_count, x.dt_s * 1e6,
                x.vibrate_sphere_steps_per_s / 1e6, x.vibrate_sim_s / x.vibrate_wall_s, x.settle_wall_s,
                x.mean_force_n / x.weight_n);
    std::fflush(stdout);
  }
  const bool same = w[0].force_n == w[1].force_n;
  std::printf("2-thread speed-up: %.3f x; waveforms bit-identical: %s\n",
              w[1].vibrate_sphere_steps_per_s / w[0].vibrate_sphere_steps_per_s, same ? "yes" : "NO");
  // Reduced model: wall time per simulated second (average over a long run).
  const ReducedParams p = LoadReducedParams(DefaultReducedParamsPath());
  ForceRequest q = r;
  q.duration_s = 100.0;
  const auto t0 = std::chrono::steady_clock::now();
  const ForceWaveform red_long = RunReducedModel(q, p);
  const double red_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double red_per_sim = red_wall / q.duration_s;
  const double full_per_sim = w[0].vibrate_wall_s / w[0].vibrate_sim_s;
  std::printf("reduced model: %.3e wall s per simulated s (%.0f samples/s); full DEM (1 thread): %.2f wall s per simulated s\n",
              red_per_sim, red_long.force_n.size() / red_wall, full_per_sim);
  std::printf("speed ratio reduced/full per simulated second: %.3g x\n", full_per_sim / red_per_sim);
  const ForceWaveform red = RunReducedModel(r, p);
  const ForceFeatures a = Features(w[0], r.freq_hz, 1), b = Features(red, r.freq_hz, 1);
  std::printf("reduced vs full on this scene (cycles 2..%d):\n", cycles);
  std::printf("  mean/W   full %.5f reduced %.12f\n", w[0].mean_force_n / w[0].weight_n, red.mean_force_n / red.weight_n);
  for (int k = 1; k <= 3; ++k)
    std::printf("  |H%d|/W   full %.4f reduced %.4f  error %+.2f %%  (phase full %+.3f rad, reduced %+.3f rad)\n", k, a.h[k],
                b.h[k], 100 * (b.h[k] / a.h[k] - 1), a.phase[k], b.phase[k]);
  std::printf("  LP40 peak/W full %.4f reduced %.4f error %+.2f %%\n", a.lp_peak, b.lp_peak, 100 * (b.lp_peak / a.lp_peak - 1));
  return same ? 0 : 1;
}
