// dem_micro_bench: Google Benchmark micro-benchmarks of the full DEM's hot
// parts on settled beds (benchmarks, never timed tests; run by hand):
//   ./build/bench/dem_micro_bench [--benchmark_filter=REGEX]
//  - DemStep/spheres, DemStep/clumps: one World::Step (contact kernel over
//    the Verlet list, tray contacts, integration) of a settled bed on a still
//    tray, where every sphere is in contact: items/s = sphere-steps/s;
//  - DemNeighbourSearch/...: one rebuild of the Verlet list (linked cells,
//    pair list sorted by (i, j), springs carried over): items/s = spheres/s.
// Beds: single spheres of seed #1's volume, κ 1 g/cm² on a 25 mm patch (220
// spheres); 5-sphere clumps of seed #1, κ 1 g/cm² on a 20 mm patch (140
// seeds, 700 spheres); both settled once (a few seconds) before timing.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>

#include "dem/clump.h"
#include "dem/dem_world.h"
#include "dem/materials.h"
#include "dem/rng.h"

namespace {

using namespace seedsim::dem;

std::unique_ptr<World> SettledBed(int spheres_per_seed) {
  const double L = spheres_per_seed == 1 ? 0.025 : 0.020;
  const ClumpTemplate t = MakeClump(SeedType(1), spheres_per_seed);
  const int n = static_cast<int>(std::lround(10.0 * L * L / t.mass));  // κ 1 g/cm²
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = L;
  auto w = std::make_unique<World>(cfg);
  const double sx = 2.2 * (spheres_per_seed == 1 ? t.bounding_radius : SeedType(1).a);
  const double sy = 2.3 * t.max_radius();
  const int nx = static_cast<int>(L / sx), ny = static_cast<int>(L / sy);
  Rng rng(5);
  const double q[4] = {1, 0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const int layer = k / (nx * ny), c = k % (nx * ny);
    const double p[3] = {(c % nx + 0.5) * L / nx, (c / nx + 0.5) * L / ny, 1.2 * t.max_radius() + layer * sy};
    const double v[3] = {0.05 * (rng.Uniform() - 0.5), 0.05 * (rng.Uniform() - 0.5), 0};
    w->AddBody(t, p, q, v);
  }
  const double ke_ok = 0.5 * t.mass * 0.005 * 0.005 * n;
  while (w->time() < 1.0) {
    w->Run(std::lround(1e-3 / w->dt()));
    if (w->time() > 0.15 && w->KineticEnergy() < ke_ok) break;
  }
  return w;
}

World& Bed(int spheres_per_seed) {
  static std::unique_ptr<World> spheres, clumps;
  auto& w = spheres_per_seed == 1 ? spheres : clumps;
  if (!w) w = SettledBed(spheres_per_seed);
  return *w;
}

void BM_DemStep(benchmark::State& state) {
  World& w = Bed(static_cast<int>(state.range(0)));
  for (auto _ : state) w.Step();
  state.SetItemsProcessed(state.iterations() * w.sphere_count());
  state.counters["spheres"] = w.sphere_count();
}
BENCHMARK(BM_DemStep)->Arg(1)->Arg(5)->ArgNames({"spheres_per_seed"});

void BM_DemNeighbourSearch(benchmark::State& state) {
  World& w = Bed(static_cast<int>(state.range(0)));
  for (auto _ : state) w.RebuildNeighbours();
  state.SetItemsProcessed(state.iterations() * w.sphere_count());
}
BENCHMARK(BM_DemNeighbourSearch)->Arg(1)->Arg(5)->ArgNames({"spheres_per_seed"});

}  // namespace

BENCHMARK_MAIN();
