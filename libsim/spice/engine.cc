// Implementation of seedsim::spice::Engine over libngspice (loaded with dlopen).
//
// Why dlopen and private copies: libngspice keeps the whole simulator in
// process globals and has no instance handle, and after a fatal error
// (ControlledExit) it is wedged until unloaded. Loading a renamed copy of the
// .so gives each engine its own globals and lets us throw a wedged copy away.
#include "spice/engine.h"
#include "base/log.h"
#include "base/number_format.h"
#include "base/user_env.h"
#include "spice/netlist_reader.h"
#include "spice/private_folder.h"
#include "spice/step_limiter.h"

#include <dlfcn.h>
#include <locale.h>
#include <setjmp.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <strings.h>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <system_error>

#include <ngspice/sharedspice.h>

#ifndef SEEDSIM_NGSPICE_SHARED_OBJECT
#define SEEDSIM_NGSPICE_SHARED_OBJECT "libngspice.so.0"
#endif

namespace seedsim::spice {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------
const char* ErrorKindName(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kParse: return "parse";
    case ErrorKind::kUnknownModel: return "unknown-model";
    case ErrorKind::kConvergence: return "convergence";
    case ErrorKind::kFatal: return "fatal";
    case ErrorKind::kCrash: return "crash";
    case ErrorKind::kCommandTooLong: return "command-too-long";
    case ErrorKind::kTimeout: return "timeout";
    case ErrorKind::kUsage: return "usage";
    case ErrorKind::kLoad: return "load";
  }
  return "unknown";
}

namespace {

std::string Join(const std::vector<std::string>& lines, const char* sep) {
  std::string out;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (i) out += sep;
    out += lines[i];
  }
  return out;
}

std::string BuildMessage(ErrorKind kind, const std::string& message, const std::string& context,
                         const std::vector<std::string>& log) {
  std::string out = std::string("ngspice ") + ErrorKindName(kind) + " error: " + message;
  if (!context.empty()) out += "\n  at: " + context;
  for (const auto& line : log) out += "\n  ngspice: " + line;
  return out;
}

std::string Lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool Contains(const std::string& haystack_lower, const char* needle) {
  return haystack_lower.find(needle) != std::string::npos;
}

// Formats a double with full precision independent of the global locale.
// Round-trip precision, always with a decimal point (whatever LC_NUMERIC says).
std::string Num(double v) { return base::FormatSignificant(v, 17); }

// Normalises a vector name for lookup: lower case, "v(x)" -> "x",
// "i(vx)" -> "vx#branch".
std::string NormaliseVectorName(const std::string& name) {
  std::string n = Lower(name);
  n.erase(std::remove_if(n.begin(), n.end(), [](unsigned char c) { return std::isspace(c); }),
          n.end());
  if (n.size() > 3 && n[0] == 'v' && n[1] == '(' && n.back() == ')' &&
      n.find(',') == std::string::npos)
    return n.substr(2, n.size() - 3);
  if (n.size() > 3 && n[0] == 'i' && n[1] == '(' && n.back() == ')')
    return n.substr(2, n.size() - 3) + "#branch";
  return n;
}

// Forces the "C" numeric locale on this thread for the lifetime of the guard,
// so ngspice's number parsing and printing never see a comma decimal mark.
class CNumericLocale {
 public:
  CNumericLocale() {
    static locale_t c_locale = newlocale(LC_ALL_MASK, "C", static_cast<locale_t>(0));
    previous_ = uselocale(c_locale);
  }
  ~CNumericLocale() { uselocale(previous_); }

 private:
  locale_t previous_;
};

std::mutex g_shared_library_mutex;
bool g_shared_library_in_use = false;

}  // namespace

SpiceError::SpiceError(ErrorKind kind, std::string message, std::string context,
                       std::vector<std::string> log)
    : std::runtime_error(BuildMessage(kind, message, context, log)),
      kind_(kind),
      context_(std::move(context)),
      log_(std::move(log)) {}

double Waveform::At(double t_s) const {
  if (values.empty()) return 0.0;
  if (values.size() == 1 || dt_s <= 0.0) return values.front();
  const double x = (t_s - t0_s) / dt_s;
  if (x <= 0.0) return values.front();
  const std::size_t last = values.size() - 1;
  if (x >= double(last)) return values.back();
  const std::size_t i = static_cast<std::size_t>(x);
  const double frac = x - double(i);
  return values[i] + frac * (values[i + 1] - values[i]);
}

const Vector& AnalysisResult::at(const std::string& name) const {
  const std::string key = NormaliseVectorName(name);
  for (const auto& v : vectors)
    if (NormaliseVectorName(v.name) == key) return v;
  std::vector<std::string> names;
  for (const auto& v : vectors) names.push_back(v.name);
  throw SpiceError(ErrorKind::kUsage, "no vector '" + name + "' in plot " + plot,
                   "available: " + Join(names, ", "), {});
}

bool AnalysisResult::has(const std::string& name) const {
  const std::string key = NormaliseVectorName(name);
  for (const auto& v : vectors)
    if (NormaliseVectorName(v.name) == key) return true;
  return false;
}

double TimeAverage(const std::vector<double>& t, const std::vector<double>& y, double t0,
                   double t1) {
  if (t.size() != y.size() || t.size() < 2 || !(t1 > t0))
    throw SpiceError(ErrorKind::kUsage, "TimeAverage needs matching vectors and t1 > t0", "", {});
  auto value_at = [&](double tq) {
    auto it = std::lower_bound(t.begin(), t.end(), tq);
    if (it == t.begin()) return y.front();
    if (it == t.end()) return y.back();
    const std::size_t j = std::size_t(it - t.begin());
    const double w = (tq - t[j - 1]) / (t[j] - t[j - 1]);
    return y[j - 1] + w * (y[j] - y[j - 1]);
  };
  double integral = 0.0;
  double t_prev = t0, y_prev = value_at(t0);
  auto it = std::upper_bound(t.begin(), t.end(), t0);
  for (; it != t.end() && *it < t1; ++it) {
    const std::size_t j = std::size_t(it - t.begin());
    integral += 0.5 * (y_prev + y[j]) * (t[j] - t_prev);
    t_prev = t[j];
    y_prev = y[j];
  }
  integral += 0.5 * (y_prev + value_at(t1)) * (t1 - t_prev);
  return integral / (t1 - t0);
}

// ---------------------------------------------------------------------------
// An external source: its samples and their step limiter (step_limiter.h).
// ---------------------------------------------------------------------------
struct ExternalSource {
  std::string name;  // lower case
  StepLimiter limiter;
  const Waveform& waveform() const { return limiter.waveform(); }
};

// ---------------------------------------------------------------------------
// Crash containment (engine.h, "Crash containment")
// ---------------------------------------------------------------------------
namespace {

constexpr int kContainedSignals[] = {SIGSEGV, SIGBUS, SIGFPE};

struct CrashJump {
  sigjmp_buf env;
  volatile sig_atomic_t signal = 0;
};
// The guarded call running on this thread, or null. Touched (so allocated)
// by the thread before any signal can need it.
thread_local CrashJump* t_crash_jump = nullptr;

std::mutex g_crash_handler_mutex;
struct sigaction g_previous_action[NSIG];  // what was installed before ours, per signal

void OnCrashSignal(int sig, siginfo_t* info, void* context);

// True if `a` is OnCrashSignal, installed with sigaction or put back by
// signal() (ngspice saves and restores handlers with signal(), which drops
// SA_SIGINFO; the handler shares storage with sa_sigaction).
bool IsOurs(const struct sigaction& a) {
  return reinterpret_cast<void*>(a.sa_sigaction) == reinterpret_cast<void*>(&OnCrashSignal);
}

void ChainToPrevious(int sig, siginfo_t* info, void* context) {
  const struct sigaction& prev = g_previous_action[sig];
  if (IsOurs(prev)) {  // never chain to ourselves
    signal(sig, SIG_DFL);
    if (info == nullptr || info->si_code <= 0) raise(sig);
    return;
  }
  if ((prev.sa_flags & SA_SIGINFO) && prev.sa_sigaction) {
    prev.sa_sigaction(sig, info, context);
    return;
  }
  if (!(prev.sa_flags & SA_SIGINFO) && prev.sa_handler != SIG_DFL && prev.sa_handler != SIG_IGN) {
    prev.sa_handler(sig);
    return;
  }
  // Default action: a fault re-executes the faulting instruction and now
  // kills the process as it would have without us; a sent signal is re-sent.
  signal(sig, SIG_DFL);
  if (info == nullptr || info->si_code <= 0) raise(sig);
}

void OnCrashSignal(int sig, siginfo_t* info, void* context) {
  if (CrashJump* jump = t_crash_jump) {
    t_crash_jump = nullptr;
    jump->signal = sig;
    siglongjmp(jump->env, 1);
  }
  ChainToPrevious(sig, info, context);
}

// Installs OnCrashSignal for the contained signals where someone (ngspice
// resets handlers) replaced it since the last call.
void EnsureCrashHandlers() {
  std::lock_guard<std::mutex> lock(g_crash_handler_mutex);
  for (int sig : kContainedSignals) {
    struct sigaction current;
    if (sigaction(sig, nullptr, &current) != 0) continue;
    if (IsOurs(current) && (current.sa_flags & SA_SIGINFO) && (current.sa_flags & SA_ONSTACK)) continue;
    if (!IsOurs(current)) g_previous_action[sig] = current;
    struct sigaction ours;
    std::memset(&ours, 0, sizeof ours);
    ours.sa_sigaction = &OnCrashSignal;
    ours.sa_flags = SA_SIGINFO | SA_ONSTACK;
    sigemptyset(&ours.sa_mask);
    sigaction(sig, &ours, nullptr);
  }
}

// An alternate signal stack for this thread (so a stack overflow inside
// ngspice can still be caught), unless the thread already has one.
class AlternateStack {
 public:
  AlternateStack() {
    stack_t current;
    if (sigaltstack(nullptr, &current) == 0 && !(current.ss_flags & SS_DISABLE)) return;
    // mmap'd, with an inaccessible guard page below it: a handler that
    // overflows faults instead of writing over the heap.
    const std::size_t page = std::size_t(sysconf(_SC_PAGESIZE));
    size_ = std::max<std::size_t>(std::size_t(SIGSTKSZ), 64 * 1024) + page;
    void* m = mmap(nullptr, size_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return;
    mprotect(m, page, PROT_NONE);
    stack_t ss;
    ss.ss_sp = static_cast<char*>(m) + page;
    ss.ss_size = size_ - page;
    ss.ss_flags = 0;
    if (sigaltstack(&ss, nullptr) != 0) {
      munmap(m, size_);
      return;
    }
    memory_ = m;
  }
  ~AlternateStack() {
    if (!memory_) return;
    stack_t ss;
    std::memset(&ss, 0, sizeof ss);
    ss.ss_flags = SS_DISABLE;
    if (sigaltstack(&ss, nullptr) == 0) munmap(memory_, size_);
  }

 private:
  void* memory_ = nullptr;
  std::size_t size_ = 0;
};

// Runs fn(arg); returns 0, or the contained signal that interrupted it.
// No object with a destructor lives in this frame across sigsetjmp.
int CallContained(void (*fn)(void*), void* arg) {
  static thread_local AlternateStack alternate_stack;
  (void)alternate_stack;
  EnsureCrashHandlers();
  CrashJump jump;
  CrashJump* const outer = t_crash_jump;
  if (sigsetjmp(jump.env, 1) != 0) {
    t_crash_jump = outer;
    return jump.signal;
  }
  t_crash_jump = &jump;
  fn(arg);
  t_crash_jump = outer;
  return 0;
}

template <typename F>
int Contained(F& f) {
  return CallContained([](void* p) { (*static_cast<F*>(p))(); }, &f);
}

const char* SignalName(int sig) {
  switch (sig) {
    case SIGSEGV: return "SIGSEGV, invalid memory access";
    case SIGBUS: return "SIGBUS, bus error";
    case SIGFPE: return "SIGFPE, arithmetic exception";
  }
  return "signal";
}

}  // namespace

// ---------------------------------------------------------------------------
// Engine::Impl
// ---------------------------------------------------------------------------
class Engine::Impl {
 public:
  explicit Impl(Options options) : options_(std::move(options)) {
    if (options_.library_path.empty()) {
      const std::string env = base::UserEnv("SEEDSIM_NGSPICE_LIB");
      options_.library_path = !env.empty() ? env : SEEDSIM_NGSPICE_SHARED_OBJECT;
    }
    if (!options_.private_copy) {
      std::lock_guard<std::mutex> lock(g_shared_library_mutex);
      if (g_shared_library_in_use)
        throw SpiceError(ErrorKind::kUsage,
                         "another Engine already uses the shared libngspice; use private_copy",
                         options_.library_path, {});
      g_shared_library_in_use = true;
    }
    try {
      Load();
    } catch (...) {
      ReleaseSharedClaim();
      throw;
    }
  }

  ~Impl() {
    Unload();
    ReleaseSharedClaim();
  }

  // --- library lifetime ----------------------------------------------------
  // The library copy and an empty ".spiceinit" live in a PrivateFolder
  // (mkdtemp, 0700, O_EXCL files); ngSpice_Init runs with that folder as its
  // working folder (RunInFolder), so it finds seedsim's empty .spiceinit and
  // never sources ./.spiceinit or ~/.spiceinit (spice/private_folder.h).
  void Load() {
    std::string path = options_.library_path;
    std::unique_ptr<PrivateFolder> folder;
    try {
      folder = std::make_unique<PrivateFolder>("seedsim-ngspice");
      folder->WriteFile(".spiceinit", "");
      if (options_.private_copy) path = folder->CopyFile("libngspice-copy.so", path);
    } catch (const std::system_error& e) {
      throw SpiceError(ErrorKind::kLoad, std::string("cannot copy libngspice: ") + e.what(), path, {});
    }
    dlerror();
    handle_ = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle_) {
      const char* why = dlerror();
      throw SpiceError(ErrorKind::kLoad, std::string("dlopen failed: ") + (why ? why : "?"),
                       options_.library_path, {});
    }
    Resolve(init_, "ngSpice_Init");
    Resolve(init_sync_, "ngSpice_Init_Sync");
    Resolve(command_, "ngSpice_Command");
    Resolve(circ_, "ngSpice_Circ");
    Resolve(cur_plot_, "ngSpice_CurPlot");
    Resolve(all_vecs_, "ngSpice_AllVecs");
    Resolve(get_vec_info_, "ngGet_Vec_Info");
    auto start = [this] {
      CNumericLocale c_locale;
      BeginCall();
      init_(&OnSendChar, &OnSendStat, &OnControlledExit, nullptr, nullptr, &OnBgThreadRunning, this);
      int ident = 0;
      init_sync_(&OnGetVsrcData, &OnGetIsrcData, &OnGetSyncData, &ident, this);
    };
    try {
      RunInFolder(folder->path(), start);
    } catch (const std::system_error& e) {
      // No working folder of its own (seccomp): start here only if there is no init file to run.
      const std::string init = UserInitFile();
      if (!init.empty()) {
        Unload();
        throw SpiceError(ErrorKind::kLoad, "ngspice would run the init file " + init + " (" + e.what() + "): refused",
                         options_.library_path, {});
      }
      start();
    }
    if (fatal_) {
      auto log = errors_;
      Unload();
      throw SpiceError(ErrorKind::kLoad, "ngspice failed to initialise", options_.library_path,
                       log);
    }
    loaded_path_ = options_.library_path;
    circuit_loaded_ = false;
  }

  void Unload() {
    if (handle_) dlclose(handle_);
    handle_ = nullptr;
    circuit_loaded_ = false;
  }

  void Reload() {
    Unload();
    ++reload_count_;
    Load();
  }

  template <typename F>
  void Resolve(F*& fn, const char* symbol) {
    fn = reinterpret_cast<F*>(dlsym(handle_, symbol));
    if (!fn) {
      Unload();
      throw SpiceError(ErrorKind::kLoad, std::string("symbol missing: ") + symbol,
                       options_.library_path, {});
    }
  }

  void ReleaseSharedClaim() {
    if (!options_.private_copy) {
      std::lock_guard<std::mutex> lock(g_shared_library_mutex);
      g_shared_library_in_use = false;
    }
  }

  // --- calls into ngspice ----------------------------------------------------
  void BeginCall() {
    log_.clear();
    errors_.clear();
    fatal_ = false;
  }

  // Runs one command; returns false if ngspice reported a fatal error.
  // Error lines are left in errors_ for the caller to classify.
  bool RawCommand(const std::string& cmd) {
    if (cmd.size() > kMaxCommandLength)
      throw SpiceError(ErrorKind::kCommandTooLong,
                       "command of " + std::to_string(cmd.size()) + " characters exceeds " +
                           std::to_string(kMaxCommandLength),
                       cmd.substr(0, 120) + "...", {});
    CheckNotCrashed(cmd);
    std::vector<char> buf(cmd.begin(), cmd.end());
    buf.push_back('\0');
    int sig = 0;
    {
      CNumericLocale c_locale;
      auto call = [this, &buf] { command_(buf.data()); };
      sig = Contained(call);
    }
    if (sig != 0) HandleCrash(sig, cmd);
    return !fatal_;
  }

  // --- crashes (engine.h, "Crash containment") -------------------------------
  void CheckNotCrashed(const std::string& context) const {
    if (dead_)
      throw SpiceError(ErrorKind::kCrash,
                       "this engine is unusable: ngspice crashed earlier and the shared library (private_copy "
                       "off) cannot be replaced",
                       context, {});
  }

  // After a contained crash: abandon the copy (never dlclose a library that
  // crashed: its destructors would run on its damaged state), load a fresh
  // one and the circuit again, then throw kCrash.
  [[noreturn]] void HandleCrash(int sig, const std::string& context) {
    in_analysis_ = false;
    auto log = errors_;
    if (log.empty()) log = TailOfLog();
    const std::string netlist = netlist_name_.empty() ? "" : " on netlist " + netlist_name_;
    std::string what = std::string("ngspice crashed (") + SignalName(sig) + ") running `" +
                       context.substr(0, 120) + "`" + netlist + "; ";
    handle_ = nullptr;  // abandoned, not unloaded
    circuit_loaded_ = false;
    ++crash_count_;
    if (!options_.private_copy) {
      dead_ = true;
      throw SpiceError(ErrorKind::kCrash, what + "the engine is unusable (shared library)", context, log);
    }
    try {
      ++reload_count_;
      Load();
    } catch (const SpiceError& e) {
      dead_ = true;
      throw SpiceError(ErrorKind::kCrash, what + "no fresh copy of libngspice: " + e.what(), context, log);
    }
    const std::vector<std::string> lines = netlist_;
    const std::string name = netlist_name_;
    netlist_.clear();
    if (!lines.empty()) {
      try {
        pending_name_ = name;
        LoadCircuitLines(lines);
      } catch (const SpiceError&) {
        netlist_.clear();  // the engine stays usable without it
      }
    }
    throw SpiceError(ErrorKind::kCrash, what + "that copy of libngspice was discarded and a fresh one loaded",
                     context, log);
  }

  // After a fatal error: reload, reload the circuit if we had one, then throw.
  [[noreturn]] void HandleFatal(const std::string& context) {
    auto log = errors_;
    if (log.empty()) log = TailOfLog();
    const bool had_circuit = !netlist_.empty();
    Reload();
    if (had_circuit) {
      try {
        LoadCircuitLines(netlist_);
      } catch (const SpiceError&) {
        netlist_.clear();  // keep the engine usable even if the old netlist no longer loads
      }
    }
    throw SpiceError(ErrorKind::kFatal, "ngspice aborted (ControlledExit); library reloaded",
                     context, log);
  }

  std::vector<std::string> TailOfLog() const {
    std::vector<std::string> tail;
    const std::size_t from = log_.size() > 8 ? log_.size() - 8 : 0;
    for (std::size_t i = from; i < log_.size(); ++i) tail.push_back(log_[i]);
    return tail;
  }

  // Classifies ngspice's stderr lines seen during a call. Returns the error
  // kind, or nullopt-like false when nothing is wrong.
  bool Classify(ErrorKind* kind, std::string* first_line) const {
    bool found = false;
    ErrorKind best = ErrorKind::kParse;
    int best_rank = -1;
    for (const auto& line : errors_) {
      const std::string l = Lower(line);
      int rank = -1;
      ErrorKind k = ErrorKind::kParse;
      if (Contains(l, "no data saved")) {
        k = ErrorKind::kUsage;  // a `save` list naming nothing that exists
        rank = 4;
      } else if (Contains(l, "timestep too small") || Contains(l, "time step too small") ||
          Contains(l, "no convergence") || Contains(l, "iteration limit") ||
          Contains(l, "gmin stepping failed") || Contains(l, "source stepping failed") ||
          Contains(l, "singular matrix") || Contains(l, "transient op failed") ||
          Contains(l, "dc solution failed") || Contains(l, "op failed")) {
        k = ErrorKind::kConvergence;
        rank = 3;
      } else if (Contains(l, "unable to find definition of model") ||
                 Contains(l, "could not find a valid modelname") ||
                 Contains(l, "unknown model") || Contains(l, "unknown subckt") ||
                 (Contains(l, "model") && Contains(l, "not found")) ||
                 (Contains(l, "subcircuit") && Contains(l, "not found"))) {
        k = ErrorKind::kUnknownModel;
        rank = 2;
      } else if (Contains(l, "error") || Contains(l, "unknown") || Contains(l, "illegal") ||
                 Contains(l, "cannot") || Contains(l, "can't") || Contains(l, "not parsed") ||
                 Contains(l, "aborted") || Contains(l, "no such")) {
        k = ErrorKind::kParse;
        rank = 1;
      }
      if (rank > best_rank) {
        best_rank = rank;
        best = k;
        *first_line = line;
        found = rank >= 0;
      }
    }
    *kind = best;
    return found;
  }

  // Sends a command and throws a typed error on any reported problem.
  void CheckedCommand(const std::string& cmd, ErrorKind default_kind = ErrorKind::kParse) {
    BeginCall();
    if (!RawCommand(cmd)) HandleFatal(cmd);
    ErrorKind kind;
    std::string line;
    if (Classify(&kind, &line)) {
      if (kind == ErrorKind::kParse) kind = default_kind;
      throw SpiceError(kind, line, cmd, errors_);
    }
  }

  // --- circuits --------------------------------------------------------------
  void RemoveCircuit() {
    if (!circuit_loaded_) return;
    BeginCall();
    if (!RawCommand("destroy all")) HandleFatal("destroy all");
    if (!RawCommand("remcirc")) HandleFatal("remcirc");
    circuit_loaded_ = false;
  }

  void LoadCircuitLines(const std::vector<std::string>& lines_in) {
    RemoveCircuit();
    std::vector<std::string> lines = lines_in;
    if (lines.empty()) throw SpiceError(ErrorKind::kUsage, "empty netlist", "", {});
    netlist_name_ = pending_name_.empty() ? "'" + lines[0].substr(0, 80) + "'" : pending_name_;
    pending_name_.clear();
    bool has_end = false;
    for (auto it = lines.rbegin(); it != lines.rend(); ++it) {
      std::string l = Lower(*it);
      l.erase(0, l.find_first_not_of(" \t"));
      if (l.empty()) continue;
      has_end = l.rfind(".end", 0) == 0 && (l.size() == 4 || std::isspace((unsigned char)l[4]));
      break;
    }
    if (!has_end) lines.push_back(".end");
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const std::string& l = lines[i];
      if (l.size() > kMaxCommandLength)
        throw SpiceError(ErrorKind::kCommandTooLong,
                         "netlist line of " + std::to_string(l.size()) + " characters",
                         "line " + std::to_string(i + 1) + ": " + l.substr(0, 120), {});
      if (i > 0 && !ExternalSourceProblem(l).empty())
        throw SpiceError(ErrorKind::kParse, ExternalSourceProblem(l), "line " + std::to_string(i + 1) + ": " + l, {});
    }
    std::vector<char*> ptrs;
    std::vector<std::vector<char>> storage(lines.size());
    for (std::size_t i = 0; i < lines.size(); ++i) {
      storage[i].assign(lines[i].begin(), lines[i].end());
      storage[i].push_back('\0');
      ptrs.push_back(storage[i].data());
    }
    ptrs.push_back(nullptr);
    CheckNotCrashed("load netlist");
    BeginCall();
    int sig = 0;
    {
      CNumericLocale c_locale;
      auto call = [this, &ptrs] { circ_(ptrs.data()); };
      sig = Contained(call);
    }
    if (sig != 0) {
      netlist_.clear();  // a netlist that crashed ngspice is not loaded again
      HandleCrash(sig, "loading the netlist (" + std::to_string(lines.size()) + " lines)");
    }
    if (fatal_) {
      netlist_.clear();
      HandleFatal(FindOffendingLine(lines));
    }
    ErrorKind kind;
    std::string line;
    const bool bad = Classify(&kind, &line);
    // ngspice may accept a broken netlist without saying "error" but then has
    // no circuit: ask for the circuit list.
    circuit_loaded_ = true;
    if (bad) {
      auto errors = errors_;
      RemoveCircuitQuietly();
      std::string where;
      for (const auto& e : errors)
        if (Lower(e).find("line ") != std::string::npos && (where = FindOffendingLine(lines, e), !where.empty()))
          break;
      if (where.empty()) where = FindOffendingLine(lines, line);
      throw SpiceError(kind, line, where, errors);
    }
    netlist_ = lines_in;
  }

  void RemoveCircuitQuietly() {
    try {
      RemoveCircuit();
    } catch (const SpiceError&) {
    }
    circuit_loaded_ = false;
  }

  // True for a voltage-source line like "Vx a b dc 1 external".

  // Finds the netlist line an error message refers to: ngspice quotes the
  // line or names a token of it; fall back to "line N" when it gives one.
  static std::string FindOffendingLine(const std::vector<std::string>& lines,
                                       const std::string& message = {}) {
    const std::string msg = Lower(message);
    // "line 3" style references
    auto pos = msg.find("line ");
    if (pos != std::string::npos) {
      int n = std::atoi(msg.c_str() + pos + 5);
      if (n >= 1 && std::size_t(n) <= lines.size())
        return "line " + std::to_string(n) + ": " + lines[std::size_t(n) - 1];
    }
    // a quoted or named token: pick the longest token of a line found in the message
    std::size_t best_len = 0;
    std::string best;
    for (std::size_t i = 1; i < lines.size(); ++i) {
      const std::string l = Lower(lines[i]);
      std::istringstream tokens(l);
      std::string tok;
      while (tokens >> tok) {
        if (tok.size() < 2 || tok.size() <= best_len) continue;
        if (msg.find(tok) != std::string::npos) {
          best_len = tok.size();
          best = "line " + std::to_string(i + 1) + ": " + lines[i];
        }
      }
    }
    return best;
  }

  // --- analyses --------------------------------------------------------------
  AnalysisResult Analyse(const std::string& analysis_cmd, const std::vector<std::string>& save) {
    if (!circuit_loaded_) throw SpiceError(ErrorKind::kUsage, "no circuit loaded", analysis_cmd, {});
    // Saves: clear old ones, then add the wanted ones in commands under the limit.
    BeginCall();
    if (!RawCommand("destroy all")) HandleFatal("destroy all");
    if (!RawCommand("delete all")) HandleFatal("delete all");
    if (!save.empty()) {
      std::string cmd = "save";
      for (const auto& s : save) {
        if (cmd.size() + 1 + s.size() > kMaxCommandLength) {
          CheckedCommand(cmd);
          cmd = "save";
        }
        cmd += " " + s;
      }
      CheckedCommand(cmd);
    }
    // Run, with the wall-clock watchdog armed.
    BeginCall();
    run_started_ = std::chrono::steady_clock::now();
    in_analysis_ = true;
    timed_out_ = false;
    sync_calls_ = 0;
    for (auto& src : sources_) src.limiter.Restart(0.0);
    source_by_name_ptr_.clear();
    const bool ok = RawCommand(analysis_cmd);
    in_analysis_ = false;
    if (!ok) HandleFatal(analysis_cmd);
    if (timed_out_)
      throw SpiceError(ErrorKind::kTimeout,
                       "analysis exceeded " + Num(options_.max_wall_s) + " s of wall time",
                       analysis_cmd, errors_);
    ErrorKind kind;
    std::string line;
    if (Classify(&kind, &line)) {
      if (kind == ErrorKind::kParse) {
        // An error during the run that is not a convergence message is still
        // a failed run; report what ngspice said.
      }
      throw SpiceError(kind, line, analysis_cmd, errors_);
    }
    AnalysisResult result = CopyCurrentPlot();
    result.log = log_;
    if (result.vectors.empty())
      throw SpiceError(ErrorKind::kConvergence, "analysis produced no data", analysis_cmd, log_);
    // Check that each requested vector arrived (ngspice silently ignores
    // unknown names in `save`).
    for (const auto& s : save)
      if (!result.has(s))
        throw SpiceError(ErrorKind::kUsage, "requested vector '" + s + "' was not produced",
                         analysis_cmd, log_);
    // ngspice's copy of this run stays loaded, so commands such as
    // `write run.raw` work on it; the next analysis destroys it first (plots
    // left behind would make memory and run time grow).
    return result;
  }

  AnalysisResult CopyCurrentPlot() {
    AnalysisResult result;
    CNumericLocale c_locale;
    const char* plot = cur_plot_();
    if (!plot) return result;
    result.plot = plot;
    std::vector<char> plot_name(result.plot.begin(), result.plot.end());
    plot_name.push_back('\0');
    char** names = all_vecs_(plot_name.data());
    if (!names) return result;
    std::vector<std::string> list;
    for (char** p = names; *p; ++p) list.emplace_back(*p);
    for (const auto& name : list) {
      std::string full = result.plot + "." + name;
      std::vector<char> buf(full.begin(), full.end());
      buf.push_back('\0');
      pvector_info info = get_vec_info_(buf.data());
      if (!info) continue;
      Vector v;
      v.name = name;
      switch (info->v_type) {
        case 1: v.unit = "s"; break;
        case 2: v.unit = "Hz"; break;
        case 3: v.unit = "V"; break;
        case 4: v.unit = "A"; break;
        default: v.unit = ""; break;
      }
      const int n = info->v_length;
      if (info->v_realdata) {
        v.real.assign(info->v_realdata, info->v_realdata + n);
      } else if (info->v_compdata) {
        v.is_complex = true;
        v.complex.resize(std::size_t(n));
        for (int i = 0; i < n; ++i)
          v.complex[std::size_t(i)] = {info->v_compdata[i].cx_real, info->v_compdata[i].cx_imag};
      }
      // ngspice stores the AC frequency scale as complex numbers with zero
      // imaginary part; hand it out as the real axis it is.
      if (v.is_complex && Lower(v.name) == "frequency") {
        v.real.reserve(v.complex.size());
        for (const auto& c : v.complex) v.real.push_back(c.real());
        v.complex.clear();
        v.is_complex = false;
      }
      result.vectors.push_back(std::move(v));
    }
    // Scale first: ngspice lists it among the others.
    auto is_scale = [](const Vector& v) {
      const std::string n = Lower(v.name);
      return n == "time" || n == "frequency" || n == "v-sweep" || n == "i-sweep" ||
             n == "temp-sweep" || n == "res-sweep";
    };
    std::stable_partition(result.vectors.begin(), result.vectors.end(), is_scale);
    return result;
  }

  // --- callbacks (called by ngspice on the calling thread) -------------------
  static int OnSendChar(char* text, int, void* user) {
    auto* self = static_cast<Impl*>(user);
    std::string line = text ? text : "";
    if (self->options_.echo) log::Debug("[ngspice] " + line);
    if (line.rfind("stderr ", 0) == 0) {
      std::string msg = line.substr(7);
      self->log_.push_back(msg);
      // Some ngspice notes go to stderr without being errors.
      const std::string l = Lower(msg);
      const bool benign = Contains(l, "warning") || Contains(l, "note:") ||
                          Contains(l, "using spinit") || l.find_first_not_of(" \t") == std::string::npos;
      if (!benign) self->errors_.push_back(msg);
    } else if (line.rfind("stdout ", 0) == 0) {
      self->log_.push_back(line.substr(7));
    } else {
      self->log_.push_back(line);
    }
    if (self->log_.size() > 10000) self->log_.erase(self->log_.begin(), self->log_.begin() + 5000);
    return 0;
  }
  static int OnSendStat(char*, int, void*) { return 0; }
  static int OnControlledExit(int status, NG_BOOL immediate, NG_BOOL quit, int, void* user) {
    auto* self = static_cast<Impl*>(user);
    self->fatal_ = true;
    self->errors_.push_back("ControlledExit(status=" + std::to_string(status) +
                            (quit ? ", quit" : "") + (immediate ? ", immediate" : "") + ")");
    return 0;
  }
  static int OnBgThreadRunning(NG_BOOL, int, void*) { return 0; }

  // The source called `name`, or null. ngspice asks for every EXTERNAL source
  // at every Newton iteration with the instance's own name string, so the
  // pointer is remembered (per analysis) and the comparison, without an
  // allocation, is only made on a pointer not seen yet.
  const ExternalSource* FindSource(const char* name) {
    if (!name) return nullptr;
    for (const auto& [ptr, index] : source_by_name_ptr_)
      if (ptr == name) return &sources_[index];
    for (std::size_t i = 0; i < sources_.size(); ++i)
      if (strcasecmp(sources_[i].name.c_str(), name) == 0) {
        source_by_name_ptr_.emplace_back(name, i);
        return &sources_[i];
      }
    return nullptr;
  }

  static int OnGetVsrcData(double* value, double t_s, char* name, int, void* user) {
    auto* self = static_cast<Impl*>(user);
    if (const ExternalSource* src = self->FindSource(name)) {
      if (self->timed_out_) {
        // Watchdog fired: alternate wildly so Newton cannot converge and
        // ngspice ends the run with "timestep too small".
        self->poison_sign_ = -self->poison_sign_;
        *value = 1e9 * self->poison_sign_;
        return 0;
      }
      *value = src->waveform().At(t_s);
      return 0;
    }
    // Unknown source: hold it at zero and record the problem as an error so
    // the analysis fails with a clear message instead of a silent zero.
    self->errors_.push_back(std::string("no waveform set for EXTERNAL source ") + (name ? name : "?"));
    *value = 0.0;
    return 0;
  }
  static int OnGetIsrcData(double* value, double, char* name, int, void* user) {
    auto* self = static_cast<Impl*>(user);
    self->errors_.push_back(std::string("EXTERNAL current sources are not supported: ") +
                            (name ? name : "?"));
    *value = 0.0;
    return 0;
  }
  static int OnGetSyncData(double t_s, double* delta_s, double, int redostep, int, int location,
                           void* user) {
    auto* self = static_cast<Impl*>(user);
    if (self->in_analysis_ && (++self->sync_calls_ & 255) == 0 && !self->timed_out_) {
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - self->run_started_).count();
      if (wall > self->options_.max_wall_s) self->timed_out_ = true;
    }
    if (self->timed_out_) {
      *delta_s = std::min(*delta_s, 1e-18);
      return redostep ? 1 : 0;
    }
    if (self->options_.external_step_rel_tol > 0.0) {
      double limit = *delta_s;
      // location 0: a new step starts at t_s (the last accepted time). The
      // filtered limiter books accepted steps, so it only acts there.
      for (auto& src : self->sources_) {
        if (src.limiter.filtered() && location != 0) continue;
        limit = std::min(limit, src.limiter.Limit(t_s, limit));
      }
      if (limit < *delta_s && limit > 0.0) *delta_s = limit;
    }
    if (self->schedule_) {
      const double limit = ScheduleLimit(*self->schedule_, t_s, *delta_s);
      if (limit < *delta_s && limit > 0.0) *delta_s = limit;
    }
    return 0;
  }

  // The longest step from t_s, at most proposed_s, that the schedule allows
  // (TranSpec::fine_windows, land_on_s). Times within kReached of a target
  // count as reached, so rounding never leaves a sliver of a step.
  static double ScheduleLimit(const TranSpec& s, double t_s, double proposed_s) {
    const double kReached = 1e-12 + 1e-9 * std::max(s.fine_max_step_s, 1e-9);
    double limit = proposed_s;
    const auto w = std::lower_bound(s.fine_windows.begin(), s.fine_windows.end(), t_s,
                                    [](const TranSpec::Window& win, double t) { return win.to_s <= t; });
    if (w != s.fine_windows.end()) {
      if (w->from_s <= t_s + kReached) {
        limit = std::min(limit, s.fine_max_step_s);  // inside the window
      } else {
        limit = std::min(limit, w->from_s - t_s);  // land on its start
      }
    }
    const auto land = std::upper_bound(s.land_on_s.begin(), s.land_on_s.end(), t_s + kReached);
    if (land != s.land_on_s.end()) limit = std::min(limit, *land - t_s);
    return limit;
  }

  // --- state -----------------------------------------------------------------
  Options options_;
  void* handle_ = nullptr;
  std::string loaded_path_;
  int reload_count_ = 0;
  int crash_count_ = 0;
  bool dead_ = false;          // crashed with no fresh copy possible
  std::string netlist_name_;   // for messages: the netlist's file, or its title line
  std::string pending_name_;   // the file LoadCircuitFile is about to load

  decltype(&ngSpice_Init) init_ = nullptr;
  decltype(&ngSpice_Init_Sync) init_sync_ = nullptr;
  decltype(&ngSpice_Command) command_ = nullptr;
  decltype(&ngSpice_Circ) circ_ = nullptr;
  decltype(&ngSpice_CurPlot) cur_plot_ = nullptr;
  decltype(&ngSpice_AllVecs) all_vecs_ = nullptr;
  decltype(&ngGet_Vec_Info) get_vec_info_ = nullptr;

  std::vector<std::string> netlist_;
  bool circuit_loaded_ = false;
  std::vector<ExternalSource> sources_;
  // FindSource's memory: ngspice's name pointer -> index into sources_.
  // Cleared whenever sources_ changes and at the start of every analysis.
  std::vector<std::pair<const char*, std::size_t>> source_by_name_ptr_;

  std::vector<std::string> log_;
  std::vector<std::string> errors_;
  bool fatal_ = false;

  bool in_analysis_ = false;
  bool timed_out_ = false;
  double poison_sign_ = 1.0;
  unsigned long sync_calls_ = 0;
  std::chrono::steady_clock::time_point run_started_;
  const TranSpec* schedule_ = nullptr;  // the running transient's step schedule, if any
  long accepted_steps_ = 0;
};

// ---------------------------------------------------------------------------
// Engine
// ---------------------------------------------------------------------------
Engine::Engine() : Engine(Options{}) {}
Engine::Engine(Options options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Engine::~Engine() = default;

void Engine::LoadCircuit(const std::vector<std::string>& lines) { impl_->LoadCircuitLines(lines); }

// For the program's own (trusted) files: seedsim reads the file and its
// includes (anywhere) under the line rules of spice/netlist_reader.h and hands
// ngspice lines; untrusted netlists go through ExpandNetlist with confining
// roots (circuit/netlist_check.h) and LoadCircuit.
void Engine::LoadCircuitFile(const std::string& path, const std::vector<std::string>& extra_lines) {
  std::vector<std::string> lines;
  try {
    lines = ExpandNetlist(fs::absolute(path).string(), {"/"}).lines;
  } catch (const NetlistProblem& e) {
    throw SpiceError(ErrorKind::kParse, e.what(), path, {});
  }
  lines.insert(lines.end(), extra_lines.begin(), extra_lines.end());  // before the .end the engine adds
  impl_->pending_name_ = path;
  impl_->LoadCircuitLines(lines);
}

void Engine::SetExternalSource(const std::string& name, Waveform waveform) {
  ExternalSource src;
  src.name = Lower(name);
  src.limiter = StepLimiter(std::move(waveform), impl_->options_.external_step_rel_tol,
                            impl_->options_.external_filter_tau_s);
  bool replaced = false;
  for (auto& s : impl_->sources_)
    if (s.name == src.name) {
      s = std::move(src);
      replaced = true;
      break;
    }
  if (!replaced) impl_->sources_.push_back(std::move(src));
  impl_->source_by_name_ptr_.clear();
  if (impl_->options_.external_shared_tolerance) {
    double range = 0.0;
    for (const auto& s : impl_->sources_) range = std::max(range, s.limiter.range());
    if (range > 0.0)
      for (auto& s : impl_->sources_) s.limiter.set_tolerance(impl_->options_.external_step_rel_tol * range);
  }
}

void Engine::SetExternalStepRelTol(double rel_tol) { impl_->options_.external_step_rel_tol = rel_tol; }
void Engine::SetExternalFilterTau(double tau_s) { impl_->options_.external_filter_tau_s = tau_s; }

void Engine::ClearExternalSources() {
  impl_->sources_.clear();
  impl_->source_by_name_ptr_.clear();
}

// Names pasted into alter/altermod/alterparam must stay names: letters,
// digits and `_ . # : @ [ ] -` only (no spaces, ';', backticks, quotes,
// newlines or other characters the command parser gives a meaning), and the
// value must be finite. Refused as kUsage before anything reaches ngspice.
namespace {
void CheckAlterToken(const std::string& what, const std::string& token, const std::string& command) {
  bool ok = !token.empty() && token.size() <= 256;
  for (char ch : token) {
    const unsigned char c = static_cast<unsigned char>(ch);
    ok = ok && (std::isalnum(c) || c == '_' || c == '.' || c == '#' || c == ':' || c == '@' || c == '[' || c == ']' ||
                c == '-');
  }
  if (!ok)
    throw SpiceError(ErrorKind::kUsage, "refused " + what + " name: only letters, digits and _.#:@[]- are allowed",
                     command.substr(0, 120), {});
}
void CheckAlterValue(double value, const std::string& command) {
  if (!std::isfinite(value))
    throw SpiceError(ErrorKind::kUsage, "refused a non-finite alter value", command.substr(0, 120), {});
}
// `alter` of an EXTERNAL source crashes libngspice 39.3 (SIGSEGV): refused.
// A device matches by its name or its last dotted part ("v.xchain.vsens1").
void CheckNotExternal(const std::vector<std::string>& netlist, const std::string& device, const std::string& command) {
  // "@vx[dc]" names vx too (and crashes libngspice 39.3 like "vx").
  std::string d = Lower(device);
  if (!d.empty() && d[0] == '@') d = d.substr(1, d.find('[') == std::string::npos ? std::string::npos : d.find('[') - 1);
  const std::string leaf = d.substr(d.rfind('.') + 1);
  for (const std::string& name : ExternalSourceNames(netlist))
    if (d == name || leaf == name)
      throw SpiceError(ErrorKind::kUsage, "refused: '" + device + "' is an EXTERNAL source fed by seedsim and cannot be altered",
                       command.substr(0, 120), {});
}
}  // namespace

void Engine::Alter(const std::string& device, const std::string& param, double value) {
  CheckAlterToken("device", device, "alter " + device);
  CheckAlterToken("parameter", param, "alter " + device + " " + param);
  CheckAlterValue(value, "alter " + device + " " + param);
  CheckNotExternal(impl_->netlist_, device, "alter " + device + " " + param);
  impl_->CheckedCommand("alter " + device + " " + param + " = " + Num(value), ErrorKind::kUsage);
}
void Engine::Alter(const std::string& device, double value) {
  CheckAlterToken("device", device, "alter " + device);
  CheckAlterValue(value, "alter " + device);
  CheckNotExternal(impl_->netlist_, device, "alter " + device);
  impl_->CheckedCommand("alter " + device + " = " + Num(value), ErrorKind::kUsage);
}
void Engine::AlterModel(const std::string& model, const std::string& param, double value) {
  CheckAlterToken("model", model, "altermod " + model);
  CheckAlterToken("parameter", param, "altermod " + model + " " + param);
  CheckAlterValue(value, "altermod " + model + " " + param);
  impl_->CheckedCommand("altermod " + model + " " + param + " = " + Num(value), ErrorKind::kUsage);
}
void Engine::AlterParam(const std::string& name, double value) {
  // "param" or "subckt param": at most two tokens separated by one space.
  const std::size_t space = name.find(' ');
  CheckAlterToken("parameter", name.substr(0, space), "alterparam " + name);
  if (space != std::string::npos) CheckAlterToken("parameter", name.substr(space + 1), "alterparam " + name);
  CheckAlterValue(value, "alterparam " + name);
  impl_->CheckedCommand("alterparam " + name + " = " + Num(value), ErrorKind::kUsage);
  impl_->CheckedCommand("reset", ErrorKind::kUsage);
}

AnalysisResult Engine::Op(const std::vector<std::string>& save) { return impl_->Analyse("op", save); }

AnalysisResult Engine::Dc(const DcSpec& s, const std::vector<std::string>& save) {
  if (s.source.empty() || s.step == 0.0)
    throw SpiceError(ErrorKind::kUsage, "dc sweep needs a source and a non-zero step", "", {});
  return impl_->Analyse("dc " + s.source + " " + Num(s.start) + " " + Num(s.stop) + " " + Num(s.step),
                        save);
}

AnalysisResult Engine::Ac(const AcSpec& s, const std::vector<std::string>& save) {
  const std::string sweep = Lower(s.sweep);
  // One linear point may be at any f >= 0, DC included (`ac lin 1 0 0`: the
  // small-signal DC gain, capacitors open).
  const bool single = sweep == "lin" && s.points == 1 && s.fstart_hz >= 0.0 && s.fstop_hz == s.fstart_hz;
  if ((sweep != "dec" && sweep != "oct" && sweep != "lin") || s.points < 1 ||
      (!single && (!(s.fstart_hz > 0.0) || !(s.fstop_hz > s.fstart_hz))))
    throw SpiceError(ErrorKind::kUsage,
                     "bad ac sweep (dec|oct|lin, points >= 1, 0 < fstart < fstop; or lin 1 f f with f >= 0)", sweep, {});
  return impl_->Analyse("ac " + sweep + " " + std::to_string(s.points) + " " + Num(s.fstart_hz) + " " +
                            Num(s.fstop_hz),
                        save);
}

AnalysisResult Engine::Tran(const TranSpec& s, const std::vector<std::string>& save) {
  if (!(s.tstep_s > 0.0) || !(s.tstop_s > s.tstart_s) || s.tstart_s < 0.0 || s.tmax_s < 0.0)
    throw SpiceError(ErrorKind::kUsage, "bad tran spec (tstep > 0, 0 <= tstart < tstop, tmax >= 0)",
                     "", {});
  std::string cmd = "tran " + Num(s.tstep_s) + " " + Num(s.tstop_s) + " " + Num(s.tstart_s);
  if (s.tmax_s > 0.0) cmd += " " + Num(s.tmax_s);
  if (s.uic) cmd += " uic";
  const bool scheduled = !s.fine_windows.empty() || !s.land_on_s.empty();
  if (scheduled) {
    bool ok = s.fine_windows.empty() || s.fine_max_step_s > 0.0;
    for (std::size_t i = 0; i < s.fine_windows.size(); ++i)
      ok = ok && s.fine_windows[i].from_s < s.fine_windows[i].to_s &&
           (i == 0 || s.fine_windows[i - 1].to_s <= s.fine_windows[i].from_s);
    ok = ok && std::is_sorted(s.land_on_s.begin(), s.land_on_s.end());
    if (!ok)
      throw SpiceError(ErrorKind::kUsage, "bad step schedule (sorted disjoint windows, fine_max_step_s > 0, sorted land_on_s)",
                       cmd, {});
  }
  struct ScheduleScope {
    const TranSpec*& slot;
    ~ScheduleScope() { slot = nullptr; }
  } scope{impl_->schedule_};
  impl_->schedule_ = scheduled ? &s : nullptr;
  AnalysisResult r = impl_->Analyse(cmd, save);
  impl_->accepted_steps_ = r.vectors.empty() ? 0 : long(r.vectors.front().size());
  return r;
}

void Engine::Command(const std::string& command) { impl_->CheckedCommand(command); }

double Engine::DeviceParameter(const std::string& device, const std::string& param) {
  auto plain = [](const std::string& name) {
    return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
      return std::isalnum((unsigned char)c) || c == '.' || c == '_' || c == '#';
    });
  };
  if (!plain(device) || !plain(param))
    throw SpiceError(ErrorKind::kUsage, "device or parameter name with characters other than [A-Za-z0-9._#]",
                     device + "[" + param + "]", {});
  const std::string expr = "@" + Lower(device) + "[" + Lower(param) + "]";
  try {
    impl_->CheckedCommand("print " + expr, ErrorKind::kUsage);
  } catch (const SpiceError& e) {
    throw SpiceError(ErrorKind::kUsage, "no parameter " + param + " of device " + device, expr, e.log());
  }
  for (auto it = impl_->log_.rbegin(); it != impl_->log_.rend(); ++it) {
    const std::string line = Lower(*it);
    const auto eq = line.find('=');
    if (eq == std::string::npos || line.find(expr) == std::string::npos) continue;
    char* end = nullptr;
    const std::string rest = line.substr(eq + 1);
    const double v = std::strtod(rest.c_str(), &end);
    if (end != rest.c_str() && std::isfinite(v)) return v;
  }
  throw SpiceError(ErrorKind::kUsage, "no parameter " + param + " of device " + device, expr, impl_->log_);
}

const std::vector<std::string>& Engine::last_log() const { return impl_->log_; }
int Engine::reload_count() const { return impl_->reload_count_; }
int Engine::crash_count() const { return impl_->crash_count_; }
long Engine::accepted_steps() const { return impl_->accepted_steps_; }
const std::string& Engine::loaded_library() const { return impl_->loaded_path_; }

}  // namespace seedsim::spice
