// seedsim_dem_stats — the full DEM against the reduced model at one setting:
// warm-up cycles, first force harmonic (|F1|/W, arg F1), mean force, and the
// spread of the mean force over windows of n cycles, for several insertion
// seeds. DEM runs go through the force cache, so a rerun is immediate.
//
//   build/bench/seedsim_dem_stats --type 1 --freq-hz 12.5 --amp-mm 4.5 --sma 0.6
//       --seeds 11,12,13 --cycles 8 --jobs 2 --cache build/dem_cache
//
// Phases are those of Harmonic() (force_model.h): the written window starts at
// a whole number of cycles after the vibration start, so the tray is at
// z = A sin(2π f t) in it, and arg F1 is measured against that sine.
#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "dem/force_cache.h"
#include "dem/force_model.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"

using namespace seedsim::dem;

namespace {

struct Stats {
  double h1 = 0, arg1_deg = 0, mean_rel = 0;
  std::vector<double> window_sd;  // sd of n-cycle window means / W, per n
};

Stats Measure(const ForceWaveform& w, double f, const std::vector<int>& windows) {
  Stats s;
  const std::complex<double> c = Harmonic(w, f, 1, 0, w.whole_cycles);
  s.h1 = std::abs(c) / w.weight_n;
  s.arg1_deg = std::arg(c) * 180 / kPi;
  s.mean_rel = w.mean_force_n / w.weight_n;
  for (int n : windows) {
    std::vector<double> m;
    for (int a = 0; a + n <= w.whole_cycles; a += n) m.push_back(std::real(Harmonic(w, f, 0, a, n)) / w.weight_n);
    double mu = 0, v = 0;
    for (double x : m) mu += x / m.size();
    for (double x : m) v += (x - mu) * (x - mu);
    s.window_sd.push_back(m.size() > 1 ? std::sqrt(v / (m.size() - 1)) : NAN);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Full DEM against the reduced model at one setting"};
  int type = 1, cycles = 8, jobs = 1, warmup = kWarmupUntilStationary, warmup_max = 12;
  double f = 11, a_mm = 4, k = 1, patch_mm = 20;
  std::vector<uint64_t> seeds{11, 12, 13};
  std::vector<int> windows{1, 2, 4};
  std::string cache_dir = "build/dem_cache", params_path;
  bool no_full = false, stored = false;
  app.add_option("--type", type)->check(CLI::IsMember({1, 2}));
  app.add_option("--freq-hz", f);
  app.add_option("--amp-mm", a_mm);
  app.add_option("--sma", k, "g/cm^2");
  app.add_option("--patch-mm", patch_mm);
  app.add_option("--cycles", cycles, "written cycles");
  app.add_option("--seeds", seeds)->delimiter(',');
  app.add_option("--windows", windows, "window lengths n (cycles) for the mean-force spread")->delimiter(',');
  app.add_option("--jobs", jobs)->check(CLI::Range(1, 16));
  app.add_option("--warmup-cycles", warmup, "-1: until stationary");
  app.add_option("--warmup-max", warmup_max);
  app.add_option("--cache", cache_dir);
  app.add_option("--params", params_path, "reduced-model parameters (default: the data folder's)");
  app.add_flag("--no-full", no_full, "reduced model only");
  app.add_flag("--stored-momentum", stored, "reduced model with stored momentum (ForceRequest::stored_momentum)");
  CLI11_PARSE(app, argc, argv);

  ForceCache cache(cache_dir);
  const std::string full_id = "full-v" + std::to_string(kFullModelVersion);
  auto req = [&](uint64_t seed) {
    ForceRequest r;
    r.seed_type = type;
    r.freq_hz = f;
    r.amp_m = a_mm * 1e-3;
    r.sma_g_cm2 = k;
    r.patch_m = patch_mm * 1e-3;
    r.duration_s = cycles / f;
    r.seed = seed;
    r.warmup_cycles = warmup;
    r.warmup_max_cycles = warmup_max;
    return r;
  };
  std::printf("type %d f %.2f Hz A %.2f mm kappa %.2f g/cm2 (Gamma %.3f), %d cycles\n", type, f, a_mm, k,
              Gamma(f, a_mm * 1e-3), cycles);
  std::vector<ForceWaveform> full(seeds.size());
  if (!no_full) {
    std::atomic<size_t> next{0};
    std::vector<std::thread> pool;
    for (int j = 0; j < jobs; ++j)
      pool.emplace_back([&] {
        for (size_t i; (i = next++) < seeds.size();) {
          const ForceRequest r = req(seeds[i]);
          full[i] = cache.GetOrCompute(ForceCache::KeyFor(r, "full", full_id), [&] { return RunFullDem(r); });
        }
      });
    for (auto& t : pool) t.join();
  }
  std::printf("%-8s %6s %-6s %8s %9s %9s", "model", "seed", "warm", "|F1|/W", "argF1deg", "mean/W");
  for (int n : windows) std::printf("  sd%-3d", n);
  std::printf("   wall_s\n");
  double ah = 0, aa = 0, am = 0;
  std::vector<double> asd(windows.size(), 0);
  for (size_t i = 0; i < full.size() && !no_full; ++i) {
    const Stats s = Measure(full[i], f, windows);
    std::printf("%-8s %6llu %3d%-3s %8.4f %9.2f %9.4f", "full", static_cast<unsigned long long>(seeds[i]),
                full[i].warmup_cycles, full[i].warmup_stationary ? "" : "cap", s.h1, s.arg1_deg, s.mean_rel);
    for (double x : s.window_sd) std::printf("  %.4f", x);
    std::printf("   %.1f\n", full[i].wall_s);
    std::printf("         warm-up z (mm):");
    for (double z : full[i].warmup_com_m) std::printf(" %.2f", z * 1e3);
    std::printf("\n         warm-up j     :");
    for (double j : full[i].warmup_impulse_rel) std::printf(" %.3f", j);
    std::printf("\n");
    ah += s.h1 / full.size();
    aa += s.arg1_deg / full.size();
    am += s.mean_rel / full.size();
    for (size_t n = 0; n < windows.size(); ++n) asd[n] += s.window_sd[n] / full.size();
  }
  if (!no_full) {
    std::printf("%-8s %6s %-6s %8.4f %9.2f %9.4f", "full-avg", "", "", ah, aa, am);
    for (double x : asd) std::printf("  %.4f", x);
    std::printf("\n");
  }
  const ReducedParams p = LoadReducedParams(params_path.empty() ? DefaultReducedParamsPath() : params_path);
  for (uint64_t seed : seeds) {
    ForceRequest r = req(seed);
    r.stored_momentum = stored;
    const ForceWaveform w = RunReducedModel(r, p);
    const Stats s = Measure(w, f, windows);
    std::printf("%-8s %6llu %-6s %8.4f %9.2f %9.4f", "reduced", static_cast<unsigned long long>(seed), "", s.h1, s.arg1_deg,
                s.mean_rel);
    for (double x : s.window_sd) std::printf("  %.4f", x);
    std::printf("   %.4f%s\n", w.wall_s, w.in_validated_range ? "" : "  (outside validated range)");
  }
  return 0;
}
