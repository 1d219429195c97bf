// `seedsim force`: force of the seed bed on the tray, full DEM or reduced model.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "dem/cache_auth.h"
#include "dem/force_cache.h"
#include "dem/force_model.h"
#include "dem/reduced_model.h"
#include "pipeline/cache_limit.h"
#include "pipeline/stage_inputs.h"
#include "exit_codes.h"
#include "output.h"

namespace seedsim::app {

namespace {

struct ForceArgs {
  int seed_type = 0;
  double freq_hz = 0, amp_mm = -1, sma = 0, duration_s = 0;
  std::string model, out, params_path;
  CacheArgs cache;
  uint64_t seed = 0;
  double patch_mm = 20, sample_hz = 50000;  // the scene key force.sample_hz's default
  bool json = false;
  int spheres = 5, threads = 1, warmup = -1;
  double dt_fraction = 0.2;
  std::vector<double> direction, sensor;
};

void CheckArgs(const ForceArgs& a) {
  if (a.seed_type != 1 && a.seed_type != 2) throw UsageError("--seed-type must be 1 or 2");
  if (a.model != "full" && a.model != "reduced") throw UsageError("--model must be 'full' or 'reduced'");
  if (!(a.freq_hz > 0 && a.freq_hz <= 200)) throw UsageError("--freq-hz must be in (0, 200]");
  if (!(a.amp_mm >= 0 && a.amp_mm <= 50)) throw UsageError("--amp-mm must be in [0, 50]");
  if (!(a.sma > 0 && a.sma <= 10)) throw UsageError("--sma-g-cm2 must be in (0, 10]");
  if (!(a.duration_s > 0 && a.duration_s <= 1000)) throw UsageError("--duration-s must be in (0, 1000]");
  if (!(a.patch_mm > 0 && a.patch_mm <= 500)) throw UsageError("--patch-mm must be in (0, 500]");
  if (!(a.sample_hz >= 5000 && a.sample_hz <= 200000)) throw UsageError("--sample-hz must be in [5000, 200000]");
  if (a.threads != 1 && a.threads != 2) throw UsageError("--threads must be 1 or 2");
  if (a.spheres < 1 || a.spheres > 64) throw UsageError("--spheres must be in 1..64");
  if (!(a.dt_fraction > 0)) throw UsageError("--dt-fraction must be > 0");
  if (a.warmup < -1) throw UsageError("--warmup-cycles must be >= 0, or -1 (until the bed is stationary)");
  if (a.out.empty()) throw UsageError("--out must name a file");
}

// The request, through the pipeline's builder (the one a scene's force stage uses).
dem::ForceRequest RequestOf(const ForceArgs& a) {
  pipeline::ForceSettings f;
  f.seed_type = a.seed_type;
  f.freq_hz = a.freq_hz;
  f.amp_mm = a.amp_mm;
  f.sma_g_cm2 = a.sma;
  f.duration_s = a.duration_s;
  f.seed = a.seed;
  f.patch_mm = a.patch_mm;
  f.sample_hz = a.sample_hz;
  f.spheres_per_seed = a.spheres;
  f.threads = a.threads;
  f.dt_fraction = a.dt_fraction;
  f.warmup_cycles = a.warmup;
  if (!a.direction.empty()) {
    if (a.direction.size() != 3) throw UsageError("--direction needs 3 components");
    const double n = std::sqrt(a.direction[0] * a.direction[0] + a.direction[1] * a.direction[1] +
                               a.direction[2] * a.direction[2]);
    if (!(n > 0)) throw UsageError("--direction must not be zero");
    for (std::size_t k = 0; k < 3; ++k) f.direction[k] = a.direction[k] / n;
  }
  dem::ForceRequest r = pipeline::BuildForceRequest(f);
  if (!a.sensor.empty()) {
    if (a.model != "full") throw UsageError("--sensor needs --model full");
    if (a.sensor.size() != 4 || !(0 <= a.sensor[0] && a.sensor[0] < a.sensor[1] && a.sensor[1] <= 1 &&
                                  0 <= a.sensor[2] && a.sensor[2] < a.sensor[3] && a.sensor[3] <= 1))
      throw UsageError("--sensor needs x0,x1,y0,y1 as fractions of the patch with x0<x1, y0<y1");
    r.sensor = true;
    for (int k = 0; k < 4; ++k) r.sensor_box[k] = a.sensor[k];
  }
  return r;
}

nlohmann::ordered_json Summary(const ForceArgs& a, const dem::ForceWaveform& w, double wall, bool hit) {
  nlohmann::ordered_json j;
  j["model"] = a.model;
  j["seed_type"] = a.seed_type;
  j["freq_hz"] = a.freq_hz;
  j["amp_mm"] = a.amp_mm;
  j["sma_g_cm2"] = a.sma;
  j["gamma"] = dem::Gamma(a.freq_hz, a.amp_mm * 1e-3);
  j["seed"] = a.seed;
  j["seed_count"] = w.seed_count;
  j["seed_mass_kg"] = w.seed_mass_kg;
  j["patch_area_m2"] = w.patch_area_m2;
  j["weight_n"] = w.weight_n;
  j["mean_force_n"] = w.mean_force_n;
  j["mean_over_weight"] = w.mean_force_n / w.weight_n;
  j["whole_cycles"] = w.whole_cycles;
  j["sample_hz"] = w.sample_hz;
  j["samples"] = w.force_n.size();
  j["wall_s"] = wall;
  j["model_wall_s"] = w.wall_s;
  j["cache_hit"] = hit;
  if (a.model == "full") {
    j["sphere_steps_per_s"] = w.sphere_steps_per_s;
    j["sphere_count"] = w.sphere_count;
    j["dt_s"] = w.dt_s;
    j["steps"] = w.steps;
    j["settle_s"] = w.settle_s;
    j["warmup_cycles"] = w.warmup_cycles;
    j["warmup_stationary"] = w.warmup_stationary;
    j["threads"] = a.threads;
  } else {
    j["in_validated_range"] = w.in_validated_range;
    j["range_note"] = w.range_note;
    j["balance_factor"] = w.balance_factor;
  }
  j["out"] = a.out;
  AddVersionKeys(j);
  return j;
}

void Run(const ForceArgs& a) {
  const auto wall0 = std::chrono::steady_clock::now();
  CheckArgs(a);
  const dem::ForceRequest r = RequestOf(a);

  std::string model_id;
  dem::ReducedParams params;
  if (a.model == "full") {
    model_id = "full-v" + std::to_string(dem::kFullModelVersion);
  } else {
    const std::string path = a.params_path.empty() ? dem::DefaultReducedParamsPath() : a.params_path;
    try {
      params = dem::LoadReducedParams(path);
    } catch (const std::exception& e) {
      throw InputError(e.what());
    }
    model_id = dem::ReducedModelId(path, params.model_version);
  }
  auto compute = [&]() -> dem::ForceWaveform {
    std::cerr << "seedsim force: running the " << a.model << " model (" << dem::SeedCount(r.seed_type, r.sma_g_cm2, r.patch_m)
              << " seeds)\n";
    return a.model == "full" ? dem::RunFullDem(r, CliProgress()) : dem::RunReducedModel(r, params);
  };
  dem::ForceWaveform w;
  bool hit = false;
  try {
    if (a.cache.no_cache) {
      w = compute();
    } else {
      // The same layout as `seedsim run`: waveforms in <cache dir>/force/.
      const dem::ForceCache cache((std::filesystem::path(a.cache.dir) / "force").string());
      const std::string key = dem::ForceCache::KeyFor(r, a.model, model_id);
      w = cache.GetOrCompute(key, compute, &hit);
      std::cerr << "seedsim force: cache " << (hit ? "hit " : "miss, stored ") << cache.PathFor(key) << "\n";
      const double max_mb = a.cache.max_mb >= 0 ? a.cache.max_mb : pipeline::kDefaultCacheMaxMb;
      if (max_mb > 0) pipeline::EnforceCacheLimit(a.cache.dir, pipeline::MbToBytes(max_mb));
      pipeline::RecordCapInForce(a.cache.dir, {max_mb, a.cache.max_mb >= 0 ? "--cache-max-mb" : "default"});
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  } catch (const dem::CacheKeyError&) {
    throw;  // the cache key file, not the model: exit 3 (main.cc)
  } catch (const std::runtime_error& e) {
    std::cerr << "seedsim force: error: model failed: " << e.what() << "\n";
    SetExitCode(kSimulationError);
    return;
  }
  if (!w.in_validated_range) std::cerr << "seedsim force: WARNING: " << w.range_note << "\n";
  if (a.model == "full")
    std::cerr << "seedsim force: warm-up " << w.warmup_cycles << " cycles"
              << (w.warmup_stationary ? "" : " (stopped at the cap, bed not yet stationary)") << "\n";
  try {
    dem::WriteCsv(w, a.out);
  } catch (const std::exception& e) {
    std::cerr << "seedsim force: error: " << e.what() << "\n";
    SetExitCode(kFailure);
    return;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  (a.json ? std::cerr : std::cout) << "seedsim force: " << w.force_n.size() << " samples -> " << a.out << "; mean/weight = "
                                   << w.mean_force_n / w.weight_n << " over " << w.whole_cycles << " cycles\n";
  if (a.json) std::cout << Summary(a, w, wall, hit).dump() << std::endl;
  SetExitCode(kOk);
}

}  // namespace

void AddForceCommand(CLI::App& app) {
  auto args = std::make_shared<ForceArgs>();
  CLI::App* cmd = app.add_subcommand("force", "Force of the seed bed on the vibrating tray (full DEM or reduced model)");
  cmd->add_option("--seed-type", args->seed_type, "seed type: 1 (3.75x1.60x1.05 mm) or 2 (2.85x1.55x1.35 mm)")->required();
  cmd->add_option("--freq-hz", args->freq_hz, "vibration frequency f, Hz")->required();
  cmd->add_option("--amp-mm", args->amp_mm, "vibration amplitude A (single amplitude), mm")->required();
  cmd->add_option("--sma-g-cm2", args->sma, "seeds mass per unit area kappa, g/cm^2")->required();
  cmd->add_option("--model", args->model, "full (multi-sphere DEM) or reduced (fitted bouncing-bed model)")->required();
  cmd->add_option("--duration-s", args->duration_s, "vibrated time written out, s (settling and warm-up not written)")
      ->required();
  cmd->add_option("--seed", args->seed, "random seed (insertion / cycle-to-cycle scatter)")->required();
  cmd->add_option("--patch-mm", args->patch_mm, "side of the square periodic tray patch, mm (default 20)");
  cmd->add_option("--sample-hz", args->sample_hz,
                  "output sample rate, 5000-200000 Hz (default 50000, as the scene key force.sample_hz); samples are "
                  "interval averages");
  cmd->add_option("--out", args->out, "output CSV: t_s,floor_z_m,force_n[,sensor_force_n]")->required();
  cmd->add_flag("--json", args->json, "print one JSON summary on standard output");
  cmd->add_option("--spheres", args->spheres, "full model: sub-spheres per seed (default 5; 1 = single sphere)");
  cmd->add_option("--threads", args->threads, "full model: threads, 1 or 2 (results identical)");
  cmd->add_option("--dt-fraction", args->dt_fraction, "full model: time step as a fraction of the Rayleigh time (default 0.2, max 1)");
  cmd->add_option("--warmup-cycles", args->warmup, "full model: vibrated cycles before the written window; -1 (default): until the bed is stationary");
  cmd->add_option("--direction", args->direction, "full model: direction of the tray motion x,y,z (default 0,0,1)")->delimiter(',');
  cmd->add_option("--sensor", args->sensor, "full model: sensor footprint x0,x1,y0,y1 (fractions of the patch)")->delimiter(',');
  cmd->add_option("--params", args->params_path, "reduced model: parameter file (default models/reduced/params.json)");
  AddCacheOptions(cmd, args->cache);
  cmd->callback([args] { Run(*args); });
}

}  // namespace seedsim::app
