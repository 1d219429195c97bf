// seedsim::montecarlo::RunMonteCarlo — the samples of one run (or shard),
// computed by forked worker processes and committed to the Store.
//
// Workers: `jobs` child processes, each with its own pipeline and so its own
// copy of libngspice, replaced after plan.recycle_every tasks (memory stays
// flat whatever the run length). The parent never loads ngspice: it hands
// out task indices, receives finished records and commits each in its own
// transaction. A worker that dies (signal, exit) or stays silent longer than
// plan.sample_timeout_s on one task is killed and replaced; its task is
// retried once on a fresh worker and then recorded as failed with the reason.
// A simulation error inside a worker is deterministic: recorded as failed at
// once. Resuming: tasks already in the store are skipped, so the same
// command after a kill loses and duplicates nothing.
//
// Which samples: index i in [0, samples) with i mod shard_count ==
// shard_index; the GUM sensitivity runs belong to shard 0. With
// ci_width_pct > 0, the indices [0, n) of the first complete block boundary n
// where the yield intervals are narrow enough (RunOptions::ci_width_pct).
//
// Process state: none touched. Workers are forked and killed, requests go
// over sockets written with MSG_NOSIGNAL (a dead worker is EPIPE, never a
// SIGPIPE); signal dispositions and the environment are left alone. Test
// fault injection is RunOptions::before_sample.
//
// Thread-safety: call from one thread; forks.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <seedsim/montecarlo/sample.h>
#include <seedsim/montecarlo/tolerance.h>

namespace seedsim::montecarlo {

struct RunOptions {
  std::string scene_path;
  std::uint64_t seed = 1;
  std::uint64_t samples = 100;
  int jobs = 1;
  int shard_index = 0, shard_count = 1;
  std::string out_dir;             // results.sqlite lives here
  std::string cache_dir;           // force cache shared by the workers (default out_dir/cache)
  bool include_gum = true;         // this run also does the GUM runs (shard 0 only; merge refuses a shard 0 without them)
  // --ci-width: > 0 stops the run at the first block boundary where the
  // yield's Wilson 95 % interval is at most this wide (percentage points) in
  // every mode of the plan; `samples` is then the maximum. Samples run in
  // blocks of ci_block indices; a block is handed out only when the one before
  // it is complete and was judged, so the stop (and the store) is the same for
  // any `jobs`. Not with shard_count > 1. 0: off (default).
  double ci_width_pct = 0.0;
  std::uint64_t ci_block = 25;
  // --method surrogate: surrogate draws to read as real instruments (store
  // kind "check", index = the draw index, inputs SurrogateDrawValues, noise
  // index kCheckNoiseBase + draw; surrogate_method.h). Empty in direct mode.
  std::vector<std::uint64_t> check_draws;
  // Called after each committed task: done / total in this run, failed so far.
  std::function<void(std::uint64_t done, std::uint64_t total, std::uint64_t failed)> progress;
  std::function<void(const std::string&)> log;  // one line, no newline
  // Test-only fault injection: called in the worker process just before it
  // computes Monte Carlo sample `index` (not the GUM runs); a test's hook
  // aborts or hangs the worker to exercise the crash and timeout paths.
  // Empty in production (seedsim sets it only from its SEEDSIM_TEST_*
  // variables, apps/seedsim/README.md).
  std::function<void(std::int64_t index)> before_sample;
};

struct RunSummary {
  std::uint64_t already_done = 0;  // found in the store (resume)
  std::uint64_t computed = 0;      // committed by this call
  std::uint64_t failed = 0;        // of those
  double wall_s = 0.0;
  std::uint64_t samples_stored = 0;  // samples in the store at the end (< samples when --ci-width stopped the run)
  bool ci_width_reached = false;     // --ci-width: the interval width was reached
};

// Throws std::invalid_argument for bad options; StoreError (naming the file)
// when out_dir is locked by another process or its store belongs to another
// run (different scene, seed, sample count, sampling or shard) or has no run
// record. Takes a FolderLock on out_dir for the whole run.
RunSummary RunMonteCarlo(const MonteCarloPlan& plan, const RunOptions& options);

// Bounds of a run (larger values are refused with std::invalid_argument).
constexpr std::uint64_t kMaxSamples = 10'000'000;
constexpr int kMaxJobs = 1024;

// Loads the scene's bench circuit (in a child process: the caller stays free
// of ngspice) and throws scene::SceneError (file, line of the [[tolerance]])
// for a circuit tolerance target that names no alterable instance of it;
// std::runtime_error when the bench itself cannot be loaded.
void CheckTargetsAgainstBench(const MonteCarloPlan& plan);
// The lower-case names of the alterable instances of plan.base's bench (loaded
// in a child process, so this one stays free of ngspice). Throws
// std::runtime_error when the bench cannot be loaded.
std::set<std::string> BenchInstances(const MonteCarloPlan& plan);

// The meta record a run writes (and a resume or merge must match).
std::map<std::string, std::string> RunMeta(const MonteCarloPlan& plan, const RunOptions& options);

}  // namespace seedsim::montecarlo

namespace seedsim::montecarlo {

// Order-independent merge of run directories (shards, MPI ranks) into
// out_dir/results.sqlite. The inputs are untrusted and opened read-only;
// each must be a finished shard (or a merge) of the run of `plan` (scene
// hash, sampling) with one seed and sample count, every record fitting the
// plan (RecordProblem, drawn values those of its index) and in its shard.
// A sample present in several inputs must be identical there; it is stored
// once. Merging again into the same out_dir adds only what is new. The output
// is written whole (a new file renamed into place), under a FolderLock.
// Throws StoreError (naming the file) for a refused input or a locked
// folder, std::invalid_argument for bad arguments. Returns the merged meta
// (scene_path = `scene_path`).
std::map<std::string, std::string> MergeRuns(const MonteCarloPlan& plan, const std::string& scene_path,
                                             const std::vector<std::string>& dirs, const std::string& out_dir);

// The reproducible part of a record (everything but attempts and wall time).
std::string ReproducibleRow(const SampleRecord& r);

}  // namespace seedsim::montecarlo
