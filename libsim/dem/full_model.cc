// Full-DEM force generator: insertion, settling, vibration, recording.
#include <algorithm>
#include <array>
#include <vector>
#include <chrono>
#include <cstdio>
#include <memory>
#include <cmath>
#include <stdexcept>
#include <string>

#include "clump.h"
#include "reduced_model.h"
#include "dem_world.h"
#include "force_model.h"
#include "force_recorder.h"
#include "rng.h"

namespace seedsim::dem {

int SeedCount(int seed_type, double sma_g_cm2, double patch_m) {
  const double m = SeedType(seed_type).Mass();
  const double kappa = sma_g_cm2 * 10.0;  // g/cm² → kg/m²
  const long n = std::lround(kappa * patch_m * patch_m / m);
  return static_cast<int>(std::max<long>(1, n));
}

namespace {

void CheckRequest(const ForceRequest& r) {
  if (r.seed_type != 1 && r.seed_type != 2) throw std::invalid_argument("seed type must be 1 or 2");
  if (!(r.freq_hz > 0 && r.freq_hz <= 200)) throw std::invalid_argument("frequency must be in (0, 200] Hz");
  if (!(r.amp_m >= 0 && r.amp_m <= 0.05)) throw std::invalid_argument("amplitude must be in [0, 50] mm");
  if (!(r.sma_g_cm2 > 0 && r.sma_g_cm2 <= 10)) throw std::invalid_argument("SMA must be in (0, 10] g/cm^2");
  if (!(r.duration_s > 0 && r.duration_s <= 1000)) throw std::invalid_argument("duration must be in (0, 1000] s");
  if (!(r.patch_m > 0 && r.patch_m <= 0.5)) throw std::invalid_argument("patch must be in (0, 500] mm");
  if (!(r.sample_hz >= 1e3 && r.sample_hz <= 1e6)) throw std::invalid_argument("sample rate out of range");
  if (r.warmup_cycles < 0 && r.warmup_cycles != kWarmupUntilStationary)
    throw std::invalid_argument("warm-up cycles must be >= 0, or kWarmupUntilStationary");
  if (r.warmup_cycles > 10000) throw std::invalid_argument("warm-up cycles must be <= 10000");
  if (r.warmup_cycles == kWarmupUntilStationary) {
    if (!(r.warmup_max_cycles >= 4 && r.warmup_max_cycles <= 10000))
      throw std::invalid_argument("warm-up cap must be in [4, 10000] cycles");
    if (!(r.warmup_com_tol_rel > 0 && r.warmup_com_tol_rel < 1) ||
        !(r.warmup_impulse_tol_rel > 0 && r.warmup_impulse_tol_rel < 1))
      throw std::invalid_argument("warm-up tolerances must be in (0, 1)");
  }
  const double dn = std::sqrt(r.direction[0] * r.direction[0] + r.direction[1] * r.direction[1] +
                              r.direction[2] * r.direction[2]);
  if (!(std::fabs(dn - 1) < 1e-6)) throw std::invalid_argument("direction must be a unit vector");
}

// Random sequential insertion without overlap into [0,L)²×[zlo, zhi].
void InsertSeeds(World& world, const ClumpTemplate& t, int n, double L, Rng& rng, double* top) {
  const double vol_frac = 0.18;
  double vseed = 0;
  for (int k = 0; k < t.size(); ++k) vseed += 4.0 / 3.0 * 3.14159265358979 * std::pow(t.r[k], 3);
  const double rmax = t.max_radius();
  const double zlo = t.bounding_radius + 0.2 * rmax;
  double zhi = zlo + std::max(2 * t.bounding_radius, n * vseed / (vol_frac * L * L));
  std::vector<double> sx, sy, sz, sr;  // placed spheres (periodic x,y)
  const double gap = 0.05 * t.min_radius();
  std::vector<std::array<double, 7>> placed;
  for (int i = 0; i < n; ++i) {
    for (int attempt = 0;; ++attempt) {
      if (attempt > 0 && attempt % 400 == 0) zhi += 0.1 * (zhi - zlo) + rmax;
      const double p[3] = {rng.Uniform() * L, rng.Uniform() * L, zlo + rng.Uniform() * (zhi - zlo)};
      double q[4];
      rng.Quaternion(q);
      // Sub-sphere centres of the candidate.
      const double w = q[0], x = q[1], y = q[2], z = q[3];
      const double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                           2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                           2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
      bool ok = true;
      double cx[64], cy[64], cz[64];
      for (int k = 0; k < t.size() && ok; ++k) {
        cx[k] = p[0] + R[0] * t.ox[k] + R[1] * t.oy[k] + R[2] * t.oz[k];
        cy[k] = p[1] + R[3] * t.ox[k] + R[4] * t.oy[k] + R[5] * t.oz[k];
        cz[k] = p[2] + R[6] * t.ox[k] + R[7] * t.oy[k] + R[8] * t.oz[k];
        if (cz[k] - t.r[k] < 0.1 * rmax) ok = false;
        for (size_t m = 0; m < sx.size() && ok; ++m) {
          double dx = std::remainder(cx[k] - sx[m], L), dy = std::remainder(cy[k] - sy[m], L), dz = cz[k] - sz[m];
          const double c = t.r[k] + sr[m] + gap;
          if (dx * dx + dy * dy + dz * dz < c * c) ok = false;
        }
      }
      if (!ok) continue;
      for (int k = 0; k < t.size(); ++k) {
        sx.push_back(cx[k]);
        sy.push_back(cy[k]);
        sz.push_back(cz[k]);
        sr.push_back(t.r[k]);
      }
      placed.push_back({p[0], p[1], p[2], q[0], q[1], q[2], q[3]});
      break;
    }
  }
  // Bodies are numbered bottom to top: a settled bed keeps its layers, so the
  // two halves of the body list (the two threads' shares) touch only near
  // mid-height, which keeps most memory traffic inside one core's cache.
  std::stable_sort(placed.begin(), placed.end(), [](const auto& a, const auto& b) { return a[2] < b[2]; });
  for (const auto& b : placed) {
    const double p[3] = {b[0], b[1], b[2]}, q[4] = {b[3], b[4], b[5], b[6]};
    world.AddBody(t, p, q);
  }
  *top = zhi + t.bounding_radius;
}

}  // namespace

ForceWaveform RunFullDem(const ForceRequest& req) { return RunFullDem(req, progress::Callback()); }

ForceWaveform RunFullDem(const ForceRequest& req, const progress::Callback& on_progress) {
  CheckRequest(req);
  const auto wall0 = std::chrono::steady_clock::now();
  const SeedShape shape = SeedType(req.seed_type);
  const ClumpTemplate tmpl = MakeClump(shape, req.spheres_per_seed);
  const double L = req.patch_m;
  const int n = SeedCount(req.seed_type, req.sma_g_cm2, L);

  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = L;
  cfg.threads = req.threads;
  cfg.dt_fraction = req.dt_fraction;
  World world(cfg);
  Rng rng(req.seed);
  double top = 0;
  InsertSeeds(world, tmpl, n, L, rng, &top);
  const double dt = world.dt();

  // Settling on a still tray: at least the free-fall time from the top plus
  // 50 ms, then until the mean kinetic energy per seed is that of 5 mm/s, or 1.5 s.
  const double t_min = std::sqrt(2 * top / kGravity) + 0.05;
  const double t_max = t_min + 1.5;
  const long check = std::max<long>(1, std::lround(1e-3 / dt));
  const double ke_ok = 0.5 * tmpl.mass * 0.005 * 0.005 * n;
  auto settling = std::make_unique<progress::Reporter>(on_progress, "DEM settling", t_max * 1e3, "ms simulated");
  while (true) {
    world.Run(check);
    settling->Set(world.time() * 1e3);
    if (world.time() >= t_min && world.KineticEnergy() < ke_ok) break;
    if (world.time() >= t_max) break;
  }
  settling.reset();  // final update
  const auto wall_settled = std::chrono::steady_clock::now();
  const long steps_settled = world.steps();
  ForceWaveform out;
  out.model = "full";
  out.settle_s = world.time();
  out.bed_height_m = 2 * world.MeanZ();

  FloorMotion fm;
  fm.amplitude = req.amp_m;
  fm.freq = req.freq_hz;
  for (int k = 0; k < 3; ++k) fm.dir[k] = req.direction[k];
  fm.t_start = world.time();
  world.SetFloorMotion(fm);
  if (req.sensor) {
    SensorArea s;
    s.enabled = true;
    s.x0 = req.sensor_box[0] * L;
    s.x1 = req.sensor_box[1] * L;
    s.y0 = req.sensor_box[2] * L;
    s.y1 = req.sensor_box[3] * L;
    world.SetSensorArea(s);
  }
  const double T = 1.0 / req.freq_hz;
  const double weight = n * tmpl.mass * kGravity;
  const bool until_stationary = req.warmup_cycles == kWarmupUntilStationary;
  const int warm_max = until_stationary ? req.warmup_max_cycles : req.warmup_cycles;
  const int whole = static_cast<int>(std::floor(req.duration_s * req.freq_hz + 1e-9));
  // Progress total: the written window plus the warm-up (its cap when stationary).
  progress::Reporter vibration(on_progress, "DEM vibration", (warm_max * T + req.duration_s) * 1e3, "ms simulated");
  long step_count = 0;

  // Warm-up, cycle by cycle: per-cycle impulse (the step straddling a cycle
  // boundary split exactly) and time-mean centre-of-mass height.
  int warm = 0;
  bool stationary = !until_stationary;
  double last_t0 = -1, last_f[2] = {0, 0};  // the step that crossed the end of the warm-up
  double carry_j = 0, carry_z = 0, carry_t = 0;  // share of the straddling step in the next cycle
  while (warm < warm_max) {
    const double cyc_a = fm.t_start + warm / req.freq_hz, cyc_b = fm.t_start + (warm + 1) / req.freq_hz;
    double j = carry_j, zsum = carry_z, zt = carry_t;
    carry_j = carry_z = carry_t = 0;
    while (world.time() < cyc_b) {
      if (++step_count % 256 == 0) vibration.Set((world.time() - fm.t_start) * 1e3);
      const double t0 = world.time();
      world.Step();
      last_t0 = t0;
      last_f[0] = world.last_floor_force();
      last_f[1] = world.last_sensor_force();
      const double zc = world.MeanZ();
      const double a = std::max(t0, cyc_a), b = std::min(t0 + dt, cyc_b);
      if (b > a) {
        j += last_f[0] * (b - a);
        zsum += zc * (b - a);
        zt += b - a;
      }
      if (t0 + dt > cyc_b) {
        const double over = t0 + dt - cyc_b;
        carry_j = last_f[0] * over;
        carry_z = zc * over;
        carry_t = over;
      }
    }
    out.warmup_impulse_rel.push_back(j / (weight * T));
    out.warmup_com_m.push_back(zt > 0 ? zsum / zt : world.MeanZ());
    ++warm;
    if (until_stationary && warm >= 4) {
      const auto& z = out.warmup_com_m;
      const auto& ji = out.warmup_impulse_rel;
      const size_t k = z.size();
      const double za = 0.5 * (z[k - 4] + z[k - 3]), zb = 0.5 * (z[k - 2] + z[k - 1]);
      const double ja = 0.5 * (ji[k - 4] + ji[k - 3]), jb = 0.5 * (ji[k - 2] + ji[k - 1]);
      const bool com_ok = std::fabs(zb - za) <= req.warmup_com_tol_rel * std::fabs(zb) + 0.05e-3;
      const bool imp_ok = std::fabs(jb - ja) <= req.warmup_impulse_tol_rel &&
                          std::fabs(0.5 * (ja + jb) - 1) <= 2 * req.warmup_impulse_tol_rel;
      if (com_ok && imp_ok) {
        stationary = true;
        break;
      }
    }
  }
  out.warmup_cycles = warm;
  out.warmup_stationary = stationary;

  const double t_rec = fm.t_start + warm / req.freq_hz;  // as before for a fixed warm-up (bit-identical)
  // The written window is rounded up to whole samples.
  const double t_end = t_rec + std::ceil(req.duration_s * req.sample_hz - 1e-9) / req.sample_hz;
  const double t_cyc_end = t_rec + whole / req.freq_hz;
  ForceRecorder rec(req.sample_hz, t_rec, 2);
  double impulse = 0;
  // The step that crossed t_rec: its part after t_rec is written.
  if (last_t0 >= 0 && last_t0 + dt > t_rec) {
    rec.Add(last_t0, dt, last_f);
    const double a = t_rec, b = std::min(last_t0 + dt, whole > 0 ? t_cyc_end : t_end);
    if (b > a) impulse += last_f[0] * (b - a);
  }
  while (world.time() < t_end) {
    if (++step_count % 256 == 0) vibration.Set((world.time() - fm.t_start) * 1e3);
    const double t0 = world.time();
    world.Step();
    const double f[2] = {world.last_floor_force(), world.last_sensor_force()};
    rec.Add(t0, dt, f);
    const double a = std::max(t0, t_rec), b = std::min(t0 + dt, whole > 0 ? t_cyc_end : t_end);
    if (b > a) impulse += f[0] * (b - a);
  }
  vibration.Set((warm_max * T + req.duration_s) * 1e3);
  vibration.Finish();
  const auto wall1 = std::chrono::steady_clock::now();

  out.sample_hz = req.sample_hz;
  out.force_n = rec.Samples(0, t_end);
  if (req.sensor) out.sensor_n = rec.Samples(1, t_end);
  const size_t ns = out.force_n.size();
  out.t_s.resize(ns);
  out.floor_z_m.resize(ns);
  const double w = 2 * kPi * req.freq_hz;
  for (size_t k = 0; k < ns; ++k) {
    out.t_s[k] = (k + 0.5) / req.sample_hz;
    out.floor_z_m[k] = req.direction[2] * req.amp_m * std::sin(w * (out.t_s[k] + warm / req.freq_hz));
  }
  out.seed_count = n;
  out.seed_mass_kg = n * tmpl.mass;
  out.patch_area_m2 = L * L;
  out.weight_n = out.seed_mass_kg * kGravity;
  out.whole_cycles = whole;
  // Over the whole cycles; if the window is shorter than one cycle, over the window.
  out.mean_force_n = impulse / (whole > 0 ? whole / req.freq_hz : t_end - t_rec);
  out.wall_s = std::chrono::duration<double>(wall1 - wall0).count();
  out.settle_wall_s = std::chrono::duration<double>(wall_settled - wall0).count();
  out.vibrate_wall_s = std::chrono::duration<double>(wall1 - wall_settled).count();
  out.vibrate_sim_s = world.time() - fm.t_start;
  out.vibrate_sphere_steps_per_s = out.vibrate_wall_s > 0
      ? static_cast<double>(world.steps() - steps_settled) * world.sphere_count() / out.vibrate_wall_s : 0;
  out.sphere_count = world.sphere_count();
  out.steps = world.steps();
  out.dt_s = dt;
  out.sphere_steps_per_s = out.wall_s > 0 ? static_cast<double>(world.steps()) * world.sphere_count() / out.wall_s : 0;
  out.range_note = SmallPatchNote(req);
  out.in_validated_range = out.range_note.empty();
  return out;
}

std::string SmallPatchNote(const ForceRequest& req) {
  const double gamma = Gamma(req.freq_hz, req.amp_m);
  if (gamma < kSkippingGammaMin || req.sma_g_cm2 < kSkippingKappaMinGCm2 || req.patch_m >= kLandingPatchMinM - 1e-12)
    return "";
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "thick bed at high Gamma (%.2f, %.2f g/cm2) on a %.0f mm periodic patch: such a patch skips part of a "
                "landing now and then, and its readings are 2-6 %% of reading high; on a %.0f mm patch (bed.patch_mm) "
                "they read within 0.7 %% (models/reduced/README.md)",
                gamma, req.sma_g_cm2, req.patch_m * 1e3, kLandingPatchMinM * 1e3);
  return buf;
}

}  // namespace seedsim::dem
