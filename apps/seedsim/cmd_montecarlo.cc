// `seedsim montecarlo SCENE.toml --samples N --seed S [--jobs J] [--shard I/K]
//  [--replay K] --out DIR [--json] [--mpi]`:
// Monte Carlo tolerance analysis (libsim/montecarlo).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#ifdef SEEDSIM_WITH_MPI
#include <mpi.h>
#endif

#include "montecarlo/results.h"
#include "pipeline/manifest.h"
#include "seedsim/output.h"
#include "montecarlo/runner.h"
#include "montecarlo/sample.h"
#include "montecarlo/store.h"
#include "montecarlo/tolerance.h"
#include "montecarlo/variants.h"
#include "pipeline/cache_limit.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/mc_progress.h"

namespace seedsim::app {
namespace {

namespace fs = std::filesystem;
namespace mc = seedsim::montecarlo;

struct McArgs {
  std::string scene_path;
  // Signed, so that "-1" is refused rather than wrapped (CheckBounds).
  long long samples = 0;
  long long seed = 1;
  long long jobs = 1;
  std::string shard = "0/1";
  long long replay = -1;
  bool replay_given = false;
  std::string out_dir;
  CacheArgs cache;  // dir "" = OUT/cache
  bool json = false;
  bool mpi = false;
};

mc::MonteCarloPlan LoadPlan(const std::string& path) {
  try {
    return mc::LoadMonteCarloPlan(path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
}

// Usage errors before anything is read or computed.
void CheckBounds(const McArgs& a) {
  if (a.samples < 1 || std::uint64_t(a.samples) > mc::kMaxSamples)
    throw UsageError("--samples must be in 1.." + std::to_string(mc::kMaxSamples) + ", got " + std::to_string(a.samples));
  if (a.jobs < 1 || a.jobs > mc::kMaxJobs)
    throw UsageError("--jobs must be in 1.." + std::to_string(mc::kMaxJobs) + ", got " + std::to_string(a.jobs));
  if (a.seed < 0) throw UsageError("--seed must be >= 0, got " + std::to_string(a.seed));
  if (a.replay_given && (a.replay < 0 || a.replay >= a.samples))
    throw UsageError("--replay K needs 0 <= K < --samples (" + std::to_string(a.samples) + "), got " + std::to_string(a.replay));
}

// Circuit tolerance targets must name instances of the bench (exit 3, file and line).
void CheckTargets(const mc::MonteCarloPlan& plan) {
  try {
    mc::CheckTargetsAgainstBench(plan);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  } catch (const std::runtime_error& e) {
    throw InputError(e.what());
  }
}

void ParseShard(const std::string& s, int* i, int* k) {
  const auto slash = s.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t a = 0, b = 0;
    *i = std::stoi(s.substr(0, slash), &a);
    *k = std::stoi(s.substr(slash + 1), &b);
    if (a != slash || b != s.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw UsageError("--shard wants I/K (0 <= I < K), got '" + s + "'");
  }
  if (*k < 1 || *i < 0 || *i >= *k) throw UsageError("--shard wants I/K with 0 <= I < K, got '" + s + "'");
}

mc::ResultInfo Info(const mc::MonteCarloPlan& plan, std::uint64_t seed, std::uint64_t samples, double wall_s) {
  return {seed, samples, mc::SamplingName(plan.sampling), wall_s};
}

}  // namespace

nlohmann::json ExportMonteCarloResults(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed,
                                       std::uint64_t samples, double wall_s);
mc::MonteCarloPlan LoadMonteCarloScene(const std::string& path) { return LoadPlan(path); }

namespace {

nlohmann::json Export(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed, std::uint64_t samples,
                      double wall_s) {
  return ExportMonteCarloResults(plan, dir, seed, samples, wall_s);
}

// --out is written in place: only a new, empty or seedsim-written folder
// (pipeline/manifest.h); else exit 3 naming the first foreign entry.
void ClaimOut(const std::string& dir, std::vector<std::string> extra = {}) {
  std::vector<std::string> names = mc::RunFolderEntries();
  names.insert(names.end(), extra.begin(), extra.end());
  try {
    pipeline::ClaimOutputFolder(dir, names, "--out");
  } catch (const pipeline::OutputRefused& e) {
    throw OutputError(e.what());
  }
}

void Replay(const mc::MonteCarloPlan& plan, const McArgs& a) {
  const std::uint64_t k = std::uint64_t(a.replay);
  ClaimOut(a.out_dir);  // the default cache is OUT/cache
  const std::uint64_t seed = std::uint64_t(a.seed), samples = std::uint64_t(a.samples);
  std::string cache = a.cache.dir.empty() ? (fs::path(a.out_dir) / "cache").string() : a.cache.dir;
  const std::vector<double> values = mc::DrawSample(plan, seed, k, samples);
  mc::SampleRecord r;
  if (const std::string why = mc::NonPhysicalDraw(plan, values); !why.empty()) {
    r.status = "failed";
    r.reason = why;
    r.values = values;
  } else {
    try {
      mc::Evaluator ev(plan, {cache});
      r = ev.Evaluate(values, seed, k);
    } catch (const std::exception& e) {
      r = mc::SampleRecord{};
      r.status = "failed";
      r.reason = std::string("simulation: ") + e.what();
      r.values = values;
    }
  }
  r.index = std::int64_t(k);
  const std::string row = mc::SamplesCsvRow(plan, r);
  std::string stored;
  bool have = false;
  const fs::path db = fs::path(a.out_dir) / "results.sqlite";
  if (fs::exists(db)) {
    try {
      mc::Store store(db.string(), mc::Store::Mode::kReadOnly);
      const auto meta = store.Meta();
      if (meta.count("seed") && (meta.at("seed") != std::to_string(a.seed) || meta.at("samples") != std::to_string(a.samples) ||
                                 meta.at("scene_hash") != plan.scene_text_hash))
        throw UsageError(a.out_dir + " holds a run with other --seed/--samples/scene; replay with the same ones");
      for (const auto& s : store.Load("mc", samples))
        if (s.index == std::int64_t(k)) {
          stored = mc::SamplesCsvRow(plan, s);
          have = true;
        }
    } catch (const mc::StoreError& e) {
      throw InputError(e.what());
    }
  }
  const bool identical = have && stored == row;
  if (a.json) {
    nlohmann::json j = {{"sample", k}, {"row", row}, {"header", mc::SamplesCsvHeader(plan)}, {"stored", have}};
    if (have) j["identical"] = identical;
    AddVersionKeys(j);
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("%s\n%s\n", mc::SamplesCsvHeader(plan).c_str(), row.c_str());  // the result: stdout
  }
  if (have)
    std::fprintf(stderr, "seedsim montecarlo: replay of sample %llu %s the stored row\n",
                 static_cast<unsigned long long>(k), identical ? "reproduces bit for bit" : "DIFFERS FROM");
  if (have && !identical) SetExitCode(kFailure);  // non-reproducible samples are our bug
}

// Design variants (scene [[variant]]): one run per variant into OUT/<name>/,
// sharing OUT/cache, then OUT/variants.md and OUT/variants.json side by side.
void RunVariants(const mc::MonteCarloPlan& plan, const McArgs& a) {
  if (a.mpi || a.shard != "0/1" || a.replay_given)
    throw UsageError("--mpi, --shard and --replay work on one bench: run a variant's own scene for them");
  std::vector<std::string> names = {"variants.md", "variants.json", "cache"};
  for (const auto& v : plan.variants) names.push_back(v.name);
  ClaimOut(a.out_dir, names);
  // Each variant's instances; a circuit target must name a part of at least one bench.
  std::vector<std::set<std::string>> instances;
  std::set<std::string> any;
  for (const auto& v : plan.variants) {
    mc::MonteCarloPlan vp = plan;
    vp.base.bench_netlist = v.bench_netlist;
    try {
      instances.push_back(mc::BenchInstances(vp));
    } catch (const std::runtime_error& e) {
      throw InputError(a.scene_path + ":" + std::to_string(v.line) + ": variant '" + v.name + "': " + e.what());
    }
    any.insert(instances.back().begin(), instances.back().end());
  }
  try {
    mc::CheckCircuitTargets(plan, any);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  std::vector<mc::VariantResult> results;
  for (std::size_t i = 0; i < plan.variants.size(); ++i) {
    const mc::Variant& v = plan.variants[i];
    mc::VariantResult r{v.name, v.bench_netlist, v.tables_label, {}, {}};
    const mc::MonteCarloPlan vp = mc::VariantPlan(plan, v, instances[i], &r.skipped);
    mc::RunOptions o;
    o.scene_path = a.scene_path;
    o.seed = std::uint64_t(a.seed);
    o.samples = std::uint64_t(a.samples);
    o.jobs = int(a.jobs);
    o.cache_dir = a.cache.dir.empty() ? (fs::path(a.out_dir) / "cache").string() : a.cache.dir;
    o.out_dir = (fs::path(a.out_dir) / v.name).string();
    ClaimOut(o.out_dir);
    const std::string label = "montecarlo " + v.name;
    McProgress bar("seedsim " + label, ::isatty(2));
    if (!Quiet()) o.progress = [&](std::uint64_t d, std::uint64_t t, std::uint64_t f) { bar.Update(d, t, f); };
    o.log = [&](const std::string& s) {
      bar.Break();
      std::fprintf(stderr, "seedsim %s: %s\n", label.c_str(), s.c_str());
    };
    std::fprintf(stderr, "seedsim %s: bench %s, %zu tolerances (%zu without a part in this bench)\n", label.c_str(),
                 v.bench_netlist.c_str(), vp.tolerances.size(), r.skipped.size());
    mc::RunSummary s;
    try {
      s = mc::RunMonteCarlo(vp, o);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    } catch (const mc::StoreError& e) {
      throw InputError(e.what());
    }
    r.summary = Export(vp, o.out_dir, o.seed, o.samples, s.wall_s);
    results.push_back(std::move(r));
  }
  const nlohmann::json j = mc::WriteVariantComparison(results, a.out_dir);
  std::fprintf(stderr, "seedsim montecarlo: variants compared in %s\n", (fs::path(a.out_dir) / "variants.md").c_str());
  if (a.json) std::printf("%s\n", j.dump().c_str());
}

void RunMc(const McArgs& a) {
  CheckBounds(a);
  const mc::MonteCarloPlan plan = LoadPlan(a.scene_path);
  if (!plan.variants.empty()) return RunVariants(plan, a);
  CheckTargets(plan);
  if (a.replay_given) return Replay(plan, a);
  mc::RunOptions o;
  o.scene_path = a.scene_path;
  o.seed = std::uint64_t(a.seed);
  o.samples = std::uint64_t(a.samples);
  o.jobs = int(a.jobs);
  o.cache_dir = a.cache.dir;
  ParseShard(a.shard, &o.shard_index, &o.shard_count);
  int rank = 0, size = 1;
  if (a.mpi) {
#ifdef SEEDSIM_WITH_MPI
    if (a.shard != "0/1") throw UsageError("--mpi and --shard do not combine (each rank is a shard)");
    MPI_Init(nullptr, nullptr);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    o.shard_index = rank;
    o.shard_count = size;
    std::vector<std::string> ranks;
    for (int r = 0; r < size; ++r) ranks.push_back("rank-" + std::to_string(r) + "-of-" + std::to_string(size));
    ClaimOut(a.out_dir, ranks);
    o.out_dir = (fs::path(a.out_dir) / ranks[std::size_t(rank)]).string();
    ClaimOut(o.out_dir);
    if (o.cache_dir.empty()) o.cache_dir = (fs::path(a.out_dir) / "cache").string();
#else
    throw UsageError("--mpi: this seedsim was built without MPI (cmake -DSEEDSIM_MPI=ON with libopenmpi-dev)");
#endif
  } else {
    ClaimOut(a.out_dir);
    o.out_dir = a.out_dir;
  }
  const std::string label = a.mpi ? "montecarlo rank " + std::to_string(rank) : "montecarlo";
  McProgress bar("seedsim " + label, ::isatty(2) && !a.mpi);
  if (!Quiet()) o.progress = [&](std::uint64_t d, std::uint64_t t, std::uint64_t f) { bar.Update(d, t, f); };
  o.log = [&](const std::string& s) {
    bar.Break();
    std::fprintf(stderr, "seedsim %s: %s\n", label.c_str(), s.c_str());
  };
  std::fprintf(stderr, "seedsim %s: %s, %s (shard %d/%d), seed %llu, %s, %s per sample\n", label.c_str(),
               a.scene_path.c_str(), Plural(a.samples, "sample").c_str(), o.shard_index, o.shard_count,
               static_cast<unsigned long long>(a.seed), Plural(std::size_t(o.jobs), "worker").c_str(),
               Plural(plan.points.size(), "reading").c_str());
  mc::RunSummary s;
  try {
    s = mc::RunMonteCarlo(plan, o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  } catch (const mc::StoreError& e) {
    throw InputError(e.what());
  }
  std::fprintf(stderr, "seedsim %s: %llu computed (%llu failed), %llu already stored, %.1f s, %.3f samples/s\n", label.c_str(),
               static_cast<unsigned long long>(s.computed), static_cast<unsigned long long>(s.failed),
               static_cast<unsigned long long>(s.already_done), s.wall_s, s.wall_s > 0 ? double(s.computed) / s.wall_s : 0.0);
  std::string result_dir = o.out_dir;
#ifdef SEEDSIM_WITH_MPI
  if (a.mpi) {
    MPI_Barrier(MPI_COMM_WORLD);
    double wall = s.wall_s, max_wall = 0;
    MPI_Reduce(&wall, &max_wall, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
    unsigned long long mine[3] = {s.computed, s.failed, s.already_done}, all[3] = {0, 0, 0};
    MPI_Reduce(mine, all, 3, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    if (rank == 0) {
      std::vector<std::string> dirs;
      for (int r = 0; r < size; ++r)
        dirs.push_back((fs::path(a.out_dir) / ("rank-" + std::to_string(r) + "-of-" + std::to_string(size))).string());
      mc::MergeRuns(plan, a.scene_path, dirs, a.out_dir);
      s.wall_s = max_wall;
      s.computed = all[0];
      s.failed = all[1];
      s.already_done = all[2];
    }
    MPI_Finalize();
    if (rank != 0) return;
    result_dir = a.out_dir;
  }
#endif
  {
    // The cache size cap, as for every other command, once every rank is done: --cache-max-mb, else
    // the default; 0 = none. The scene's cache.max_mb only evicts what each reading's run wrote
    // (Pipeline::Run), never the whole folder.
    const std::string used = o.cache_dir.empty() ? (fs::path(o.out_dir) / "cache").string() : o.cache_dir;
    const double max_mb = a.cache.MaxMb().value_or(pipeline::kDefaultCacheMaxMb);
    if (max_mb > 0 && fs::exists(used)) pipeline::EnforceCacheLimit(used, pipeline::MbToBytes(max_mb));
    if (fs::exists(used)) pipeline::RecordCapInForce(used, {max_mb, a.cache.MaxMb() ? "--cache-max-mb" : "default"});
  }
  const nlohmann::json j = Export(plan, result_dir, o.seed, o.samples, s.wall_s);
  std::fprintf(stderr, "seedsim %s: report %s\n", label.c_str(), (fs::path(result_dir) / "report.md").c_str());
  if (a.json) {
    nlohmann::json out = j;
    out["computed"] = s.computed;
    out["already_stored"] = s.already_done;
    out["wall_s"] = s.wall_s;
    out["samples_per_s"] = s.wall_s > 0 ? double(s.computed) / s.wall_s : 0.0;
    out["jobs"] = o.jobs;
    out["ranks"] = size;
    std::printf("%s\n", out.dump().c_str());
  }
}

}  // namespace

nlohmann::json ExportMonteCarloResults(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed,
                                       std::uint64_t samples, double wall_s) {
  mc::Store store((fs::path(dir) / "results.sqlite").string(), mc::Store::Mode::kReadOnly);
  return mc::WriteResults(plan, Info(plan, seed, samples, wall_s), store.Load("mc", samples),
                          store.Load("gum", std::uint64_t(mc::GumTaskCount(plan))), dir);
}

void AddMonteCarloCommand(CLI::App& app) {
  auto a = std::make_shared<McArgs>();
  CLI::App* c = app.add_subcommand("montecarlo", "Monte Carlo tolerance analysis: yield, contribution ranking, GUM budget");
  c->add_option("scene", a->scene_path, "Monte Carlo scene (TOML with [montecarlo] and [[tolerance]])")->required();
  c->add_option("--samples", a->samples, "number of samples (instruments), 1.." + std::to_string(mc::kMaxSamples))->required();
  c->add_option("--seed", a->seed, "master seed >= 0: every draw derives from (seed, sample, parameter)")->required();
  a->jobs = std::min<long long>(mc::kMaxJobs, std::max(1u, std::thread::hardware_concurrency()));
  c->add_option("--jobs", a->jobs, "worker processes, 1.." + std::to_string(mc::kMaxJobs) + " (default: all cores)");
  c->add_option("--shard", a->shard, "I/K: only samples with index mod K == I (0-based), for job arrays");
  CLI::Option* replay = c->add_option("--replay", a->replay, "recompute sample K alone (0 <= K < samples) and compare it with the stored row");
  c->add_option("--out", a->out_dir, "output directory (results.sqlite, samples.csv, summary.json, report.md)")->required();
  AddCacheOptions(c, a->cache, false, "OUT/cache");
  c->add_flag("--json", a->json, "print summary.json on standard output");
  c->add_flag("--mpi", a->mpi, "run under mpirun: each rank is a worker (shard rank/size), rank 0 merges");
  c->callback([a, replay] {
    a->replay_given = replay->count() > 0;
    RunMc(*a);
  });
}

}  // namespace seedsim::app
