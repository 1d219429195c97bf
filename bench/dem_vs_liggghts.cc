// dem_vs_liggghts — the same sphere bed in seedsim's DEM and (when the
// `liggghts` executable is on PATH) in LIGGGHTS, side by side, 1 and 2 cores.
//
// Bed: 880 single spheres of seed #1's volume (r = 1.847 mm, ρ 1080 kg/m³),
// κ = 1 g/cm² on a 50.1 mm periodic patch, Hertz–Mindlin with Table 1's
// constants (seed–seed e 0.42 μ 0.48, seed–tray e 0.48 μ 0.32), the tray a
// plane moving z = A sin(2π f t), f = 11 Hz, A = 4 mm (Γ 1.95), dt =
// 0.2 T_Rayleigh in both codes (equal dt, so per-step costs compare).
// The bed is inserted on a jittered lattice and settled once in seedsim; the
// settled positions and velocities start every timed run of both codes (the
// tangential springs start at zero in both).
//
// Timed: the vibrated run only. Rows, each the median of --repeats runs
// interleaved (seedsim, LIGGGHTS, seedsim, ...) so a load change on this
// shared machine hits both alike:
//   seedsim 1 core           World, threads = 1
//   seedsim 2 cores in-step  World, threads = 2
//   seedsim 2 records        two independent Worlds on two std::threads (aggregate)
//   liggghts 1 core          liggghts -in ...
//   liggghts 2 cores         mpirun -np 2 liggghts (processors 2 1 1)
// Printed per row: particle-steps per wall second, simulated seconds per
// wall second, mean tray force / bed weight (a physics cross-check), and the
// ratios seedsim/LIGGGHTS from the runs of the same repeat (median).
//
// Usage: dem_vs_liggghts [--cycles N] [--repeats R] [--no-liggghts] [--quick]
//   --quick: 1 cycle, 1 repeat, no LIGGGHTS (CI-sized).
// Writes only into a private temporary folder (removed at the end).
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dem/clump.h"
#include "dem/dem_world.h"
#include "dem/materials.h"
#include "dem/rng.h"

using namespace seedsim::dem;

namespace {

constexpr double kFreq = 11.0, kAmp = 0.004, kPatch = 0.0501;
constexpr int kSeeds = 880;

struct Bed {
  ClumpTemplate t;
  std::vector<double> x, y, z, vx, vy, vz;
  double dt = 0;
};

struct Result {
  double psteps_per_s = 0, sim_per_wall = 0, mean_over_w = 0;
};

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

Bed SettleBed() {
  Bed bed;
  bed.t = MakeClump(SeedType(1), 1);
  const double r = bed.t.r[0];
  const int per = static_cast<int>(kPatch / (2.3 * r));
  const double a = kPatch / per;
  Rng rng(7);
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = kPatch;
  World w(cfg);
  const double q[4] = {1, 0, 0, 0};
  for (int k = 0; k < kSeeds; ++k) {
    const int layer = k / (per * per), cell = k % (per * per);
    const double p[3] = {(cell % per + 0.5) * a + 0.1 * r * (rng.Uniform() - 0.5),
                         (cell / per + 0.5) * a + 0.1 * r * (rng.Uniform() - 0.5), 1.2 * r + layer * a};
    const double v[3] = {0.05 * (rng.Uniform() - 0.5), 0.05 * (rng.Uniform() - 0.5), 0};
    w.AddBody(bed.t, p, q, v);
  }
  bed.dt = w.dt();
  const long check = std::lround(1e-3 / bed.dt);
  const double ke_ok = 0.5 * bed.t.mass * 0.005 * 0.005 * kSeeds;
  while (w.time() < 1.5) {
    w.Run(check);
    if (w.time() > 0.15 && w.KineticEnergy() < ke_ok) break;
  }
  for (int b = 0; b < kSeeds; ++b) {
    double p[3], v[3];
    w.BodyPosition(b, p);
    w.BodyVelocity(b, v);
    bed.x.push_back(p[0]);
    bed.y.push_back(p[1]);
    bed.z.push_back(p[2]);
    bed.vx.push_back(v[0]);
    bed.vy.push_back(v[1]);
    bed.vz.push_back(v[2]);
  }
  std::printf("bed: %d spheres, r %.3f mm, patch %.1f mm, dt %.3f us, settled in %.3f s simulated\n", kSeeds, r * 1e3,
              kPatch * 1e3, bed.dt * 1e6, w.time());
  return bed;
}

// One vibrated run in seedsim; returns speed and mean force / weight.
Result RunSeedsim(const Bed& bed, int cycles, int threads) {
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = kPatch;
  cfg.threads = threads;
  cfg.dt = bed.dt;
  World w(cfg);
  const double q[4] = {1, 0, 0, 0};
  for (int b = 0; b < kSeeds; ++b) {
    const double p[3] = {bed.x[b], bed.y[b], bed.z[b]}, v[3] = {bed.vx[b], bed.vy[b], bed.vz[b]};
    w.AddBody(bed.t, p, q, v);
  }
  FloorMotion fm;
  fm.amplitude = kAmp;
  fm.freq = kFreq;
  w.SetFloorMotion(fm);
  const long steps = std::lround(cycles / kFreq / bed.dt);
  w.dt();
  const double t0 = Now();
  double impulse = 0;
  for (long k = 0; k < steps; ++k) {
    w.Step();
    impulse += w.last_floor_force();
  }
  const double wall = Now() - t0;
  Result r;
  r.psteps_per_s = static_cast<double>(steps) * kSeeds / wall;
  r.sim_per_wall = steps * bed.dt / wall;
  r.mean_over_w = impulse / steps / (kSeeds * bed.t.mass * kGravity);
  return r;
}

// Two independent records at once (one thread each): aggregate throughput.
Result RunSeedsimPair(const Bed& bed, int cycles) {
  Result a, b;
  const double t0 = Now();
  std::thread th([&] { b = RunSeedsim(bed, cycles, 1); });
  a = RunSeedsim(bed, cycles, 1);
  th.join();
  const double wall = Now() - t0;
  const long steps = std::lround(cycles / kFreq / bed.dt);
  Result r;
  r.psteps_per_s = 2.0 * steps * kSeeds / wall;
  r.sim_per_wall = 2.0 * steps * bed.dt / wall;
  r.mean_over_w = 0.5 * (a.mean_over_w + b.mean_over_w);
  return r;
}

bool HaveLiggghts() { return std::system("command -v liggghts > /dev/null 2>&1") == 0; }

// Writes the data file, mesh and input script of the same bed into dir.
void WriteLiggghtsCase(const Bed& bed, const std::filesystem::path& dir, int cycles, int procs) {
  const double r = bed.t.r[0];
  {
    std::ofstream f(dir / "bed.data");
    f.precision(17);
    f << "seedsim sphere bed\n\n" << kSeeds << " atoms\n2 atom types\n\n";
    f << "0 " << kPatch << " xlo xhi\n0 " << kPatch << " ylo yhi\n-0.01 0.2 zlo zhi\n\nAtoms\n\n";
    // atom_style granular: id type diameter density x y z
    for (int b = 0; b < kSeeds; ++b)
      f << b + 1 << " 1 " << 2 * r << " " << bed.t.mass / (4.0 / 3.0 * kPi * r * r * r) << " " << bed.x[b] << " "
        << bed.y[b] << " " << bed.z[b] << "\n";
    f << "\nVelocities\n\n";
    for (int b = 0; b < kSeeds; ++b)
      f << b + 1 << " " << bed.vx[b] << " " << bed.vy[b] << " " << bed.vz[b] << " 0 0 0\n";
  }
  {
    std::ofstream f(dir / "tray.stl");
    f.precision(17);
    const double L = kPatch;
    f << "solid tray\n";
    const double tri[2][3][2] = {{{0, 0}, {L, 0}, {L, L}}, {{0, 0}, {L, L}, {0, L}}};
    for (const auto& t : tri) {
      f << " facet normal 0 0 1\n  outer loop\n";
      for (const auto& v : t) f << "   vertex " << v[0] << " " << v[1] << " 0\n";
      f << "  endloop\n endfacet\n";
    }
    f << "endsolid tray\n";
  }
  const long steps = std::lround(cycles / kFreq / bed.dt);
  const double skin = 0.2 * r;  // seedsim's default skin
  std::ofstream f(dir / "in.bed");
  f.precision(17);
  f << "atom_style granular\natom_modify map array sort 1000 0.0\nboundary p p f\nnewton off\n"
    << "communicate single vel yes\nunits si\nprocessors " << procs << " 1 1\n"
    << "hard_particles yes\nread_data bed.data\n"
    << "neighbor " << skin << " bin\nneigh_modify delay 0\n"
    << "fix m1 all property/global youngsModulus peratomtype 375e6 72e9\n"
    << "fix m2 all property/global poissonsRatio peratomtype 0.25 0.33\n"
    << "fix m3 all property/global coefficientRestitution peratomtypepair 2 0.42 0.48 0.48 0.48\n"
    << "fix m4 all property/global coefficientFriction peratomtypepair 2 0.48 0.32 0.32 0.32\n"
    << "pair_style gran model hertz tangential history\npair_coeff * *\n"
    << "timestep " << bed.dt << "\n"
    << "fix grav all gravity " << kGravity << " vector 0 0 -1\n"
    << "fix tray all mesh/surface/stress file tray.stl type 2\n"
    << "fix wall all wall/gran model hertz tangential history mesh n_meshes 1 meshes tray\n"
    << "fix shake all move/mesh mesh tray wiggle amplitude 0 0 " << kAmp << " period " << 1 / kFreq << "\n"
    << "fix integr all nve/sphere\n"
    << "fix fz all ave/time 1 " << steps << " " << steps << " f_tray[3] file fz.txt\n"
    << "thermo " << steps << "\nthermo_modify lost ignore norm no\n"
    << "run " << steps << "\n";
}

Result RunLiggghts(const Bed& bed, int cycles, int procs) {
  char tmpl[] = "/tmp/dem_vs_liggghts_XXXXXX";
  if (!mkdtemp(tmpl)) throw std::runtime_error("mkdtemp failed");
  const std::filesystem::path dir(tmpl);
  WriteLiggghtsCase(bed, dir, cycles, procs);
  std::string cmd = "cd '" + dir.string() + "' && ";
  if (procs > 1)
    cmd += "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe --bind-to none --mca mpi_yield_when_idle 1 -np " +
           std::to_string(procs) + " ";
  cmd += "liggghts -echo none -screen screen.txt -log log.txt -in in.bed > out.txt 2>&1";
  const int rc = std::system(cmd.c_str());
  Result r;
  std::ifstream log(dir / "log.txt");
  std::string line;
  double loop = 0;
  long nsteps = 0, natoms = 0;
  while (std::getline(log, line)) {
    // "Loop time of T on P procs for N steps with M atoms"
    if (line.rfind("Loop time of", 0) == 0) std::sscanf(line.c_str(), "Loop time of %lf on %*d procs for %ld steps with %ld atoms", &loop, &nsteps, &natoms);
  }
  std::ifstream fz(dir / "fz.txt");
  double fz_mean = 0;
  while (std::getline(fz, line)) {
    if (line.empty() || line[0] == '#') continue;
    long s = 0;
    double v = 0;
    if (std::sscanf(line.c_str(), "%ld %lf", &s, &v) == 2) fz_mean = v;
  }
  if (rc != 0 || loop <= 0) {
    std::stringstream ss;
    for (const char* name : {"out.txt", "screen.txt"}) {
      std::ifstream o(dir / name);
      ss << o.rdbuf();
    }
    std::string text = ss.str();
    if (text.size() > 3000) text = text.substr(text.size() - 3000);
    if (!std::getenv("DEM_VS_LIGGGHTS_KEEP")) std::filesystem::remove_all(dir);
    throw std::runtime_error("liggghts failed (rc " + std::to_string(rc) + "): " + text);
  }
  std::filesystem::remove_all(dir);
  r.psteps_per_s = static_cast<double>(nsteps) * natoms / loop;
  r.sim_per_wall = nsteps * bed.dt / loop;
  // The mesh's force is that of the particles on the tray (+z up on the mesh: pushed down is negative).
  r.mean_over_w = std::fabs(fz_mean) / (kSeeds * bed.t.mass * kGravity);
  return r;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  int cycles = 2, repeats = 3;
  bool liggghts = true;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--cycles") && i + 1 < argc) cycles = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-liggghts")) liggghts = false;
    else if (!std::strcmp(argv[i], "--quick")) {
      cycles = 1;
      repeats = 1;
      liggghts = false;
    } else {
      std::fprintf(stderr, "usage: dem_vs_liggghts [--cycles N] [--repeats R] [--no-liggghts] [--quick]\n");
      return 2;
    }
  }
  if (cycles < 1 || repeats < 1) {
    std::fprintf(stderr, "dem_vs_liggghts: --cycles and --repeats must be >= 1\n");
    return 2;
  }
  if (liggghts && !HaveLiggghts()) {
    std::printf("liggghts not on PATH: seedsim rows only\n");
    liggghts = false;
  }
  const Bed bed = SettleBed();
  std::printf("vibrated: %d cycles at %.0f Hz / %.0f mm, %d repeats interleaved\n", cycles, kFreq, kAmp * 1e3, repeats);
  std::fflush(stdout);
  const std::vector<std::string> rows = liggghts
      ? std::vector<std::string>{"seedsim 1 core", "liggghts 1 core", "seedsim 2 cores in-step", "seedsim 2 records",
                                 "liggghts 2 cores"}
      : std::vector<std::string>{"seedsim 1 core", "seedsim 2 cores in-step", "seedsim 2 records"};
  std::map<std::string, std::vector<Result>> res;
  std::map<std::string, std::vector<double>> ratio;
  for (int rep = 0; rep < repeats; ++rep) {
    for (const auto& row : rows) {
      Result r;
      if (row == "seedsim 1 core") r = RunSeedsim(bed, cycles, 1);
      else if (row == "seedsim 2 cores in-step") r = RunSeedsim(bed, cycles, 2);
      else if (row == "seedsim 2 records") r = RunSeedsimPair(bed, cycles);
      else if (row == "liggghts 1 core") r = RunLiggghts(bed, cycles, 1);
      else r = RunLiggghts(bed, cycles, 2);
      res[row].push_back(r);
      std::fprintf(stderr, "  repeat %d %-24s %.3f M particle-steps/s\n", rep + 1, row.c_str(), r.psteps_per_s / 1e6);
    }
    const auto& s1 = res["seedsim 1 core"].back();
    ratio["seedsim 2 cores in-step / seedsim 1 core"].push_back(res["seedsim 2 cores in-step"].back().psteps_per_s / s1.psteps_per_s);
    ratio["seedsim 2 records / seedsim 1 core"].push_back(res["seedsim 2 records"].back().psteps_per_s / s1.psteps_per_s);
    if (liggghts) {
      const auto& l1 = res["liggghts 1 core"].back();
      const auto& l2 = res["liggghts 2 cores"].back();
      const double best2 = std::max(res["seedsim 2 cores in-step"].back().psteps_per_s, res["seedsim 2 records"].back().psteps_per_s);
      ratio["seedsim 1 core / liggghts 1 core"].push_back(s1.psteps_per_s / l1.psteps_per_s);
      ratio["seedsim best 2-core / liggghts 1 core"].push_back(best2 / l1.psteps_per_s);
      ratio["seedsim best 2-core / liggghts 2 cores"].push_back(best2 / l2.psteps_per_s);
      ratio["liggghts 2 cores / liggghts 1 core"].push_back(l2.psteps_per_s / l1.psteps_per_s);
    }
  }
  std::printf("%-26s %18s %14s %10s\n", "row (median)", "M particle-steps/s", "sim_s/wall_s", "mean/W");
  for (const auto& row : rows) {
    std::vector<double> a, b, c;
    for (const auto& r : res[row]) {
      a.push_back(r.psteps_per_s);
      b.push_back(r.sim_per_wall);
      c.push_back(r.mean_over_w);
    }
    std::printf("%-26s %18.3f %14.5f %10.4f\n", row.c_str(), Median(a) / 1e6, Median(b), Median(c));
  }
  std::printf("ratios (median over repeats of same-repeat ratios):\n");
  for (const auto& [k, v] : ratio) std::printf("  %-44s %.3f\n", k.c_str(), Median(v));
  return 0;
}
