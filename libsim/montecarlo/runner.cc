#include "montecarlo/runner.h"

#include "montecarlo/gum_repeatability.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include "montecarlo/fd_io.h"
#include "montecarlo/sample.h"
#include "montecarlo/store.h"
#include "montecarlo/worst_case.h"
#include "montecarlo/surrogate_method.h"

namespace seedsim::montecarlo {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

struct Task {
  bool gum = false;
  std::int64_t index = 0;
  int attempts = 0;
  std::string last_reason;
  bool check = false;  // a surrogate check draw (surrogate_method.h)
};

// To a worker's request socket: a worker that died gives EPIPE, never a
// SIGPIPE (so this library leaves the process's signal dispositions alone).
bool SendAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= std::size_t(w);
  }
  return true;
}

// The worker process: reads {kind, index} requests, answers with records.
[[noreturn]] void WorkerMain(const MonteCarloPlan& plan, const RunOptions& o, int in_fd, int out_fd) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  std::unique_ptr<Evaluator> ev;
  while (true) {
    std::int64_t req[2];
    if (!ReadAll(in_fd, req, sizeof req)) ::_exit(0);
    const bool gum = req[0] == 1, check = req[0] == 2;
    const std::int64_t index = req[1];
    if (!gum && !check && o.before_sample) o.before_sample(index);  // test-only fault injection
    SampleRecord rec;
    const std::vector<double> values = gum     ? GumTaskValues(plan, int(index))
                                       : check ? SurrogateDrawValues(plan, o.seed, std::uint64_t(index))
                                               : DrawSample(plan, o.seed, std::uint64_t(index), o.samples);
    try {
      if (const std::string why = NonPhysicalDraw(plan, values); !why.empty()) {
        rec.status = "failed";
        rec.reason = why;
        rec.values = values;
      } else {
        if (!ev) ev = std::make_unique<Evaluator>(plan, Evaluator::Options{o.cache_dir});
        if (gum)
          rec = ev->Evaluate(values, o.seed, GumTaskNoiseIndex(plan, int(index)), GumPoints(plan));
        else if (check)
          rec = ev->Evaluate(values, o.seed, kCheckNoiseBase + std::uint64_t(index));
        else
          rec = ev->Evaluate(values, o.seed, std::uint64_t(index));
      }
    } catch (const std::exception& e) {
      rec = SampleRecord{};
      rec.status = "failed";
      rec.reason = std::string("simulation: ") + e.what();
      rec.values = values;
    }
    rec.index = index;
    const std::string line = SerializeRecord(rec);
    const std::uint64_t n = line.size();
    if (!WriteAll(out_fd, &n, sizeof n) || !WriteAll(out_fd, line.data(), line.size())) ::_exit(0);
  }
}

struct Worker {
  pid_t pid = -1;
  int to_child = -1, from_child = -1;
  int tasks_done = 0;
  bool busy = false;
  Task task;
  Clock::time_point started;
};

}  // namespace

void CheckTargetsAgainstBench(const MonteCarloPlan& plan) {
  bool any = false;
  for (const auto& t : plan.tolerances)
    any = any || std::find(SpecialTargets().begin(), SpecialTargets().end(), t.target) == SpecialTargets().end();
  if (!any || plan.points.empty()) return;
  CheckCircuitTargets(plan, BenchInstances(plan));
}

std::set<std::string> BenchInstances(const MonteCarloPlan& plan) {
  if (plan.points.empty()) return {};
  // The circuit is loaded in a child process: this one stays free of ngspice (it forks the workers).
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::close(p[0]);
    std::string out;
    try {
      pipeline::Pipeline::Options po;
      po.out_dir = "";
      po.cache_dir = "";
      pipeline::Pipeline pipe(po);
      std::vector<double> nominal;
      for (const auto& t : plan.tolerances) nominal.push_back(t.nominal);
      out = "N";
      for (const auto& n : pipe.AlterableInstances(InstrumentScene(plan, nominal, plan.points[0], 1, 1))) out += n + "\n";
    } catch (const std::exception& e) {
      out = std::string("E") + e.what();
    }
    WriteAll(p[1], out.data(), out.size());
    ::_exit(0);
  }
  ::close(p[1]);
  std::string in;
  char buf[4096];
  while (true) {
    const ssize_t r = ::read(p[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    in.append(buf, std::size_t(r));
  }
  ::close(p[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (in.empty()) throw std::runtime_error("checking the tolerance targets: the circuit-loading process died");
  if (in[0] == 'E') throw std::runtime_error(in.substr(1));
  std::set<std::string> names;
  std::stringstream ss(in.substr(1));
  for (std::string line; std::getline(ss, line);)
    if (!line.empty()) names.insert(line);
  return names;
}

std::map<std::string, std::string> RunMeta(const MonteCarloPlan& plan, const RunOptions& o) {
  std::map<std::string, std::string> m;
  m["scene_path"] = o.scene_path;  // as given (relative to where the run was started)
  m["scene_hash"] = plan.scene_text_hash;
  m["seed"] = std::to_string(o.seed);
  m["samples"] = std::to_string(o.samples);
  m["sampling"] = SamplingName(plan.sampling);
  m["shard"] = std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count);
  m["format"] = "1";
  if (o.ci_width_pct > 0) {  // additive: a run without --ci-width has neither key
    char w[40];
    std::snprintf(w, sizeof w, "%.17g", o.ci_width_pct);
    m["ci_width_pct"] = w;
    m["ci_block"] = std::to_string(o.ci_block);
  }
  return m;
}

RunSummary RunMonteCarlo(const MonteCarloPlan& plan, const RunOptions& opt) {
  const auto start = Clock::now();
  RunOptions o = opt;
  if (o.jobs < 1 || o.jobs > kMaxJobs)
    throw std::invalid_argument("RunOptions::jobs must be in 1.." + std::to_string(kMaxJobs) + ", got " +
                                std::to_string(o.jobs));
  if (o.samples < 1 || o.samples > kMaxSamples)
    throw std::invalid_argument("RunOptions::samples must be in 1.." + std::to_string(kMaxSamples) + ", got " +
                                std::to_string(o.samples));
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw std::invalid_argument("RunOptions: shard_index " + std::to_string(o.shard_index) + " of shard_count " +
                                std::to_string(o.shard_count) + " needs 0 <= index < count");
  const bool ci = o.ci_width_pct > 0;
  if (ci && !(o.ci_width_pct <= 100)) throw std::invalid_argument("RunOptions::ci_width_pct must be in (0, 100] percentage points");
  if (ci && (o.ci_block < 1 || o.ci_block > kMaxSamples)) throw std::invalid_argument("RunOptions::ci_block must be in 1.." + std::to_string(kMaxSamples));
  if (ci && o.shard_count > 1) throw std::invalid_argument("RunOptions::ci_width_pct does not combine with shard_count > 1 (the stop needs every sample)");
  fs::create_directories(o.out_dir);
  if (o.cache_dir.empty()) o.cache_dir = (fs::path(o.out_dir) / "cache").string();
  auto log = [&](const std::string& s) { if (o.log) o.log(s); };

  // One process per output folder, from here until the last worker is gone.
  const FolderLock lock(o.out_dir);
  Store store((fs::path(o.out_dir) / "results.sqlite").string());
  const auto want = RunMeta(plan, o);
  // The run record is written in the transaction that creates the store.
  const auto have = store.OpenRun(want);
  for (const auto& [k, v] : want)
    if (k != "scene_path" && (!have.count(k) || have.at(k) != v))
      throw StoreError(store.path() + " holds a different run (" + k + " = " + (have.count(k) ? have.at(k) : "?") +
                       ", this run: " + v + "); use another --out or the same command");

  // Pending tasks.
  std::deque<Task> queue, gum_queue;  // samples first, then GUM runs
  RunSummary sum;
  const auto done_mc = store.Indices("mc");
  const auto done_gum = store.Indices("gum");
  std::uint64_t total = 0;
  for (std::uint64_t i = std::uint64_t(o.shard_index); i < o.samples; i += std::uint64_t(o.shard_count)) {
    ++total;
    if (done_mc.count(std::int64_t(i))) ++sum.already_done;
    else if (!ci) queue.push_back({false, std::int64_t(i), 0, ""});
  }
  if (o.include_gum && o.shard_index == 0)
    for (int k = 0; k < GumTaskCount(plan); ++k) {
      ++total;
      if (done_gum.count(k)) ++sum.already_done;
      else gum_queue.push_back({true, k, 0, ""});
    }
  // --ci-width: one block of samples at a time; at each complete block
  // boundary the yield intervals of every mode decide whether to go on.
  // Only complete blocks are judged, so the stop does not depend on --jobs.
  std::vector<std::vector<char>> pass;  // [mode][sample index]
  std::vector<std::uint64_t> passed(plan.modes.size(), 0);
  std::uint64_t block_end = 0, block_pending = 0, counted = 0;
  bool ci_done = !ci;
  auto note_pass = [&](const SampleRecord& r) {
    if (!ci || r.index < 0 || std::uint64_t(r.index) >= o.samples) return;
    const std::vector<bool> f = PassesByMode(plan, r);
    for (std::size_t m = 0; m < f.size(); ++m) pass[m][std::size_t(r.index)] = f[m] ? 1 : 0;
  };
  auto next_block = [&]() {
    while (!ci_done && block_pending == 0) {
      if (block_end > 0) {
        for (; counted < block_end; ++counted)
          for (std::size_t m = 0; m < pass.size(); ++m) passed[m] += std::uint64_t(pass[m][counted]);
        if (CiWidthReached(passed, block_end, o.ci_width_pct)) {
          ci_done = true;
          sum.ci_width_reached = true;
          char msg[120];
          std::snprintf(msg, sizeof msg, "--ci-width %g: reached after %llu samples", o.ci_width_pct,
                        static_cast<unsigned long long>(block_end));
          log(msg);
          break;
        }
      }
      if (block_end >= o.samples) {
        ci_done = true;
        break;
      }
      const std::uint64_t start = block_end;
      block_end = std::min(o.samples, start + o.ci_block);
      for (std::uint64_t i = start; i < block_end; ++i)
        if (!done_mc.count(std::int64_t(i))) {
          queue.push_back({false, std::int64_t(i), 0, ""});
          ++block_pending;
        }
    }
  };
  if (ci) {
    pass.assign(plan.modes.size(), std::vector<char>(std::size_t(o.samples), 0));
    if (!done_mc.empty())
      for (const SampleRecord& r : store.Load("mc", o.samples)) note_pass(r);
    next_block();
  }
  const auto done_check = o.check_draws.empty() ? std::set<std::int64_t>{} : store.Indices("check");
  for (const std::uint64_t d : o.check_draws) {
    ++total;
    if (done_check.count(std::int64_t(d))) ++sum.already_done;
    else queue.push_back({false, std::int64_t(d), 0, "", true});
  }
  if (sum.already_done) log("resuming: " + std::to_string(sum.already_done) + " of " + std::to_string(total) + " tasks already stored");
  std::uint64_t done = sum.already_done;
  if (o.progress) o.progress(done, total, 0);

  std::vector<Worker> workers(std::size_t(o.jobs));
  auto spawn = [&](Worker& w) {
    int a[2], b[2];  // a: requests (a socket pair, for MSG_NOSIGNAL), b: records
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, a) != 0 || ::pipe2(b, O_CLOEXEC) != 0)
      throw std::runtime_error("pipe failed");
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
      ::close(a[1]);
      ::close(b[0]);
      for (const Worker& other : workers) {
        if (other.to_child >= 0) ::close(other.to_child);
        if (other.from_child >= 0) ::close(other.from_child);
      }
      WorkerMain(plan, o, a[0], b[1]);
    }
    ::close(a[0]);
    ::close(b[1]);
    w = Worker{};
    w.pid = pid;
    w.to_child = a[1];
    w.from_child = b[0];
  };
  auto retire = [&](Worker& w, bool kill) {
    if (w.pid < 0) return;
    if (kill) ::kill(w.pid, SIGKILL);
    ::close(w.to_child);
    ::close(w.from_child);
    int status = 0;
    ::waitpid(w.pid, &status, 0);
    w = Worker{};
  };
  auto commit = [&](const SampleRecord& r, const Task& t) {
    store.Insert(t.gum ? "gum" : t.check ? "check" : "mc", r);
    ++sum.computed;
    if (r.status != "ok") ++sum.failed;
    ++done;
    if (o.progress) o.progress(done, total, sum.failed);
    if (ci && !t.gum && !t.check) {
      note_pass(r);
      --block_pending;
      next_block();
    }
  };
  auto lost = [&](Worker& w, const std::string& why) {
    Task t = w.task;
    t.attempts++;
    t.last_reason = why;
    log(std::string(t.gum ? "gum run " : t.check ? "surrogate check draw " : "sample ") + std::to_string(t.index) + ": " + why +
        (t.attempts < 2 ? "; retrying on a fresh worker" : "; recorded as failed"));
    if (t.attempts < 2) {
      (t.gum ? gum_queue : queue).push_front(t);
    } else {
      SampleRecord r;
      r.index = t.index;
      r.status = "failed";
      r.attempts = t.attempts;
      r.reason = why;
      r.values = t.gum     ? GumTaskValues(plan, int(t.index))
                 : t.check ? SurrogateDrawValues(plan, o.seed, std::uint64_t(t.index))
                           : DrawSample(plan, o.seed, std::uint64_t(t.index), o.samples);
      commit(r, t);
    }
  };
  while (true) {
    // Hand out work.
    for (Worker& w : workers) {
      if (w.busy || (queue.empty() && gum_queue.empty())) continue;
      if (w.pid >= 0 && w.tasks_done >= plan.recycle_every) retire(w, false);
      if (w.pid < 0) spawn(w);
      std::deque<Task>& from = queue.empty() ? gum_queue : queue;
      w.task = from.front();
      from.pop_front();
      const std::int64_t req[2] = {w.task.gum ? 1 : w.task.check ? 2 : 0, w.task.index};
      w.busy = true;
      w.started = Clock::now();
      if (!SendAll(w.to_child, req, sizeof req)) {
        Worker dead = w;
        retire(w, true);
        lost(dead, "worker died before taking the task");
      }
    }
    bool any_busy = false;
    for (const Worker& w : workers) any_busy = any_busy || w.busy;
    if (!any_busy) break;
    // Wait for a result (or a timeout).
    std::vector<pollfd> fds;
    std::vector<Worker*> who;
    for (Worker& w : workers)
      if (w.busy) {
        fds.push_back({w.from_child, POLLIN, 0});
        who.push_back(&w);
      }
    ::poll(fds.data(), fds.size(), 1000);
    for (std::size_t k = 0; k < fds.size(); ++k) {
      Worker& w = *who[k];
      if (fds[k].revents & (POLLIN | POLLHUP | POLLERR)) {
        std::uint64_t n = 0;
        std::string line;
        bool ok = ReadAll(w.from_child, &n, sizeof n) && n < (1u << 30);
        if (ok) {
          line.resize(n);
          ok = ReadAll(w.from_child, line.data(), n);
        }
        if (ok) {
          SampleRecord r = DeserializeRecord(line);
          r.attempts = w.task.attempts + 1;
          w.busy = false;
          w.tasks_done++;
          commit(r, w.task);
        } else {
          // The worker died: find out how.
          const pid_t pid = w.pid;
          ::close(w.to_child);
          ::close(w.from_child);
          int status = 0;
          ::waitpid(pid, &status, 0);
          std::string why = "worker process died";
          if (WIFSIGNALED(status)) why = std::string("worker crashed (signal ") + std::to_string(WTERMSIG(status)) + ", " + strsignal(WTERMSIG(status)) + ")";
          else if (WIFEXITED(status)) why = "worker exited with status " + std::to_string(WEXITSTATUS(status));
          Worker dead = w;
          w = Worker{};
          lost(dead, why);
        }
      } else if (std::chrono::duration<double>(Clock::now() - w.started).count() > plan.sample_timeout_s) {
        Worker dead = w;
        retire(w, true);
        char buf[80];
        std::snprintf(buf, sizeof buf, "worker wedged: no result after %.0f s (killed)", plan.sample_timeout_s);
        lost(dead, buf);
      }
    }
  }
  for (Worker& w : workers) retire(w, false);
  sum.samples_stored = store.Indices("mc").size();
  sum.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return sum;
}

}  // namespace seedsim::montecarlo

namespace seedsim::montecarlo {

std::string ReproducibleRow(const SampleRecord& r) {
  SampleRecord c = r;
  c.attempts = 0;
  c.wall_s = 0.0;
  return SerializeRecord(c);
}

namespace {

RecordShape ShapeOf(const MonteCarloPlan& plan, const std::string& kind, std::uint64_t samples) {
  RecordShape sh;
  sh.values = plan.tolerances.size();
  sh.points = plan.points.size();
  sh.validation = ValidationPointIndices(plan).size();
  sh.max_index = kind == "gum" ? (plan.gum ? GumTaskCount(plan) : 0) : std::int64_t(samples);
  return sh;
}

// "I/K" -> I, K; false for anything else ("merged").
bool ParseShardMeta(const std::string& s, std::uint64_t* i, std::uint64_t* k) {
  const auto slash = s.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 >= s.size()) return false;
  for (std::size_t c = 0; c < s.size(); ++c)
    if (c != slash && !std::isdigit(static_cast<unsigned char>(s[c]))) return false;
  if (slash > 9 || s.size() - slash - 1 > 9) return false;
  *i = std::stoull(s.substr(0, slash));
  *k = std::stoull(s.substr(slash + 1));
  return *k >= 1 && *i < *k;
}

}  // namespace

std::map<std::string, std::string> MergeRuns(const MonteCarloPlan& plan, const std::string& scene_path,
                                             const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw std::invalid_argument("merge needs at least one input directory");
  const fs::path out_db = fs::path(out_dir) / "results.sqlite";
  for (const auto& d : dirs) {
    const fs::path db = fs::path(d) / "results.sqlite";
    if (!fs::is_regular_file(db)) throw StoreError(d + ": no results.sqlite (not a montecarlo output directory)");
    if (fs::exists(out_db) && fs::equivalent(db, out_db)) throw std::invalid_argument("--out must differ from the inputs: " + d);
  }
  fs::create_directories(out_dir);
  const FolderLock lock(out_dir);

  // The run every input must be: the plan's scene and sampling, one seed and N.
  std::map<std::string, std::string> meta = {
      {"scene_hash", plan.scene_text_hash},
      {"sampling", SamplingName(plan.sampling)},
      {"format", "1"}};
  std::uint64_t seed = 0, samples = 0;
  // Every record found, checked; by kind and index.
  std::map<std::string, std::map<std::int64_t, SampleRecord>> have;
  auto read = [&](const std::string& dir, const fs::path& db) {
    Store in(db.string(), Store::Mode::kReadOnly);
    const auto m = in.Meta();
    if (m.empty()) throw StoreError(db.string() + ": no run record (an interrupted or refused merge?): not mergeable");
    for (const char* k : {"scene_hash", "sampling", "format"}) {
      const std::string v = m.count(k) ? m.at(k) : "?";
      if (v != meta.at(k))
        throw StoreError(db.string() + " is another run (" + k + " = " + v.substr(0, 80) + ", expected " + meta.at(k) + ")");
    }
    for (const char* k : {"seed", "samples"}) {
      const std::string v = m.count(k) ? m.at(k) : "?";
      if (!meta.count(k)) {
        const bool digits = !v.empty() && v.size() <= 19 && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
        if (!digits || (std::string(k) == "samples" && (std::stoull(v) < 1 || std::stoull(v) > kMaxSamples)))
          throw StoreError(db.string() + ": run record " + k + " = '" + v.substr(0, 40) + "' is not a valid value");
        meta[k] = v;
      } else if (meta.at(k) != v) {
        throw StoreError(db.string() + " is another run (" + k + " = " + v.substr(0, 40) + ", expected " + meta.at(k) + ")");
      }
    }
    seed = std::stoull(meta.at("seed"));
    samples = std::stoull(meta.at("samples"));
    const std::string shard = m.count("shard") ? m.at("shard") : "?";
    std::uint64_t si = 0, sk = 1;
    const bool is_shard = ParseShardMeta(shard, &si, &sk);
    if (!is_shard && shard != "merged") throw StoreError(db.string() + ": run record shard = '" + shard.substr(0, 40) + "' is not I/K or merged");
    for (const std::string kind : {"mc", "gum"}) {
      const RecordShape shape = ShapeOf(plan, kind, samples);
      const auto rows = in.Load(kind, std::uint64_t(shape.max_index));
      std::set<std::int64_t> seen;
      for (const SampleRecord& r : rows) {
        const std::vector<double> expected =
            r.index >= 0 && r.index < shape.max_index
                ? (kind == "gum" ? GumTaskValues(plan, int(r.index)) : DrawSample(plan, seed, std::uint64_t(r.index), samples))
                : std::vector<double>{};
        std::string why = RecordProblem(shape, r, &expected);
        if (why.empty() && is_shard && kind == "mc" && std::uint64_t(r.index) % sk != si)
          why = "sample " + std::to_string(r.index) + " does not belong to shard " + shard;
        if (why.empty() && is_shard && kind == "gum" && si != 0) why = "GUM runs belong to shard 0";
        if (why.empty() && !seen.insert(r.index).second) why = "index stored twice";
        if (!why.empty()) throw StoreError(db.string() + ": " + kind + " " + std::to_string(r.index) + ": " + why);
        const std::string row = ReproducibleRow(r);
        auto it = have[kind].find(r.index);
        if (it != have[kind].end()) {
          if (ReproducibleRow(it->second) != row)
            throw StoreError(dir + ": " + kind + " " + std::to_string(r.index) + " differs from the same sample in another input");
          continue;
        }
        have[kind].emplace(r.index, r);
      }
      // A shard is merged only when finished (a partial one would look like failures it does not have).
      if (is_shard) {
        std::uint64_t want = 0;
        if (kind == "mc") want = si < samples ? (samples - si + sk - 1) / sk : 0;
        else want = si == 0 ? std::uint64_t(shape.max_index) : 0;
        if (rows.size() != want)
          throw StoreError(db.string() + ": shard " + shard + " holds " + std::to_string(rows.size()) + " of its " +
                           std::to_string(want) + " " + (kind == "mc" ? "samples" : "GUM runs") +
                           "; finish it (the same montecarlo command resumes) before merging");
      }
    }
  };
  // What the output already holds (merging again adds only what is new), then every input.
  if (fs::exists(out_db)) read(out_dir, out_db);
  for (const auto& d : dirs) read(d, fs::path(d) / "results.sqlite");

  // Written whole: a new file next to the old one, renamed over it.
  meta["shard"] = "merged";
  meta["scene_path"] = scene_path;
  const fs::path partial = fs::path(out_dir) / ".results.sqlite.partial";
  for (const char* ext : {"", "-journal", "-wal", "-shm"}) fs::remove(partial.string() + ext);
  {
    Store out(partial.string());
    out.UseBulkJournal();
    out.OpenRun(meta);
    for (const std::string kind : {"mc", "gum"}) {
      std::vector<const SampleRecord*> batch;
      for (const auto& [idx, r] : have[kind]) {
        batch.push_back(&r);
        if (batch.size() == 10000) {
          out.InsertBatch(kind, batch);
          batch.clear();
        }
      }
      if (!batch.empty()) out.InsertBatch(kind, batch);
    }
  }
  if (fs::exists(out_db)) {
    // Fold the old store's WAL into it and remove it, so no WAL is left to be
    // replayed onto the new file.
    { Store old(out_db.string()); old.Checkpoint(); }
    for (const char* ext : {"-wal", "-shm"}) fs::remove(out_db.string() + ext);
  }
  fs::rename(partial, out_db);
  if (const int fd = ::open(out_dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  return meta;
}

}  // namespace seedsim::montecarlo
