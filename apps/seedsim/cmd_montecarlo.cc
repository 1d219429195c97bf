// `seedsim montecarlo SCENE.toml --samples N --seed S [--jobs J] [--shard I/K]
//  [--replay K] [--ci-width W [--ci-block B]] --out DIR [--json] [--mpi]
//  [--method direct|surrogate [--surrogate-draws M] [--surrogate-checks K]]`:
// Monte Carlo tolerance analysis (libsim/montecarlo).
#include <unistd.h>

#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <memory>
#include <optional>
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
#include "montecarlo/surrogate_method.h"
#include "montecarlo/tolerance.h"
#include "montecarlo/worst_case.h"
#include "montecarlo/variants.h"
#include "pipeline/cache_limit.h"
#include "progress/progress.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/fault_injection.h"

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
  double ci_width = 0;   // --ci-width, percentage points (0: off)
  long long ci_block = 25;
  std::string method = "direct";  // or "surrogate" (montecarlo/surrogate_method.h)
  long long surrogate_draws = 1'000'000;
  long long surrogate_checks = 10;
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
  if (a.ci_width != 0 && !(a.ci_width > 0 && a.ci_width <= 100))
    throw UsageError("--ci-width must be in (0, 100] percentage points, got " + std::to_string(a.ci_width));
  if (a.ci_block < 1 || std::uint64_t(a.ci_block) > mc::kMaxSamples)
    throw UsageError("--ci-block must be in 1.." + std::to_string(mc::kMaxSamples) + ", got " + std::to_string(a.ci_block));
  if (a.ci_width > 0 && (a.mpi || a.shard != "0/1"))
    throw UsageError("--ci-width does not combine with --shard or --mpi (the stop needs every sample)");
  if (a.replay_given && (a.replay < 0 || a.replay >= a.samples))
    throw UsageError("--replay K needs 0 <= K < --samples (" + std::to_string(a.samples) + "), got " + std::to_string(a.replay));
  if (a.method != "direct" && a.method != "surrogate")
    throw UsageError("--method must be direct or surrogate, got '" + a.method + "'");
  if (a.surrogate_draws < (long long)(mc::kMinSurrogateDraws) || a.surrogate_draws > (long long)(mc::kMaxSurrogateDraws))
    throw UsageError("--surrogate-draws must be in " + std::to_string(mc::kMinSurrogateDraws) + ".." +
                     std::to_string(mc::kMaxSurrogateDraws) + ", got " + std::to_string(a.surrogate_draws));
  if (a.surrogate_checks < 0 || a.surrogate_checks > mc::kMaxSurrogateChecks)
    throw UsageError("--surrogate-checks must be in 0.." + std::to_string(mc::kMaxSurrogateChecks) + ", got " +
                     std::to_string(a.surrogate_checks));
  if (a.method == "surrogate" && (a.mpi || a.shard != "0/1"))
    throw UsageError("--method surrogate runs in one process: it does not combine with --shard or --mpi");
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
nlohmann::json ExportMonteCarloResults(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed,
                                       std::uint64_t samples, double wall_s, int jobs, const std::string& cache_dir);
mc::MonteCarloPlan LoadMonteCarloScene(const std::string& path) { return LoadPlan(path); }

namespace {

nlohmann::json Export(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed, std::uint64_t samples,
                      double wall_s, int jobs, const std::string& cache_dir) {
  return ExportMonteCarloResults(plan, dir, seed, samples, wall_s, jobs, cache_dir);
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

// Progress through libsim/progress (a bar on a terminal, plain lines in logs
// and under MPI), from the runner's first report: the tasks found in the store
// (a resumed run) and the total, before any reading. Outlives the run it is
// attached to.
class McProgress {
 public:
  McProgress(std::string label, bool mpi) : label_(std::move(label)) {
    progress::TextRenderer::Options ro;
    if (mpi) ro.terminal = 0;
    renderer_ = std::make_shared<progress::TextRenderer>(ro);
  }
  void Attach(mc::RunOptions& o) {
    if (!Quiet())
      o.progress = [this](std::uint64_t d, std::uint64_t t, std::uint64_t f) {
        const std::string note = f ? std::to_string(f) + " failed" : "";
        if (rep_) return rep_->Set(double(d), note);
        progress::Reporter::Options po;
        po.done_before = double(d);
        rep_.emplace(progress::TextRenderer::AsCallback(renderer_), label_, double(t), "instruments", po);
      };
    o.log = [this](const std::string& s) { renderer_->Message("seedsim " + label_ + ": " + s); };
  }
  void Finish() {
    if (rep_) rep_->Finish();
  }

 private:
  std::string label_;
  std::shared_ptr<progress::TextRenderer> renderer_;
  std::optional<progress::Reporter> rep_;
};

// --method surrogate, after the design (the direct samples) is stored: fit and
// draw on the surrogates, read the check draws as real instruments (resumable
// like the samples: store kind "check"), then write the results with the
// surrogate section. Adds the checks' run to *s.
nlohmann::json SurrogateMethod(const mc::MonteCarloPlan& plan, const McArgs& a, mc::RunOptions o, mc::RunSummary* s) {
  const fs::path db = fs::path(o.out_dir) / "results.sqlite";
  std::vector<mc::SampleRecord> design;
  try {
    mc::Store store(db.string(), mc::Store::Mode::kReadOnly);
    design = store.Load("mc", o.samples);
  } catch (const mc::StoreError& e) {
    throw InputError(e.what());
  }
  mc::SurrogateMethodOptions so;
  so.draws = std::uint64_t(a.surrogate_draws);
  so.checks = int(a.surrogate_checks);
  so.threads = int(std::min<unsigned>(unsigned(o.jobs), std::max(1u, std::thread::hardware_concurrency())));
  const mc::SurrogateStudy study = mc::BuildSurrogateStudy(plan, o.seed, design, so);
  if (!study.available) std::fprintf(stderr, "seedsim montecarlo: no surrogate: %s\n", study.why.c_str());
  else
    std::fprintf(stderr, "seedsim montecarlo: surrogate: %llu draws in %.2f s; reading %zu check draws\n",
                 static_cast<unsigned long long>(study.options.draws), study.draw_wall_s, study.check_draws.size());
  if (!study.check_draws.empty()) {
    o.check_draws = study.check_draws;
    mc::RunSummary c;
    try {
      c = mc::RunMonteCarlo(plan, o);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    } catch (const mc::StoreError& e) {
      throw InputError(e.what());
    }
    s->computed += c.computed;
    s->failed += c.failed;
    s->wall_s += c.wall_s;
  }
  mc::Store store(db.string(), mc::Store::Mode::kReadOnly);
  std::vector<mc::SampleRecord> checks;
  try {
    // Only this study's check draws; each must be the record of its draw (the store is input too).
    mc::RecordShape shape;
    shape.values = plan.tolerances.size();
    shape.points = plan.points.size();
    shape.validation = mc::ValidationPointIndices(plan).size();
    shape.max_index = std::int64_t(study.options.draws);
    const std::set<std::uint64_t> wanted(study.check_draws.begin(), study.check_draws.end());
    for (mc::SampleRecord& r : store.Load("check", std::uint64_t(mc::kMaxSurrogateChecks) * 1000)) {
      if (r.index < 0 || !wanted.count(std::uint64_t(r.index))) continue;
      const std::vector<double> expected = mc::SurrogateDrawValues(plan, o.seed, std::uint64_t(r.index));
      if (const std::string why = mc::RecordProblem(shape, r, &expected); !why.empty())
        throw mc::StoreError(db.string() + ": check " + std::to_string(r.index) + ": " + why);
      checks.push_back(std::move(r));
    }
  } catch (const mc::StoreError& e) {
    throw InputError(e.what());
  }
  mc::ResultInfo info = Info(plan, o.seed, o.samples, s->computed ? s->wall_s : 0.0);
  const std::string corner_cache = o.cache_dir.empty() ? (fs::path(o.out_dir) / "cache").string() : o.cache_dir;
  info.simulate = mc::SimulateInForkedWorkers(plan, o.seed, corner_cache, int(o.jobs));  // worst_case.h
  info.surrogate = &study;
  info.surrogate_checks = &checks;
  return mc::WriteResults(plan, info, store.Load("mc", o.samples), store.Load("gum", std::uint64_t(mc::GumTaskCount(plan))),
                          o.out_dir);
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
    McProgress progress_hooks(label, false);
    progress_hooks.Attach(o);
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
    progress_hooks.Finish();
    r.summary = Export(vp, o.out_dir, o.seed, o.samples, s.computed ? s.wall_s : 0.0, int(o.jobs), o.cache_dir);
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
  o.ci_width_pct = a.ci_width;
  o.ci_block = std::uint64_t(a.ci_block);
  o.before_sample = FaultInjectionFromEnvironment();  // test-only (README)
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
  std::fprintf(stderr, "seedsim %s: %s, %s (shard %d/%d), seed %llu, %s, %s per sample\n", label.c_str(),
               a.scene_path.c_str(), Plural(a.samples, "sample").c_str(), o.shard_index, o.shard_count,
               static_cast<unsigned long long>(a.seed), Plural(std::size_t(o.jobs), "worker").c_str(),
               Plural(plan.points.size(), "reading").c_str());
  McProgress progress_hooks(label, a.mpi);
  progress_hooks.Attach(o);
  mc::RunSummary s;
  try {
    s = mc::RunMonteCarlo(plan, o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  } catch (const mc::StoreError& e) {
    throw InputError(e.what());
  }
  progress_hooks.Finish();
  std::fprintf(stderr, "seedsim %s: %llu computed (%llu failed), %llu already stored, %.1f s, %.3f samples/s\n", label.c_str(),
               static_cast<unsigned long long>(s.computed), static_cast<unsigned long long>(s.failed),
               static_cast<unsigned long long>(s.already_done), s.wall_s, s.wall_s > 0 ? double(s.computed) / s.wall_s : 0.0);
  if (a.ci_width > 0)
    std::fprintf(stderr, "seedsim %s: %llu samples stored; --ci-width %g %s\n", label.c_str(),
                 static_cast<unsigned long long>(s.samples_stored), a.ci_width,
                 s.ci_width_reached ? "reached (every mode's 95 % interval is that narrow)"
                                    : "not reached within --samples (the maximum)");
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
  // The wall time is this run's: a run that computed nothing (a re-export) reports none.
  const std::string corner_cache = o.cache_dir.empty() ? (fs::path(result_dir) / "cache").string() : o.cache_dir;
  const nlohmann::json j = a.method == "surrogate"
                               ? SurrogateMethod(plan, a, o, &s)
                               : Export(plan, result_dir, o.seed, o.samples, s.computed ? s.wall_s : 0.0, int(o.jobs),
                                        corner_cache);
  std::fprintf(stderr, "seedsim %s: report %s\n", label.c_str(), (fs::path(result_dir) / "report.md").c_str());
  if (a.json) {
    nlohmann::json out = j;
    out["computed"] = s.computed;
    out["already_stored"] = s.already_done;
    out["wall_s"] = s.wall_s;
    out["samples_per_s"] = s.wall_s > 0 ? double(s.computed) / s.wall_s : 0.0;
    out["jobs"] = o.jobs;
    out["ranks"] = size;
    if (a.ci_width > 0) out["ci_width_reached"] = s.ci_width_reached;
    std::printf("%s\n", out.dump().c_str());
  }
}

}  // namespace

nlohmann::json ExportMonteCarloResults(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed,
                                       std::uint64_t samples, double wall_s, int jobs, const std::string& cache_dir) {
  mc::Store store((fs::path(dir) / "results.sqlite").string(), mc::Store::Mode::kReadOnly);
  mc::ResultInfo info = Info(plan, seed, samples, wall_s);
  // The worst-case corners are simulated with real readings in child processes (worst_case.h).
  info.simulate = mc::SimulateInForkedWorkers(plan, seed, cache_dir, jobs);
  return mc::WriteResults(plan, info, store.Load("mc", samples), store.Load("gum", std::uint64_t(mc::GumTaskCount(plan))), dir);
}

nlohmann::json ExportMonteCarloResults(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed,
                                       std::uint64_t samples, double wall_s) {
  const int jobs = int(std::min<unsigned>(mc::kMaxJobs, std::max(1u, std::thread::hardware_concurrency())));
  return ExportMonteCarloResults(plan, dir, seed, samples, wall_s, jobs, (fs::path(dir) / "cache").string());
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
  c->add_option("--ci-width", a->ci_width,
                 "stop when the yield's 95 % interval is at most W percentage points wide in every mode "
                 "(judged after each block of --ci-block samples; --samples is then the maximum)");
  c->add_option("--ci-block", a->ci_block, "samples per block for --ci-width (default 25)");
  c->add_flag("--mpi", a->mpi, "run under mpirun: each rank is a worker (shard rank/size), rank 0 merges");
  c->add_option("--method", a->method,
                "direct (default: every instrument simulated) or surrogate (the --samples direct samples are the design of "
                "response surfaces, verified on held-out samples and on simulated check draws, then drawn on)");
  CLI::Option* draws = c->add_option("--surrogate-draws", a->surrogate_draws,
                "--method surrogate: instruments drawn on the surrogates, " + std::to_string(mc::kMinSurrogateDraws) + ".." +
                    std::to_string(mc::kMaxSurrogateDraws) + " (default 1000000)");
  CLI::Option* checks = c->add_option("--surrogate-checks", a->surrogate_checks,
                "--method surrogate: draws predicted to fail or marginal that are simulated, 0.." +
                    std::to_string(mc::kMaxSurrogateChecks) + " (default 10)");
  c->callback([a, replay, draws, checks] {
    a->replay_given = replay->count() > 0;
    if (a->method != "surrogate" && (draws->count() > 0 || checks->count() > 0))
      throw UsageError("--surrogate-draws and --surrogate-checks need --method surrogate");
    RunMc(*a);
  });
}

}  // namespace seedsim::app
