// seedsim::spice::Engine — one ngspice simulator behind a small, typed C++ API.
//
// The engine loads libngspice with dlopen. By default every engine loads its
// own private copy of the shared object (a renamed temporary copy), because
// libngspice keeps all simulator state in globals: one copy = one simulator.
//
// Thread-safety: an Engine is NOT thread-safe; use it from one thread at a
// time. Different Engine objects with private copies may run concurrently in
// different threads (each owns a separate copy of the library). With
// Options::private_copy = false all engines in the process share the system
// library: then only one may exist at a time (enforced).
//
// Failure model: libngspice return codes are not trusted. The engine reads
// ngspice's own messages and raises a typed SpiceError. After a fatal error
// (ngspice's ControlledExit) the engine unloads and reloads the library by
// itself, so the object stays usable; the circuit must then be loaded again
// (Engine::LoadCircuit), which the engine does automatically if it can.
//
// Crash containment: every call into libngspice runs under a guard. A
// SIGSEGV, SIGBUS or SIGFPE raised on the calling thread while ngspice runs
// (stack overflows included: the handler runs on an alternate signal stack)
// jumps back out of the library and throws SpiceError(kCrash) naming the
// command and the netlist. The crashed copy is abandoned, never called or
// unloaded again (its memory is leaked on purpose), and a fresh private copy
// is loaded, with the circuit, so the engine stays usable. With
// Options::private_copy = false there is no fresh copy: every later call
// throws kCrash. Not contained: SIGABRT (glibc's heap-corruption abort may
// hold allocator locks) and damage ngspice did to memory outside its own
// copy before it crashed; a crash is a bug to vet away before ngspice (the
// netlist reader), not a supported outcome. Signals on other threads, or
// outside a call into ngspice, go to the previous handler (default: the
// process dies as before).
#pragma once

#include <complex>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace seedsim::spice {

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------
enum class ErrorKind {
  kParse,            // netlist syntax / unknown device / bad value
  kUnknownModel,     // a model or subcircuit referenced but not defined
  kConvergence,      // no DC convergence, "timestep too small", iteration limit
  kFatal,            // ngspice called ControlledExit; library was reloaded
  kCrash,            // ngspice crashed (SIGSEGV/SIGBUS/SIGFPE inside the library); copy discarded
  kCommandTooLong,   // a command exceeds ngspice's 1023-character limit
  kTimeout,          // the analysis exceeded Options::max_wall_s
  kUsage,            // misuse of the API (no circuit, unknown vector, ...)
  kLoad,             // libngspice could not be loaded
};

const char* ErrorKindName(ErrorKind kind);

// Every failure raised by the engine. `context()` is the offending netlist
// line or command; `log()` holds ngspice's error lines seen during the call.
class SpiceError : public std::runtime_error {
 public:
  SpiceError(ErrorKind kind, std::string message, std::string context,
             std::vector<std::string> log);
  ErrorKind kind() const { return kind_; }
  const std::string& context() const { return context_; }
  const std::vector<std::string>& log() const { return log_; }

 private:
  ErrorKind kind_;
  std::string context_;
  std::vector<std::string> log_;
};

// ---------------------------------------------------------------------------
// Inputs and results
// ---------------------------------------------------------------------------

// A sampled waveform for an EXTERNAL voltage source: value_i at
// t = t0_s + i * dt_s, linearly interpolated between samples and held
// constant outside [t0_s, t_end]. Units of `values` are volts.
struct Waveform {
  double t0_s = 0.0;
  double dt_s = 0.0;
  std::vector<double> values;

  double end_s() const { return t0_s + dt_s * (values.empty() ? 0.0 : double(values.size() - 1)); }
  // Linear interpolation at time t_s (clamped at both ends).
  double At(double t_s) const;
};

// One result vector, copied out of ngspice (owned by the caller).
struct Vector {
  std::string name;   // ngspice name as saved, e.g. "v(out)", "time", "frequency"
  std::string unit;   // "s", "Hz", "V", "A" or "" when ngspice gives no type
  std::vector<double> real;                  // filled when !is_complex
  std::vector<std::complex<double>> complex; // filled when is_complex
  bool is_complex = false;
  std::size_t size() const { return is_complex ? complex.size() : real.size(); }
};

struct AnalysisResult {
  std::string plot;             // ngspice plot name, e.g. "tran1"
  std::vector<Vector> vectors;  // scale vector first ("time", "frequency", sweep)
  std::vector<std::string> log; // output lines of the analysis

  // Vector by name (case-insensitive; "out" also matches "v(out)").
  // Throws SpiceError(kUsage) naming the missing vector.
  const Vector& at(const std::string& name) const;
  bool has(const std::string& name) const;
};

struct TranSpec {
  double tstep_s = 1e-5;   // print/suggested step
  double tstop_s = 1e-3;
  double tstart_s = 0.0;   // results before tstart are not stored
  double tmax_s = 0.0;     // maximum internal step; 0 = ngspice default
  bool uic = false;        // use initial conditions (skip the operating point)
  // Optional step schedule, enforced by the engine (GetSyncData) on top of
  // ngspice's own error control: inside a fine window steps are at most
  // fine_max_step_s, elsewhere at most tmax_s; no step crosses the start of a
  // fine window or a time in land_on_s, so the run has a time point there.
  // Windows must be sorted and disjoint, land_on_s sorted (checked).
  struct Window {
    double from_s = 0.0, to_s = 0.0;
  };
  std::vector<Window> fine_windows;
  double fine_max_step_s = 0.0;
  std::vector<double> land_on_s;
};

struct AcSpec {
  // 0 < fstart < fstop; or a single linear point (lin, points 1, fstart = fstop >= 0, DC allowed).
  std::string sweep = "dec";  // "dec", "oct" or "lin"
  int points = 20;            // per decade/octave, or total for lin
  double fstart_hz = 1.0;
  double fstop_hz = 1e5;
};

struct DcSpec {
  std::string source;  // the swept source, e.g. "vin"
  double start = 0.0, stop = 1.0, step = 0.1;
};

// ---------------------------------------------------------------------------
// The engine
// ---------------------------------------------------------------------------
class Engine {
 public:
  struct Options {
    // libngspice shared object. Empty: $SEEDSIM_NGSPICE_LIB if set, else the
    // path found at configure time.
    std::string library_path;
    // Load a private renamed copy of the library (see the header comment).
    bool private_copy = true;
    // Step limiter for EXTERNAL sources: the allowed deviation between the
    // sampled waveform and the straight line ngspice integrates across one
    // time step, relative to a peak-to-peak range (see
    // external_shared_tolerance). Smaller is more accurate and slower. 0
    // disables the limiter.
    double external_step_rel_tol = 2e-4;
    // true: every source's allowed deviation is rel_tol × the largest range
    // of all the EXTERNAL sources set, one absolute tolerance in volts for
    // the whole circuit. A source with a small swing (the reference sensor:
    // inertia only) then no longer forces steps its own tiny noise demands
    // while the other source tolerates deviations a hundred times larger:
    // both feed the same circuit, whose output errors follow the absolute
    // deviation at its inputs. false: each source relative to its own range.
    bool external_shared_tolerance = true;
    // 0: the limiter bounds the chord deviation of every step (peak mode).
    // > 0: it bounds the chord error as seen through a first-order low-pass
    // of this time constant, s (filtered mode, spice/step_limiter.h): right
    // when every path from the source passes such a filter first.
    double external_filter_tau_s = 0.0;
    // Wall-clock limit of one analysis, seconds; exceeded -> kTimeout.
    double max_wall_s = 300.0;
    // Send every ngspice output line to the log sink (base/log.h) as a debug
    // message (debugging; seedsim shows them with SEEDSIM_DEBUG_READING set).
    bool echo = false;
  };

  Engine();
  explicit Engine(Options options);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Loads a circuit given as netlist lines (the first line is the title; a
  // trailing ".end" is added if missing). Removes the previous circuit
  // (remcirc). Throws kParse / kUnknownModel with the offending line.
  // The lines are trusted: ngspice acts on any .include or command in them.
  // Untrusted netlists: spice::ExpandNetlist (netlist_reader.h) first.
  void LoadCircuit(const std::vector<std::string>& lines);
  // Loads a trusted netlist file (the program's own): seedsim reads it and
  // its includes itself (spice::ExpandNetlist, any folder allowed), so
  // ngspice opens no file and sees no command; `extra_lines` are appended.
  // A refused or missing file throws kParse naming file and line.
  void LoadCircuitFile(const std::string& path, const std::vector<std::string>& extra_lines = {});

  // Feeds the EXTERNAL voltage source `name` (e.g. "vsens1"; case-insensitive)
  // from samples. Stays in effect across runs until replaced.
  void SetExternalSource(const std::string& name, Waveform waveform);
  // Changes Options::external_step_rel_tol for the sources set from now on.
  void SetExternalStepRelTol(double rel_tol);
  void SetExternalFilterTau(double tau_s);  // Options::external_filter_tau_s, likewise
  void ClearExternalSources();

  // Changes without re-parsing. Values in SI units. Altering an EXTERNAL
  // source (which crashes libngspice 39.3) is refused with kUsage.
  void Alter(const std::string& device, const std::string& param, double value);
  void Alter(const std::string& device, double value);  // the device's main value (R, C, V)
  void AlterModel(const std::string& model, const std::string& param, double value);
  // For .param values used in expressions: alterparam + reset. Note that
  // `reset` undoes earlier Alter/AlterModel calls (ngspice behaviour).
  void AlterParam(const std::string& name, double value);

  // Analyses. `save` lists the vectors to keep (e.g. {"v(out)", "i(vdd)"});
  // an empty list keeps everything. The scale vector is always returned.
  AnalysisResult Op(const std::vector<std::string>& save = {});
  AnalysisResult Dc(const DcSpec& spec, const std::vector<std::string>& save = {});
  AnalysisResult Ac(const AcSpec& spec, const std::vector<std::string>& save = {});
  AnalysisResult Tran(const TranSpec& spec, const std::vector<std::string>& save = {});

  // The value of one instance parameter of the loaded circuit, e.g.
  // ("r.xchain.xbias.rin", "resistance") -> 20e3 (SI units), read with
  // ngspice's `print @device[param]`. Names may hold only letters, digits,
  // '.', '_' and '#'; anything else is refused (kUsage) before it reaches
  // ngspice. Throws kUsage when ngspice has no such device or parameter.
  double DeviceParameter(const std::string& device, const std::string& param);

  // Sends one ngspice command, checked for errors. Refuses commands over
  // kMaxCommandLength characters (kCommandTooLong) instead of truncating.
  // The results of the last analysis stay in ngspice until the next one, so
  // `write FILE.raw [vectors]` saves them as a raw file for a waveform viewer
  // (only the vectors the analysis saved).
  void Command(const std::string& command);
  static constexpr std::size_t kMaxCommandLength = 1023;

  // Diagnostics.
  const std::vector<std::string>& last_log() const;
  int reload_count() const;       // times the library was reloaded after a fatal error or a crash
  int crash_count() const;        // contained crashes (kCrash) so far
  long accepted_steps() const;    // time points accepted in the last transient
  const std::string& loaded_library() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// Trapezoidal mean of y over [t_from_s, t_to_s] on a non-uniform time grid.
double TimeAverage(const std::vector<double>& t_s, const std::vector<double>& y,
                   double t_from_s, double t_to_s);

}  // namespace seedsim::spice
