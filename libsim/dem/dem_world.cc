#include "dem_world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace seedsim::dem {

// Sense-reversing barrier: spins briefly, then sleeps on the atomic (futex).
struct World::Barrier {
  explicit Barrier(int n) : n(n) {}
  void Wait() {
    const int gen = generation.load(std::memory_order_acquire);
    if (count.fetch_add(1, std::memory_order_acq_rel) == n - 1) {
      count.store(0, std::memory_order_relaxed);
      generation.store(gen + 1, std::memory_order_seq_cst);
      if (sleepers.load(std::memory_order_seq_cst) > 0) generation.notify_all();
      return;
    }
    // A very short spin, then sleep on the futex. Measured on the 2-vCPU
    // VM this project runs on: long spins (with or without PAUSE) made the
    // step 1.5–7× slower (pause-loop exits / shared core); short spin + futex
    // is the least bad and is robust when the machine is oversubscribed.
    for (int k = 0; k < 40; ++k) {
      if (generation.load(std::memory_order_acquire) != gen) return;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
    sleepers.fetch_add(1, std::memory_order_seq_cst);
    while (generation.load(std::memory_order_seq_cst) == gen) generation.wait(gen);
    sleepers.fetch_sub(1, std::memory_order_seq_cst);
  }
  const int n;
  alignas(64) std::atomic<int> count{0};
  alignas(64) std::atomic<int> generation{0};
  alignas(64) std::atomic<int> sleepers{0};
};

World::World(const WorldConfig& cfg) : cfg_(cfg) {
  if (cfg_.threads < 1 || cfg_.threads > kChunks)
    throw std::invalid_argument("threads must be 1 or 2");
  if (!(cfg_.patch_x > 0 && cfg_.patch_y > 0)) throw std::invalid_argument("patch size must be > 0");
  if (!(cfg_.dt_fraction > 0)) throw std::invalid_argument("dt_fraction must be > 0");
  buf_.resize(kChunks);
}

World::~World() {
  if (!workers_.empty()) {
    stop_.store(true);
    barrier_->Wait();
    for (auto& t : workers_) t.join();
  }
}

int World::AddBody(const ClumpTemplate& t, const double pos[3], const double quat[4],
                   const double vel[3], const double omega[3]) {
  if (prepared_) throw std::logic_error("World::AddBody after the first step");
  const int b = body_count();
  bx_.push_back(pos[0]);
  by_.push_back(pos[1]);
  bz_.push_back(pos[2]);
  vx_.push_back(vel ? vel[0] : 0);
  vy_.push_back(vel ? vel[1] : 0);
  vz_.push_back(vel ? vel[2] : 0);
  wx_.push_back(omega ? omega[0] : 0);
  wy_.push_back(omega ? omega[1] : 0);
  wz_.push_back(omega ? omega[2] : 0);
  double n = std::sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]);
  if (!(n > 0)) throw std::invalid_argument("zero quaternion");
  q0_.push_back(quat[0] / n);
  q1_.push_back(quat[1] / n);
  q2_.push_back(quat[2] / n);
  q3_.push_back(quat[3] / n);
  mass_.push_back(t.mass);
  inv_mass_.push_back(1.0 / t.mass);
  i0_.push_back(t.inertia[0]);
  i1_.push_back(t.inertia[1]);
  i2_.push_back(t.inertia[2]);
  first_sphere_.push_back(sphere_count());
  n_spheres_.push_back(t.size());
  // Sphere fast path: one sub-sphere at the centre and isotropic inertia, so
  // the arm is zero and the Euler equations have no gyroscopic term.
  sphere_body_.push_back(cfg_.sphere_fast_path && t.size() == 1 && t.ox[0] == 0 && t.oy[0] == 0 && t.oz[0] == 0 &&
                         t.inertia[0] == t.inertia[1] && t.inertia[1] == t.inertia[2]);
  for (int k = 0; k < t.size(); ++k) {
    sb_.push_back(b);
    sox_.push_back(t.ox[k]);
    soy_.push_back(t.oy[k]);
    soz_.push_back(t.oz[k]);
    sr_.push_back(t.r[k]);
  }
  return b;
}

double World::RayleighLimit() const {
  if (sr_.empty()) throw std::logic_error("World: no bodies");
  return RayleighTime(*std::min_element(sr_.begin(), sr_.end()), cfg_.seed_material);
}

double World::dt() {
  if (!prepared_) Prepare();
  return dt_;
}

static inline void RotMat(double w, double x, double y, double z, double R[9]) {
  R[0] = 1 - 2 * (y * y + z * z);
  R[1] = 2 * (x * y - w * z);
  R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z);
  R[4] = 1 - 2 * (x * x + z * z);
  R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y);
  R[7] = 2 * (y * z + w * x);
  R[8] = 1 - 2 * (x * x + y * y);
}

static inline double Wrap(double v, double L) {
  if (v >= L) v -= L;
  else if (v < 0) v += L;
  return v;
}

void World::Prepare() {
  if (sr_.empty()) throw std::logic_error("World: no bodies");
  const double limit = RayleighLimit();
  dt_ = cfg_.dt > 0 ? cfg_.dt : cfg_.dt_fraction * limit;
  if (!(dt_ <= limit))
    throw std::invalid_argument("DEM time step " + std::to_string(dt_ * 1e6) +
                                " us exceeds the stable limit (Rayleigh time of the smallest "
                                "sub-sphere, " + std::to_string(limit * 1e6) + " us)");
  const double rmin = *std::min_element(sr_.begin(), sr_.end());
  const double rmax = *std::max_element(sr_.begin(), sr_.end());
  skin_ = cfg_.skin > 0 ? cfg_.skin : 0.2 * rmin;
  // Minimum image must be unique: the patch must exceed twice the interaction range,
  // and a clump must not reach its own periodic image.
  double bound = 0;
  for (int b = 0; b < body_count(); ++b)
    for (int s = first_sphere_[b]; s < first_sphere_[b] + n_spheres_[b]; ++s)
      bound = std::max(bound, std::sqrt(sox_[s] * sox_[s] + soy_[s] * soy_[s] + soz_[s] * soz_[s]) + sr_[s]);
  const double need = std::max(2 * (2 * rmax + skin_), 2 * bound + 2 * rmax + skin_);
  if (cfg_.patch_x < need || cfg_.patch_y < need)
    throw std::invalid_argument("patch too small for these seeds: need at least " +
                                std::to_string(need * 1e3) + " mm per side");
  const int ns = sphere_count(), nb = body_count();
  ax_.assign(ns, 0);
  ay_.assign(ns, 0);
  az_.assign(ns, 0);
  px_.assign(ns, 0);
  py_.assign(ns, 0);
  pz_.assign(ns, 0);
  hfx_.assign(ns, 0);
  hfy_.assign(ns, 0);
  hfz_.assign(ns, 0);
  for (auto& b : buf_) b.assign(6 * static_cast<size_t>(nb), 0.0);
  rot_.assign(9 * static_cast<size_t>(nb), 0.0);
  for (int b = 0; b < nb; ++b) {
    bx_[b] = Wrap(std::fmod(bx_[b], cfg_.patch_x), cfg_.patch_x);
    by_[b] = Wrap(std::fmod(by_[b], cfg_.patch_y), cfg_.patch_y);
    double* R = &rot_[9 * static_cast<size_t>(b)];
    RotMat(q0_[b], q1_[b], q2_[b], q3_[b], R);
    for (int s = first_sphere_[b]; s < first_sphere_[b] + n_spheres_[b]; ++s) {
      ax_[s] = R[0] * sox_[s] + R[1] * soy_[s] + R[2] * soz_[s];
      ay_[s] = R[3] * sox_[s] + R[4] * soy_[s] + R[5] * soz_[s];
      az_[s] = R[6] * sox_[s] + R[7] * soy_[s] + R[8] * soz_[s];
      px_[s] = Wrap(bx_[b] + ax_[s], cfg_.patch_x);
      py_[s] = Wrap(by_[b] + ay_[s], cfg_.patch_y);
      pz_[s] = bz_[b] + az_[s];
    }
  }
  chunk_body_begin_.resize(kChunks + 1);
  for (int c = 0; c <= kChunks; ++c) chunk_body_begin_[c] = static_cast<int>(static_cast<long>(nb) * c / kChunks);
  prepared_ = true;
  Rebuild();
  if (cfg_.threads > 1) {
    barrier_ = std::make_unique<Barrier>(cfg_.threads);
    for (int id = 1; id < cfg_.threads; ++id) workers_.emplace_back([this, id] { WorkerLoop(id); });
  }
}

void World::Rebuild() {
  ++rebuilds_;
  const int ns = sphere_count();
  const double Lx = cfg_.patch_x, Ly = cfg_.patch_y;
  const double rmax = *std::max_element(sr_.begin(), sr_.end());
  const double h = 2 * rmax + skin_;
  const int nx = std::max(1, static_cast<int>(Lx / h));
  const int ny = std::max(1, static_cast<int>(Ly / h));
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (int s = 0; s < ns; ++s) {
    if (!std::isfinite(pz_[s]) || !std::isfinite(px_[s]) || !std::isfinite(py_[s]))
      throw std::runtime_error("DEM diverged (non-finite position) at t = " + std::to_string(time_) + " s");
    zmin = std::min(zmin, pz_[s]);
    zmax = std::max(zmax, pz_[s]);
  }
  const int nz = std::min(1 << 20, static_cast<int>((zmax - zmin) / h) + 1);
  const double cx = nx / Lx, cy = ny / Ly, cz = 1.0 / h;
  const long ncell = static_cast<long>(nx) * ny * nz;
  if (ncell > 50'000'000) throw std::runtime_error("DEM: bed spread too far in z (cell grid too large)");
  cell_start_.assign(ncell + 1, 0);
  cell_of_.resize(ns);
  for (int s = 0; s < ns; ++s) {
    const int ix = std::min(nx - 1, static_cast<int>(px_[s] * cx));
    const int iy = std::min(ny - 1, static_cast<int>(py_[s] * cy));
    const int iz = std::min(nz - 1, static_cast<int>((pz_[s] - zmin) * cz));
    cell_of_[s] = (iz * ny + iy) * nx + ix;
    ++cell_start_[cell_of_[s] + 1];
  }
  for (long c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(ns);
  {
    std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (int s = 0; s < ns; ++s) cell_items_[fill[cell_of_[s]]++] = s;
  }
  tmp_i_.clear();
  tmp_j_.clear();
  const double hx = 0.5 * Lx, hy = 0.5 * Ly;
  std::vector<int> cand;
  int cells[27];
  for (int i = 0; i < ns; ++i) {
    const int c = cell_of_[i];
    const int ix = c % nx, iy = (c / nx) % ny, iz = c / (nx * ny);
    int nc = 0;
    for (int dz = -1; dz <= 1; ++dz) {
      const int jz = iz + dz;
      if (jz < 0 || jz >= nz) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int jy = (iy + dy + ny) % ny;
        for (int dx = -1; dx <= 1; ++dx) {
          const int jx = (ix + dx + nx) % nx;
          cells[nc++] = (jz * ny + jy) * nx + jx;
        }
      }
    }
    std::sort(cells, cells + nc);
    nc = static_cast<int>(std::unique(cells, cells + nc) - cells);
    cand.clear();
    const int bi = sb_[i];
    for (int k = 0; k < nc; ++k) {
      for (int m = cell_start_[cells[k]]; m < cell_start_[cells[k] + 1]; ++m) {
        const int j = cell_items_[m];
        if (j <= i || sb_[j] == bi) continue;
        double dx = px_[i] - px_[j], dy = py_[i] - py_[j], dz = pz_[i] - pz_[j];
        if (dx > hx) dx -= Lx; else if (dx < -hx) dx += Lx;
        if (dy > hy) dy -= Ly; else if (dy < -hy) dy += Ly;
        const double cut = sr_[i] + sr_[j] + skin_;
        if (dx * dx + dy * dy + dz * dz < cut * cut) cand.push_back(j);
      }
    }
    std::sort(cand.begin(), cand.end());
    for (int j : cand) {
      tmp_i_.push_back(i);
      tmp_j_.push_back(j);
    }
  }
  // Carry the tangential springs over (both lists are sorted by (i, j)).
  const size_t np = tmp_i_.size();
  tmp_hx_.assign(np, 0);
  tmp_hy_.assign(np, 0);
  tmp_hz_.assign(np, 0);
  size_t o = 0;
  for (size_t p = 0; p < np && o < pi_.size(); ++p) {
    const auto key = [](int a, int b) { return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b); };
    const uint64_t kn = key(tmp_i_[p], tmp_j_[p]);
    while (o < pi_.size() && key(pi_[o], pj_[o]) < kn) ++o;
    if (o < pi_.size() && key(pi_[o], pj_[o]) == kn) {
      tmp_hx_[p] = hx_[o];
      tmp_hy_[p] = hy_[o];
      tmp_hz_[p] = hz_[o];
    }
  }
  pi_.swap(tmp_i_);
  pj_.swap(tmp_j_);
  // Per-pair constants (the same expressions the kernel used per step).
  prs_.resize(np);
  pms_.resize(np);
  for (size_t p = 0; p < np; ++p) {
    const int i = pi_[p], j = pj_[p], bi = sb_[i], bj = sb_[j];
    prs_[p] = sr_[i] * sr_[j] / (sr_[i] + sr_[j]);
    pms_[p] = mass_[bi] * mass_[bj] / (mass_[bi] + mass_[bj]);
  }
  hx_.swap(tmp_hx_);
  hy_.swap(tmp_hy_);
  hz_.swap(tmp_hz_);
  rx_ = px_;
  ry_ = py_;
  rz_ = pz_;
  chunk_pair_begin_.resize(kChunks + 1);
  for (int c = 0; c <= kChunks; ++c) chunk_pair_begin_[c] = static_cast<int>(static_cast<long>(np) * c / kChunks);
}

double World::FloorZ(double t) const {
  if (floor_.amplitude == 0 || t < floor_.t_start) return 0.0;
  return floor_.dir[2] * floor_.amplitude * std::sin(2 * kPi * floor_.freq * (t - floor_.t_start));
}

void World::FloorVelocity(double t, double v[3]) const {
  v[0] = v[1] = v[2] = 0;
  if (floor_.amplitude == 0 || t < floor_.t_start) return;
  const double w = 2 * kPi * floor_.freq;
  const double s = floor_.amplitude * w * std::cos(w * (t - floor_.t_start));
  for (int k = 0; k < 3; ++k) v[k] = floor_.dir[k] * s;
}

void World::ChunkForces(int chunk) {
  double* __restrict F = buf_[chunk].data();
  std::fill(buf_[chunk].begin(), buf_[chunk].end(), 0.0);
  const double Lx = cfg_.patch_x, Ly = cfg_.patch_y, hxp = 0.5 * Lx, hyp = 0.5 * Ly;
  const double dt = dt_;
  const PairLaw& law = cfg_.seed_seed;
  const bool clip = cfg_.clip_tensile;
  const int pb = chunk_pair_begin_[chunk], pe = chunk_pair_begin_[chunk + 1];
  for (int p = pb; p < pe; ++p) {
    const int i = pi_[p], j = pj_[p];
    double dx = px_[i] - px_[j], dy = py_[i] - py_[j];
    const double dz = pz_[i] - pz_[j];
    if (dx > hxp) dx -= Lx; else if (dx < -hxp) dx += Lx;
    if (dy > hyp) dy -= Ly; else if (dy < -hyp) dy += Ly;
    const double ri = sr_[i], rj = sr_[j];
    const double rs = ri + rj;
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 >= rs * rs) {
      hx_[p] = hy_[p] = hz_[p] = 0;
      continue;
    }
    const double d = std::sqrt(d2);
    const double inv = 1.0 / d;
    const double nx = dx * inv, ny = dy * inv, nz = dz * inv;
    const double delta = rs - d;
    const int bi = sb_[i], bj = sb_[j];
    const double r_star = prs_[p];
    const double m_star = pms_[p];
    // Contact point arms from the body centres.
    const double li = ri - 0.5 * delta, lj = rj - 0.5 * delta;
    const double aix = ax_[i] - nx * li, aiy = ay_[i] - ny * li, aiz = az_[i] - nz * li;
    const double ajx = ax_[j] + nx * lj, ajy = ay_[j] + ny * lj, ajz = az_[j] + nz * lj;
    const double vix = vx_[bi] + wy_[bi] * aiz - wz_[bi] * aiy;
    const double viy = vy_[bi] + wz_[bi] * aix - wx_[bi] * aiz;
    const double viz = vz_[bi] + wx_[bi] * aiy - wy_[bi] * aix;
    const double vjx = vx_[bj] + wy_[bj] * ajz - wz_[bj] * ajy;
    const double vjy = vy_[bj] + wz_[bj] * ajx - wx_[bj] * ajz;
    const double vjz = vz_[bj] + wx_[bj] * ajy - wy_[bj] * ajx;
    double xi[3] = {hx_[p], hy_[p], hz_[p]};
    const ContactOut c = HertzMindlin(law, delta, r_star, m_star, nx, ny, nz, vix - vjx, viy - vjy,
                                      viz - vjz, xi, dt, clip);
    hx_[p] = xi[0];
    hy_[p] = xi[1];
    hz_[p] = xi[2];
    double* Fi = F + 6 * bi;
    double* Fj = F + 6 * bj;
    Fi[0] += c.fx;
    Fi[1] += c.fy;
    Fi[2] += c.fz;
    Fi[3] += aiy * c.fz - aiz * c.fy;
    Fi[4] += aiz * c.fx - aix * c.fz;
    Fi[5] += aix * c.fy - aiy * c.fx;
    Fj[0] -= c.fx;
    Fj[1] -= c.fy;
    Fj[2] -= c.fz;
    Fj[3] -= ajy * c.fz - ajz * c.fy;
    Fj[4] -= ajz * c.fx - ajx * c.fz;
    Fj[5] -= ajx * c.fy - ajy * c.fx;
    if (law.rolling > 0 && c.fn > 0) {
      const double rwx = wx_[bi] - wx_[bj], rwy = wy_[bi] - wy_[bj], rwz = wz_[bi] - wz_[bj];
      const double rw = std::sqrt(rwx * rwx + rwy * rwy + rwz * rwz);
      if (rw > 0) {
        const double m = law.rolling * r_star * c.fn / rw;
        Fi[3] -= m * rwx;
        Fi[4] -= m * rwy;
        Fi[5] -= m * rwz;
        Fj[3] += m * rwx;
        Fj[4] += m * rwy;
        Fj[5] += m * rwz;
      }
    }
  }
  // Tray contacts of this chunk's spheres (spheres split like the bodies).
  const PairLaw& tl = cfg_.seed_tray;
  const int sb = chunk_body_begin_[chunk] < body_count() ? first_sphere_[chunk_body_begin_[chunk]] : sphere_count();
  const int se = chunk_body_begin_[chunk + 1] < body_count() ? first_sphere_[chunk_body_begin_[chunk + 1]] : sphere_count();
  const double zf = zf_;
  double ffloor = 0, fsensor = 0;
  for (int s = sb; s < se; ++s) {
    const double r = sr_[s];
    const double delta = r - (pz_[s] - zf);
    if (delta <= 0) {
      hfx_[s] = hfy_[s] = hfz_[s] = 0;
      continue;
    }
    const int b = sb_[s];
    const double l = r - 0.5 * delta;
    const double aix = ax_[s], aiy = ay_[s], aiz = az_[s] - l;
    const double vix = vx_[b] + wy_[b] * aiz - wz_[b] * aiy - vf_[0];
    const double viy = vy_[b] + wz_[b] * aix - wx_[b] * aiz - vf_[1];
    const double viz = vz_[b] + wx_[b] * aiy - wy_[b] * aix - vf_[2];
    double xi[3] = {hfx_[s], hfy_[s], hfz_[s]};
    const ContactOut c = HertzMindlin(tl, delta, r, mass_[b], 0, 0, 1, vix, viy, viz, xi, dt, clip);
    hfx_[s] = xi[0];
    hfy_[s] = xi[1];
    hfz_[s] = xi[2];
    double* Fi = F + 6 * b;
    Fi[0] += c.fx;
    Fi[1] += c.fy;
    Fi[2] += c.fz;
    Fi[3] += aiy * c.fz - aiz * c.fy;
    Fi[4] += aiz * c.fx - aix * c.fz;
    Fi[5] += aix * c.fy - aiy * c.fx;
    ffloor += c.fz;
    if (sensor_.enabled && px_[s] >= sensor_.x0 && px_[s] < sensor_.x1 && py_[s] >= sensor_.y0 &&
        py_[s] < sensor_.y1)
      fsensor += c.fz;
    if (tl.rolling > 0 && c.fn > 0) {
      const double rw = std::sqrt(wx_[b] * wx_[b] + wy_[b] * wy_[b] + wz_[b] * wz_[b]);
      if (rw > 0) {
        const double m = tl.rolling * r * c.fn / rw;
        Fi[3] -= m * wx_[b];
        Fi[4] -= m * wy_[b];
        Fi[5] -= m * wz_[b];
      }
    }
  }
  chunk_floor_[chunk] = ffloor;
  chunk_sensor_[chunk] = fsensor;
}

void World::IntegrateBodies(int part) {
  const int b0 = chunk_body_begin_[part], b1 = chunk_body_begin_[part + 1];
  const double dt = dt_, g = cfg_.gravity, Lx = cfg_.patch_x, Ly = cfg_.patch_y;
  const double hxp = 0.5 * Lx, hyp = 0.5 * Ly;
  double maxd2 = 0;
  for (int b = b0; b < b1; ++b) {
    double f[6];
    for (int k = 0; k < 6; ++k) f[k] = buf_[0][6 * b + k];
    for (int c = 1; c < kChunks; ++c)
      for (int k = 0; k < 6; ++k) f[k] += buf_[c][6 * b + k];
    const double im = inv_mass_[b];
    vx_[b] += dt * f[0] * im;
    vy_[b] += dt * f[1] * im;
    vz_[b] += dt * (f[2] * im - g);
    bx_[b] = Wrap(bx_[b] + dt * vx_[b], Lx);
    by_[b] = Wrap(by_[b] + dt * vy_[b], Ly);
    bz_[b] += dt * vz_[b];
    if (sphere_body_[b]) {
      // Isotropic sphere: ω̇ = T/I in any frame (the orientation is not
      // tracked: nothing depends on it); the arm stays zero.
      wx_[b] += dt * f[3] / i0_[b];
      wy_[b] += dt * f[4] / i0_[b];
      wz_[b] += dt * f[5] / i0_[b];
      const int s = first_sphere_[b];
      px_[s] = bx_[b];
      py_[s] = by_[b];
      pz_[s] = bz_[b];
      double ddx = px_[s] - rx_[s], ddy = py_[s] - ry_[s];
      const double ddz = pz_[s] - rz_[s];
      if (ddx > hxp) ddx -= Lx; else if (ddx < -hxp) ddx += Lx;
      if (ddy > hyp) ddy -= Ly; else if (ddy < -hyp) ddy += Ly;
      maxd2 = std::max(maxd2, ddx * ddx + ddy * ddy + ddz * ddz);
      continue;
    }
    // Rotation: body-frame Euler equations, explicit. R = RotMat(q), kept
    // from the end of the last step (or Prepare).
    double* __restrict R = &rot_[9 * static_cast<size_t>(b)];
    double wb0 = R[0] * wx_[b] + R[3] * wy_[b] + R[6] * wz_[b];
    double wb1 = R[1] * wx_[b] + R[4] * wy_[b] + R[7] * wz_[b];
    double wb2 = R[2] * wx_[b] + R[5] * wy_[b] + R[8] * wz_[b];
    const double tb0 = R[0] * f[3] + R[3] * f[4] + R[6] * f[5];
    const double tb1 = R[1] * f[3] + R[4] * f[4] + R[7] * f[5];
    const double tb2 = R[2] * f[3] + R[5] * f[4] + R[8] * f[5];
    const double I0 = i0_[b], I1 = i1_[b], I2 = i2_[b];
    const double d0 = dt * (tb0 - (I2 - I1) * wb1 * wb2) / I0;
    const double d1 = dt * (tb1 - (I0 - I2) * wb2 * wb0) / I1;
    const double d2 = dt * (tb2 - (I1 - I0) * wb0 * wb1) / I2;
    wb0 += d0;
    wb1 += d1;
    wb2 += d2;
    // q ← q ⊗ exp(½ ω_b dt)
    const double wn = std::sqrt(wb0 * wb0 + wb1 * wb1 + wb2 * wb2);
    if (wn > 0) {
      const double ha = 0.5 * wn * dt;
      double sc, cw;
      if (ha < 1e-2) {  // Taylor series, exact to rounding for |ha| < 1e-2
        const double h2 = ha * ha;
        cw = 1 - h2 * (0.5 - h2 * (1.0 / 24 - h2 / 720));
        sc = 0.5 * dt * (1 - h2 * (1.0 / 6 - h2 * (1.0 / 120 - h2 / 5040)));
      } else {
        sc = std::sin(ha) / wn;
        cw = std::cos(ha);
      }
      const double e1 = wb0 * sc, e2 = wb1 * sc, e3 = wb2 * sc;
      const double a0 = q0_[b], a1 = q1_[b], a2 = q2_[b], a3 = q3_[b];
      double n0 = a0 * cw - a1 * e1 - a2 * e2 - a3 * e3;
      double n1 = a0 * e1 + a1 * cw + a2 * e3 - a3 * e2;
      double n2 = a0 * e2 - a1 * e3 + a2 * cw + a3 * e1;
      double n3 = a0 * e3 + a1 * e2 - a2 * e1 + a3 * cw;
      const double qn = 1.0 / std::sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3);
      q0_[b] = n0 * qn;
      q1_[b] = n1 * qn;
      q2_[b] = n2 * qn;
      q3_[b] = n3 * qn;
      RotMat(q0_[b], q1_[b], q2_[b], q3_[b], R);
    }
    wx_[b] = R[0] * wb0 + R[1] * wb1 + R[2] * wb2;
    wy_[b] = R[3] * wb0 + R[4] * wb1 + R[5] * wb2;
    wz_[b] = R[6] * wb0 + R[7] * wb1 + R[8] * wb2;
    for (int s = first_sphere_[b], se = s + n_spheres_[b]; s < se; ++s) {
      const double ox = sox_[s], oy = soy_[s], oz = soz_[s];
      ax_[s] = R[0] * ox + R[1] * oy + R[2] * oz;
      ay_[s] = R[3] * ox + R[4] * oy + R[5] * oz;
      az_[s] = R[6] * ox + R[7] * oy + R[8] * oz;
      px_[s] = Wrap(bx_[b] + ax_[s], Lx);
      py_[s] = Wrap(by_[b] + ay_[s], Ly);
      pz_[s] = bz_[b] + az_[s];
      double ddx = px_[s] - rx_[s], ddy = py_[s] - ry_[s];
      const double ddz = pz_[s] - rz_[s];
      if (ddx > hxp) ddx -= Lx; else if (ddx < -hxp) ddx += Lx;
      if (ddy > hyp) ddy -= Ly; else if (ddy < -hyp) ddy += Ly;
      maxd2 = std::max(maxd2, ddx * ddx + ddy * ddy + ddz * ddz);
    }
  }
  part_disp2_[part] = maxd2;
}

void World::WorkerLoop(int id) {
  for (;;) {
    barrier_->Wait();
    if (stop_.load(std::memory_order_acquire)) return;
    ChunkForces(id);
    barrier_->Wait();
    IntegrateBodies(id);
    barrier_->Wait();
  }
}

void World::Step() {
  if (!prepared_) Prepare();
  zf_ = FloorZ(time_);
  FloorVelocity(time_, vf_);
  if (cfg_.threads == 1) {
    for (int c = 0; c < kChunks; ++c) ChunkForces(c);
    for (int c = 0; c < kChunks; ++c) IntegrateBodies(c);
  } else {
    barrier_->Wait();
    ChunkForces(0);
    barrier_->Wait();
    IntegrateBodies(0);
    barrier_->Wait();
  }
  double ff = 0, fs = 0, d2 = 0;
  for (int c = 0; c < kChunks; ++c) {
    ff += chunk_floor_[c];
    fs += chunk_sensor_[c];
    d2 = std::max(d2, part_disp2_[c]);
  }
  last_floor_force_ = ff;
  last_sensor_force_ = fs;
  ++steps_;
  time_ = static_cast<double>(steps_) * dt_;
  if (4 * d2 > skin_ * skin_) Rebuild();
}

double World::TotalMass() const {
  double m = 0;
  for (double x : mass_) m += x;
  return m;
}

double World::KineticEnergy(bool gravity_full_step) const {
  double e = 0;
  const double shift = gravity_full_step ? 0.5 * cfg_.gravity * dt_ : 0.0;
  for (int b = 0; b < body_count(); ++b) {
    const double vz = vz_[b] - shift;
    e += 0.5 * mass_[b] * (vx_[b] * vx_[b] + vy_[b] * vy_[b] + vz * vz);
    double R[9];
    RotMat(q0_[b], q1_[b], q2_[b], q3_[b], R);
    const double w0 = R[0] * wx_[b] + R[3] * wy_[b] + R[6] * wz_[b];
    const double w1 = R[1] * wx_[b] + R[4] * wy_[b] + R[7] * wz_[b];
    const double w2 = R[2] * wx_[b] + R[5] * wy_[b] + R[8] * wz_[b];
    e += 0.5 * (i0_[b] * w0 * w0 + i1_[b] * w1 * w1 + i2_[b] * w2 * w2);
  }
  return e;
}

double World::GravityEnergy() const {
  double e = 0;
  for (int b = 0; b < body_count(); ++b) e += mass_[b] * cfg_.gravity * bz_[b];
  return e;
}

double World::PairOverlap(std::size_t p) const {
  const int i = pi_[p], j = pj_[p];
  const double Lx = cfg_.patch_x, Ly = cfg_.patch_y;
  double dx = px_[i] - px_[j], dy = py_[i] - py_[j];
  const double dz = pz_[i] - pz_[j];
  if (dx > 0.5 * Lx) dx -= Lx; else if (dx < -0.5 * Lx) dx += Lx;
  if (dy > 0.5 * Ly) dy -= Ly; else if (dy < -0.5 * Ly) dy += Ly;
  return sr_[i] + sr_[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
}

double World::ElasticEnergy() const {
  if (!prepared_) throw std::logic_error("World::ElasticEnergy before dt()/Step()");
  double e = 0;
  for (size_t p = 0; p < pi_.size(); ++p) {
    const int i = pi_[p], j = pj_[p];
    const double delta = PairOverlap(p);
    if (delta > 0) {
      const double rs = sr_[i] * sr_[j] / (sr_[i] + sr_[j]);
      e += 8.0 / 15.0 * cfg_.seed_seed.e_star * std::sqrt(rs) * std::pow(delta, 2.5);
    }
  }
  const double zf = FloorZ(time_);
  for (int s = 0; s < sphere_count(); ++s) {
    const double delta = sr_[s] - (pz_[s] - zf);
    if (delta > 0) e += 8.0 / 15.0 * cfg_.seed_tray.e_star * std::sqrt(sr_[s]) * std::pow(delta, 2.5);
  }
  return e;
}

double World::MaxOverlapRatio() const {
  if (!prepared_) throw std::logic_error("World::MaxOverlapRatio before dt()/Step()");
  double m = 0;
  const double zf = FloorZ(time_);
  for (int s = 0; s < sphere_count(); ++s) m = std::max(m, (sr_[s] - (pz_[s] - zf)) / sr_[s]);
  for (size_t p = 0; p < pi_.size(); ++p) {
    const int i = pi_[p], j = pj_[p];
    m = std::max(m, PairOverlap(p) / std::min(sr_[i], sr_[j]));
  }
  return m;
}

double World::MaxSpeed() const {
  double m = 0;
  for (int b = 0; b < body_count(); ++b)
    m = std::max(m, vx_[b] * vx_[b] + vy_[b] * vy_[b] + vz_[b] * vz_[b]);
  return std::sqrt(m);
}

double World::MomentumZ() const {
  double p = 0;
  for (int b = 0; b < body_count(); ++b) p += mass_[b] * vz_[b];
  return p;
}

void World::BodyPosition(int b, double p[3]) const { p[0] = bx_[b]; p[1] = by_[b]; p[2] = bz_[b]; }
void World::BodyVelocity(int b, double v[3]) const { v[0] = vx_[b]; v[1] = vy_[b]; v[2] = vz_[b]; }
void World::BodyOmega(int b, double w[3]) const { w[0] = wx_[b]; w[1] = wy_[b]; w[2] = wz_[b]; }
void World::BodyQuaternion(int b, double q[4]) const { q[0] = q0_[b]; q[1] = q1_[b]; q[2] = q2_[b]; q[3] = q3_[b]; }
void World::SetBodyVelocity(int b, const double v[3]) { vx_[b] = v[0]; vy_[b] = v[1]; vz_[b] = v[2]; }

void World::ZeroVelocities() {
  std::fill(vx_.begin(), vx_.end(), 0.0);
  std::fill(vy_.begin(), vy_.end(), 0.0);
  std::fill(vz_.begin(), vz_.end(), 0.0);
  std::fill(wx_.begin(), wx_.end(), 0.0);
  std::fill(wy_.begin(), wy_.end(), 0.0);
  std::fill(wz_.begin(), wz_.end(), 0.0);
}

double World::TopZ() const {
  double t = -std::numeric_limits<double>::infinity();
  for (int s = 0; s < sphere_count(); ++s) t = std::max(t, pz_.empty() ? bz_[sb_[s]] + sr_[s] : pz_[s] + sr_[s]);
  return t;
}

double World::MeanZ() const {
  double z = 0;
  for (int b = 0; b < body_count(); ++b) z += bz_[b];
  return body_count() ? z / body_count() : 0;
}

}  // namespace seedsim::dem
