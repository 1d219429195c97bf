// seedsim::dem::World — rigid multi-sphere bodies on a vibrating tray.
//
// * Bodies: rigid clumps (clump.h), orientation as unit quaternions, explicit
//   Euler equations in the body frame; leapfrog (semi-implicit Euler) for the
//   translation: v(n+½) = v(n−½) + dt F(n)/m, x(n+1) = x(n) + dt v(n+½).
//   Single centred spheres with isotropic inertia take a fast path (ω += dt
//   T/I, no orientation; WorldConfig::sphere_fast_path): the same equations,
//   rounding aside, at about a quarter of the cost per sphere-step.
// * Contacts: Hertz–Mindlin no slip (contact.h) between sub-spheres of
//   different bodies and between every sub-sphere and the tray; m* uses the
//   bodies' masses (clump mass, as multi-sphere codes do); sub-spheres of the
//   same clump never interact.
// * Time step: fraction × Rayleigh time of the smallest sub-sphere (default
//   0.2); any step above the Rayleigh time itself is refused (std::invalid_argument).
// * Domain: periodic in x and y (patch_x × patch_y), open above, the tray is
//   the plane z = z_f(t), z_f = d_z A sin(2π f (t − t_start)) for t ≥ t_start,
//   moving along the unit direction d (the plane stays horizontal; the
//   in-plane part of the motion only enters through the tangential force).
// * Neighbour search: linked cells + Verlet list with a skin, rebuilt when a
//   sub-sphere has moved more than skin/2 (cost linear in the sphere count);
//   tangential springs are carried over to the new list.
// * Threads (1 or 2): the pair list and the sphere list are split into a FIXED
//   number of chunks (kChunks = 2, independent of the thread count); each chunk
//   accumulates into its own per-body buffer, and the buffers are added in
//   chunk order. Results are therefore bit-identical for 1 and 2 threads.
//   Three barriers per step. Measured on the project's 2-vCPU VM (bench/
//   dem_bench.cc): 2 threads run at 0.7–0.8× the 1-thread speed (the vCPUs
//   behave like a shared core for FP-heavy code, and barrier wake-ups are
//   slow there), so 1 thread is the default; run independent beds in
//   parallel processes instead (≈1.7× aggregate measured).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "clump.h"
#include "contact.h"
#include "materials.h"

namespace seedsim::dem {

struct WorldConfig {
  double patch_x = 0.02, patch_y = 0.02;  // m
  PairLaw seed_seed = SeedSeedLaw();
  PairLaw seed_tray = SeedTrayLaw();
  Material seed_material = SeedMaterial();  // for the Rayleigh time
  double gravity = kGravity;
  double dt_fraction = 0.2;  // of the Rayleigh time of the smallest sub-sphere
  double dt = 0;             // > 0: explicit step (still checked against the limit)
  double skin = 0;           // Verlet skin, m; 0: 0.2 × smallest radius
  int threads = 1;           // 1 or 2
  bool clip_tensile = false; // only to demonstrate the alternative in tests
  // Single centred spheres with isotropic inertia skip the rigid-body
  // (quaternion, Euler equations) integration: ω += dt T/I, their orientation
  // is not tracked (BodyQuaternion stays the initial one). Same equations,
  // different rounding; false only for the test comparing both paths.
  bool sphere_fast_path = true;
};

struct FloorMotion {
  double amplitude = 0;       // A, m
  double freq = 0;            // f, Hz
  double dir[3] = {0, 0, 1};  // unit direction of the motion
  double t_start = 0;         // s
};

// Optional sensor footprint on the tray: floor contacts whose contact point
// lies in [x0,x1)×[y0,y1) (periodic coordinates) are summed separately.
struct SensorArea {
  bool enabled = false;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
};

class World {
 public:
  static constexpr int kChunks = 2;
  explicit World(const WorldConfig& cfg);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // pos (m), quaternion (w,x,y,z; normalised here), velocity, angular velocity (world frame).
  int AddBody(const ClumpTemplate& t, const double pos[3], const double quat[4],
              const double vel[3] = nullptr, const double omega[3] = nullptr);
  void SetFloorMotion(const FloorMotion& m) { floor_ = m; }
  void SetSensorArea(const SensorArea& s) { sensor_ = s; }

  // Time step; fixed once the first step is taken (the smallest sub-sphere decides).
  double dt();
  // Rayleigh time of the smallest sub-sphere currently in the world.
  double RayleighLimit() const;

  void Step();
  void Run(long n) {
    for (long k = 0; k < n; ++k) Step();
  }

  // Rebuilds the Verlet list now (the tangential springs carry over, the
  // state is unchanged). For benchmarks of the neighbour search; not while a
  // Step() runs.
  void RebuildNeighbours() {
    if (!prepared_) Prepare();
    Rebuild();
  }

  double time() const { return time_; }
  double FloorZ(double t) const;
  void FloorVelocity(double t, double v[3]) const;
  // Force of the seeds on the tray (normal, +: pushing down on the tray)
  // evaluated during the last step, i.e. held over [time()−dt, time()).
  double last_floor_force() const { return last_floor_force_; }
  double last_sensor_force() const { return last_sensor_force_; }

  // Diagnostics.
  int body_count() const { return static_cast<int>(mass_.size()); }
  int sphere_count() const { return static_cast<int>(sr_.size()); }
  double TotalMass() const;
  // Kinetic energy. Leapfrog velocities are half-step values; with
  // gravity_full_step = true the translational velocity is shifted by −g dt/2
  // (exact full-step value for a body with no contact).
  double KineticEnergy(bool gravity_full_step = false) const;
  double GravityEnergy() const;  // Σ m g z (z of the centre of mass)
  double ElasticEnergy() const;  // Hertz normal energy of all current overlaps
  double MaxSpeed() const;
  double MomentumZ() const;
  double MaxOverlapRatio() const;  // largest δ/r seen among current contacts
  long rebuilds() const { return rebuilds_; }
  long steps() const { return steps_; }
  void BodyPosition(int b, double p[3]) const;
  void BodyVelocity(int b, double v[3]) const;
  void BodyOmega(int b, double w[3]) const;
  // Orientation (w,x,y,z); a fast-path sphere keeps its initial one (not tracked).
  void BodyQuaternion(int b, double q[4]) const;
  void SetBodyVelocity(int b, const double v[3]);
  // Zero all translational and angular velocities (used to quench a settling bed).
  void ZeroVelocities();
  // Highest top of any sub-sphere.
  double TopZ() const;
  // Average sphere positions z (for bed height).
  double MeanZ() const;

 private:
  // Overlap of the sub-spheres of candidate pair p (periodic minimum image), m.
  double PairOverlap(std::size_t p) const;
  void Prepare();
  void Rebuild();
  void ChunkForces(int chunk);
  void IntegrateBodies(int part);
  void WorkerLoop(int id);
  void RunPhase(int phase);

  WorldConfig cfg_;
  FloorMotion floor_;
  SensorArea sensor_;
  double dt_ = 0;
  bool prepared_ = false;
  double time_ = 0;
  long steps_ = 0;
  long rebuilds_ = 0;
  double skin_ = 0;
  double last_floor_force_ = 0, last_sensor_force_ = 0;
  // Step-constant floor state (set before the force phase).
  double zf_ = 0, vf_[3] = {0, 0, 0};

  // Bodies (structure of arrays).
  std::vector<double> bx_, by_, bz_, vx_, vy_, vz_, wx_, wy_, wz_;
  std::vector<double> q0_, q1_, q2_, q3_;
  std::vector<double> mass_, inv_mass_, i0_, i1_, i2_;
  std::vector<int> first_sphere_, n_spheres_;
  std::vector<double> rot_;  // per body: RotMat(q), 9 (row-major), kept in step with q
  std::vector<unsigned char> sphere_body_;  // 1: single centred sphere, isotropic (fast path)
  // Spheres.
  std::vector<int> sb_;
  std::vector<double> sox_, soy_, soz_, sr_;
  std::vector<double> ax_, ay_, az_;     // world arm R·o
  std::vector<double> px_, py_, pz_;     // world position, x,y wrapped into the patch
  std::vector<double> rx_, ry_, rz_;     // position at the last rebuild
  std::vector<double> hfx_, hfy_, hfz_;  // tray tangential spring per sphere
  // Verlet pair list (sorted by (i, j)), with tangential springs.
  std::vector<int> pi_, pj_;
  std::vector<double> hx_, hy_, hz_;
  std::vector<double> prs_, pms_;        // per pair: R* and m*
  std::vector<int> chunk_pair_begin_;    // kChunks + 1
  std::vector<int> chunk_body_begin_;    // kChunks + 1 (for integration parts)
  // Per-chunk force/torque buffers: 6 × bodies each.
  std::vector<std::vector<double>> buf_;
  double chunk_floor_[kChunks] = {0, 0};
  double chunk_sensor_[kChunks] = {0, 0};
  double part_disp2_[kChunks] = {0, 0};
  // Cell scratch (reused).
  std::vector<int> cell_start_, cell_items_, cell_of_;
  std::vector<int> tmp_i_, tmp_j_;
  std::vector<double> tmp_hx_, tmp_hy_, tmp_hz_;

  // Thread pool (threads − 1 workers) with a spin/futex barrier.
  struct Barrier;
  std::unique_ptr<Barrier> barrier_;
  std::vector<std::thread> workers_;
  std::atomic<int> phase_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace seedsim::dem
