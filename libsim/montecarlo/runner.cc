#include "montecarlo/runner.h"

#include "montecarlo/gum_repeatability.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include "montecarlo/sample.h"
#include "montecarlo/store.h"

namespace seedsim::montecarlo {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

struct Task {
  bool gum = false;
  std::int64_t index = 0;
  int attempts = 0;
  std::string last_reason;
};

bool WriteAll(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= std::size_t(w);
  }
  return true;
}

bool ReadAll(int fd, void* data, std::size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= std::size_t(r);
  }
  return true;
}

std::set<std::int64_t> EnvList(const char* name) {
  std::set<std::int64_t> s;
  const char* v = std::getenv(name);
  if (!v) return s;
  std::stringstream in(v);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) s.insert(std::stoll(item));
  return s;
}

// Test-only fault injection (see runner.h).
void TestHooks(std::int64_t index) {
  if (EnvList("SEEDSIM_TEST_HANG_SAMPLES").count(index))
    while (true) ::pause();
  if (EnvList("SEEDSIM_TEST_CRASH_SAMPLES").count(index)) {
    if (const char* dir = std::getenv("SEEDSIM_TEST_CRASH_ONCE_DIR")) {
      const fs::path marker = fs::path(dir) / ("crashed-" + std::to_string(index));
      if (fs::exists(marker)) return;
      std::FILE* f = std::fopen(marker.c_str(), "w");
      if (f) std::fclose(f);
    }
    std::abort();
  }
}

// The worker process: reads {kind, index} requests, answers with records.
[[noreturn]] void WorkerMain(const MonteCarloPlan& plan, const RunOptions& o, int in_fd, int out_fd) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  std::unique_ptr<Evaluator> ev;
  while (true) {
    std::int64_t req[2];
    if (!ReadAll(in_fd, req, sizeof req)) ::_exit(0);
    const bool gum = req[0] != 0;
    const std::int64_t index = req[1];
    if (!gum) TestHooks(index);
    SampleRecord rec;
    try {
      if (!ev) ev = std::make_unique<Evaluator>(plan, Evaluator::Options{o.cache_dir});
      if (gum)
        rec = ev->Evaluate(GumTaskValues(plan, int(index)), o.seed, GumTaskNoiseIndex(plan, int(index)), GumPoints(plan));
      else
        rec = ev->Evaluate(DrawSample(plan, o.seed, std::uint64_t(index), o.samples), o.seed, std::uint64_t(index));
    } catch (const std::exception& e) {
      rec = SampleRecord{};
      rec.status = "failed";
      rec.reason = std::string("simulation: ") + e.what();
      rec.values = gum ? GumTaskValues(plan, int(index)) : DrawSample(plan, o.seed, std::uint64_t(index), o.samples);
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

std::map<std::string, std::string> RunMeta(const MonteCarloPlan& plan, const RunOptions& o) {
  std::map<std::string, std::string> m;
  m["scene_path"] = o.scene_path;  // as given (relative to where the run was started)
  m["scene_hash"] = plan.scene_text_hash;
  m["seed"] = std::to_string(o.seed);
  m["samples"] = std::to_string(o.samples);
  m["sampling"] = SamplingName(plan.sampling);
  m["shard"] = std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count);
  m["format"] = "1";
  return m;
}

RunSummary RunMonteCarlo(const MonteCarloPlan& plan, const RunOptions& opt) {
  const auto start = Clock::now();
  RunOptions o = opt;
  if (o.jobs < 1) throw std::invalid_argument("--jobs must be >= 1");
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw std::invalid_argument("--shard I/K needs 0 <= I < K");
  fs::create_directories(o.out_dir);
  if (o.cache_dir.empty()) o.cache_dir = (fs::path(o.out_dir) / "cache").string();
  auto log = [&](const std::string& s) { if (o.log) o.log(s); };

  Store store((fs::path(o.out_dir) / "results.sqlite").string());
  const auto want = RunMeta(plan, o);
  const auto have = store.Meta();
  if (!have.empty()) {
    for (const auto& [k, v] : want)
      if (k != "scene_path" && (!have.count(k) || have.at(k) != v))
        throw std::invalid_argument(o.out_dir + " holds a different run (" + k + " = " +
                                 (have.count(k) ? have.at(k) : "?") + ", this run: " + v +
                                 "); use another --out or the same command");
  } else {
    store.SetMeta(want);
  }

  // Pending tasks.
  std::deque<Task> queue;
  RunSummary sum;
  const auto done_mc = store.Indices("mc");
  const auto done_gum = store.Indices("gum");
  std::uint64_t total = 0;
  for (std::uint64_t i = std::uint64_t(o.shard_index); i < o.samples; i += std::uint64_t(o.shard_count)) {
    ++total;
    if (done_mc.count(std::int64_t(i))) ++sum.already_done;
    else queue.push_back({false, std::int64_t(i), 0, ""});
  }
  if (o.include_gum && o.shard_index == 0)
    for (int k = 0; k < GumTaskCount(plan); ++k) {
      ++total;
      if (done_gum.count(k)) ++sum.already_done;
      else queue.push_back({true, k, 0, ""});
    }
  if (sum.already_done) log("resuming: " + std::to_string(sum.already_done) + " of " + std::to_string(total) + " tasks already stored");
  std::uint64_t done = sum.already_done;
  if (o.progress) o.progress(done, total, 0);

  std::vector<Worker> workers(std::size_t(o.jobs));
  auto spawn = [&](Worker& w) {
    int a[2], b[2];
    if (::pipe2(a, O_CLOEXEC) != 0 || ::pipe2(b, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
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
  auto commit = [&](const SampleRecord& r, bool gum) {
    store.Insert(gum ? "gum" : "mc", r);
    ++sum.computed;
    if (r.status != "ok") ++sum.failed;
    ++done;
    if (o.progress) o.progress(done, total, sum.failed);
  };
  auto lost = [&](Worker& w, const std::string& why) {
    Task t = w.task;
    t.attempts++;
    t.last_reason = why;
    log(std::string(t.gum ? "gum run " : "sample ") + std::to_string(t.index) + ": " + why +
        (t.attempts < 2 ? "; retrying on a fresh worker" : "; recorded as failed"));
    if (t.attempts < 2) {
      queue.push_front(t);
    } else {
      SampleRecord r;
      r.index = t.index;
      r.status = "failed";
      r.attempts = t.attempts;
      r.reason = why;
      r.values = t.gum ? GumTaskValues(plan, int(t.index)) : DrawSample(plan, o.seed, std::uint64_t(t.index), o.samples);
      commit(r, t.gum);
    }
  };
  ::signal(SIGPIPE, SIG_IGN);

  while (true) {
    // Hand out work.
    for (Worker& w : workers) {
      if (w.busy || queue.empty()) continue;
      if (w.pid >= 0 && w.tasks_done >= plan.recycle_every) retire(w, false);
      if (w.pid < 0) spawn(w);
      w.task = queue.front();
      queue.pop_front();
      const std::int64_t req[2] = {w.task.gum ? 1 : 0, w.task.index};
      w.busy = true;
      w.started = Clock::now();
      if (!WriteAll(w.to_child, req, sizeof req)) {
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
          commit(r, w.task.gum);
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

std::map<std::string, std::string> MergeRuns(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw std::invalid_argument("merge needs at least one input directory");
  const fs::path out_db = fs::path(out_dir) / "results.sqlite";
  std::map<std::string, std::string> meta;
  for (const auto& d : dirs) {
    const fs::path db = fs::path(d) / "results.sqlite";
    if (!fs::exists(db)) throw std::invalid_argument(d + ": no results.sqlite (not a montecarlo output directory)");
    if (fs::exists(out_db) && fs::equivalent(db, out_db)) throw std::invalid_argument("--out must differ from the inputs: " + d);
  }
  fs::create_directories(out_dir);
  Store out(out_db.string());
  const std::vector<std::string> same = {"scene_hash", "seed", "samples", "sampling", "format"};
  auto check = [&](const std::map<std::string, std::string>& m, const std::string& where) {
    for (const auto& k : same) {
      const std::string v = m.count(k) ? m.at(k) : "?";
      if (!meta.count(k)) meta[k] = v;
      else if (meta.at(k) != v)
        throw std::runtime_error(where + " is another run (" + k + " = " + v + ", expected " + meta.at(k) + ")");
    }
    if (!meta.count("scene_path") && m.count("scene_path")) meta["scene_path"] = m.at("scene_path");
  };
  const auto out_meta = out.Meta();
  if (!out_meta.empty()) check(out_meta, out_dir);
  std::map<std::string, std::map<std::int64_t, std::string>> have;
  for (const char* kind : {"mc", "gum"})
    for (const auto& r : out.Load(kind)) have[kind][r.index] = ReproducibleRow(r);
  for (const auto& d : dirs) {
    Store in((fs::path(d) / "results.sqlite").string());
    check(in.Meta(), d);
    for (const char* kind : {"mc", "gum"})
      for (const auto& r : in.Load(kind)) {
        const std::string row = ReproducibleRow(r);
        auto it = have[kind].find(r.index);
        if (it != have[kind].end()) {
          if (it->second != row)
            throw std::runtime_error(d + ": " + kind + " " + std::to_string(r.index) + " differs from the same sample in another input");
          continue;
        }
        out.Insert(kind, r);
        have[kind][r.index] = row;
      }
  }
  meta["shard"] = "merged";
  out.SetMeta(meta);
  return meta;
}

}  // namespace seedsim::montecarlo
