#include "pipeline/pipeline.h"

#include "analysis/scatter.h"
#include "pipeline/reading_block.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

#include "analysis/spectrum.h"
#include "base/log.h"
#include "circuit/chain.h"
#include "circuit/data_dir.h"
#include "circuit/netlist_check.h"
#include "circuit/reading.h"
#include "circuit/split_reading.h"
#include "circuit/temperature.h"
#include "dem/cache_auth.h"
#include "dem/force_cache.h"
#include "dem/force_model.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"
#include "pipeline/cache_limit.h"
#include "pipeline/content_cache.h"
#include "pipeline/manifest.h"
#include "pipeline/stage_inputs.h"
#include "pipeline/stage_results.h"
#include "sensors/sensor_pair.h"

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {

// The bench netlist adds the sensors' 2.5 V front-end bias itself; the
// EXTERNAL sources carry the rest of each sensor's output.
constexpr double kBenchSensorBiasV = 2.5;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// The chain's stage outputs in the bench netlist, in signal order.
constexpr const char* kStageNodes[] = {"out_diff", "out_lpf", "out_bias", "out_env", "out"};

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

// The seed mass per unit area that weighs weight_n on area_cm2, g/cm².
double BedSma(double weight_n, double area_cm2) {
  return area_cm2 > 0 ? weight_n / dem::kGravity * 1e3 / area_cm2 : 0.0;
}

// Digests of every file under netlists/ and models/ (names and BLAKE2b-256 of
// the bytes, as key text): a change
// to any stage or model invalidates cached circuit results.
std::string CircuitFilesHash(const std::string& bench_netlist, const std::vector<std::string>& included) {
  KeyBuilder k;
  std::vector<fs::path> files(included.begin(), included.end());
  for (const char* dir : {"netlists", "models"}) {
    const fs::path d = circuit::DataPath(dir);
    if (!fs::exists(d)) continue;
    for (const auto& e : fs::recursive_directory_iterator(d))
      if (e.is_regular_file() && (e.path().extension() == ".cir" || e.path().extension() == ".lib"))
        files.push_back(e.path());
  }
  files.push_back(circuit::DataPath(bench_netlist));
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    k.AddDigest(f.filename().string(), bytes);
  }
  return k.Text();
}

std::string CsvHeaderAndRows(const std::vector<std::string>& header, const std::vector<const std::vector<double>*>& cols) {
  std::ostringstream out;
  for (std::size_t i = 0; i < header.size(); ++i) out << (i ? "," : "") << header[i];
  out << "\n";
  const std::size_t n = cols.empty() ? 0 : cols.front()->size();
  char buf[40];
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < cols.size(); ++c) {
      std::snprintf(buf, sizeof buf, "%.10g", r < cols[c]->size() ? (*cols[c])[r] : NAN);
      out << (c ? "," : "") << buf;
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace

const char* StageStatusName(StageStatus status) {
  switch (status) {
    case StageStatus::kComputed: return "computed";
    case StageStatus::kReused: return "reused";
    case StageStatus::kSkipped: return "skipped";
  }
  return "skipped";
}

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const fs::path p(path);
  if (p.has_parent_path()) fs::create_directories(p.parent_path());
  const fs::path tmp = p.string() + ".tmp" + std::to_string(::getpid());
  // Failures are filesystem_error with the errno (ENOSPC, EROFS, EACCES...),
  // so callers can tell a full or read-only disk from a bug.
  auto fail = [&](const char* what) {
    const int e = errno ? errno : EIO;
    std::error_code ec;
    fs::remove(tmp, ec);
    throw fs::filesystem_error(what, tmp, std::error_code(e, std::generic_category()));
  };
  {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary);
    if (!out) fail("cannot write");
    out << text;
    out.flush();
    if (!out) fail("write failed");
    out.close();
    if (!out) fail("write failed");
  }
  fs::rename(tmp, p);
}

namespace {
// Marks a staging folder as OutputFolder's (removed on Commit), so that only
// seedsim's own stale staging folders are ever cleaned up.
constexpr const char* kStagingMark = ".seedsim-staging";
}  // namespace

std::string OutputParentProblem(const std::string& dir) {
  std::error_code ec;
  const fs::path p = dir.empty() ? fs::path(".") : fs::path(dir);
  if (fs::exists(p, ec) && !fs::is_directory(p, ec)) return "'" + dir + "' exists and is not a folder";
  fs::create_directories(p, ec);
  if (ec) return "cannot create '" + dir + "': " + ec.message();
  // A real write, not access(): root passes access() on read-only mounts.
  const fs::path probe = p / (".seedsim-write-probe-" + std::to_string(::getpid()));
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) return "'" + dir + "' is not writable: " + std::strerror(errno);
  std::fclose(f);
  fs::remove(probe, ec);
  return "";
}

OutputFolder::OutputFolder(std::string final_dir) : final_(std::move(final_dir)) {
  fs::path f = fs::path(final_).lexically_normal();
  if (f.filename().empty()) f = f.parent_path();
  final_ = f.string();
  const fs::path parent = f.has_parent_path() ? f.parent_path() : fs::path(".");
  const std::string name = f.filename().string();
  CheckOwnedFolder(final_, "--out");
  std::error_code ec;
  const std::string prefix = "." + name + ".partial-";
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    // Only real folders that carry the staging mark are seedsim's.
    if (e.is_symlink() || !e.is_directory() || !fs::is_regular_file(fs::symlink_status(e.path() / kStagingMark)))
      continue;
    const long pid = std::strtol(n.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM)) continue;  // its writer is still running
    fs::remove_all(e.path(), ec);
  }
  // A fresh, unpredictable name (mkdtemp): nothing planted can be taken for it.
  fs::create_directories(parent);
  std::string templ = (parent / (prefix + std::to_string(::getpid()) + "-XXXXXX")).string();
  if (!::mkdtemp(templ.data()))
    throw fs::filesystem_error("cannot create a staging folder", fs::path(templ), std::error_code(errno, std::generic_category()));
  staging_ = templ;
  WriteFileAtomically((fs::path(staging_) / kStagingMark).string(), "");
}

OutputFolder::~OutputFolder() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void OutputFolder::Commit() {
  std::error_code ec;
  fs::remove(fs::path(staging_) / kStagingMark, ec);
  WriteManifestOfContents(staging_);  // the mark, written last
  // Checked again: a file the user put there during the run is not removed.
  CheckOwnedFolder(final_, "--out");
  if (fs::exists(final_, ec)) {
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, final_.c_str(), RENAME_EXCHANGE) != 0)
      throw std::runtime_error("cannot put " + final_ + " in place: " + std::strerror(errno));
    fs::remove_all(staging_, ec);  // now the old folder
  } else {
    fs::rename(staging_, final_);
  }
  committed_ = true;
}

class Pipeline::Impl {
 public:
  explicit Impl(Options o)
      : options_(std::move(o)),
        force_cache_(options_.cache_dir.empty() ? "" : (fs::path(options_.cache_dir) / "force").string()),
        circuit_cache_(options_.cache_dir) {
    auto warn = [this](const std::string& m) { Warn(m); };
    force_cache_.SetWarningCallback(warn);
    circuit_cache_.SetWarningCallback(warn);
  }

  // A note on the current point's progress (the stage that is running).
  void Progress(const std::string& msg) {
    if (reporter_) reporter_->Advance(0.0, msg);
  }

  RunResult Run(const scene::Scene& s) {
    const auto start = Clock::now();
    Validate(s);
    RunResult result;
    circuit_cache_.TakeWritten();  // what this run writes, for the scene's cap
    force_cache_.TakeWritten();
    const std::size_t n = s.sma_g_cm2.size();
    progress::Reporter reporter(options_.on_progress, "run " + s.name, double(n), "points");
    reporter_ = &reporter;
    struct Reset {
      progress::Reporter*& r;
      ~Reset() { r = nullptr; }
    } reset{reporter_};
    for (std::size_t i = 0; i < n; ++i) {
      Progress("sma " + Fmt("%.3g", s.sma_g_cm2[i]) + " g/cm2");
      PointResult p = RunPoint(s, s.sma_g_cm2[i], n > 1 ? "_sma" + Fmt("%.3g", s.sma_g_cm2[i]) : "");
      for (const auto& st : p.stages) result.stage_wall_s[st.stage] += st.wall_s;
      result.points.push_back(std::move(p));
      reporter.Advance();
    }
    reporter.Finish();
    // Keep the cache folder under its cap. The user's cap (the option, else
    // the default; 0 = no cap) governs the whole folder. The scene's
    // cache.max_mb, unless the option is given, only evicts entries this run
    // wrote: a scene cannot empty a cache it did not fill.
    if (!options_.cache_dir.empty()) {
      std::set<std::string> written = circuit_cache_.TakeWritten();
      for (const std::string& f : force_cache_.TakeWritten()) written.insert("force/" + f);
      if (!options_.cache_max_mb && s.cache_max_mb > 0)
        result.evicted_entries += EnforceCacheLimit(options_.cache_dir, MbToBytes(s.cache_max_mb), &written).entries;
      const CapInForce cap = options_.cache_max_mb ? CapInForce{*options_.cache_max_mb, "--cache-max-mb"}
                                                   : CapInForce{kDefaultCacheMaxMb, "default"};
      if (cap.max_mb > 0) result.evicted_entries += EnforceCacheLimit(options_.cache_dir, MbToBytes(cap.max_mb)).entries;
      RecordCapInForce(options_.cache_dir, cap);
    }
    result.wall_s = Seconds(start);
    result.engine_started = chain_ != nullptr;
    return result;
  }

  dem::ForceWaveform ReadingForce(const scene::Scene& scene_in, double sma) {
    return ForceOfReading(ForReading(scene_in, sma), sma);
  }
  // The force record of a reading whose scene ForReading already gave.
  dem::ForceWaveform ForceOfReading(const scene::Scene& s, double sma) {
    const ForceInputs in = ForceInputsOf(s, sma, RecordDuration(s), false);
    const dem::ForceRequest req = in.Request();
    return sma == 0.0 ? EmptyTray(req) : force_cache_.GetOrCompute(in.Key(), [&] {
      return in.model == "full" ? dem::RunFullDem(req) : dem::RunReducedModel(req, Reduced());
    });
  }
  Pipeline::ChainInputs ChainInputsFor(const scene::Scene& scene_in, double sma) {
    const scene::Scene s = ForReading(scene_in, sma);
    const dem::ForceWaveform force = ForceOfReading(s, sma);
    const SensorInputs sensors = SensorInputsOf(s);
    const sensors::SensorSignals sig = BlockSignals(sensors, force, ReadingBlock(force, s.freq_hz, CircuitCycles(s)));
    Pipeline::ChainInputs in{sig.sensor1_v, sig.sensor2_v, force.weight_n * sensors.AreaScale(), s.average_cycles};
    for (double& v : in.sensor1_v.values) v -= kBenchSensorBiasV;
    for (double& v : in.sensor2_v.values) v -= kBenchSensorBiasV;
    return in;
  }
  analysis::CycleScatter PilotScatter(const scene::Scene& s, double sma) {
    const ForceInputs in = PilotInputsOf(s, sma);
    bool hit = false;
    const dem::ForceWaveform pilot = GetForce(s, in.Request(), ForceKeyFor(s, in), in.model, &hit, in.model == "full");
    return analysis::EstimateCycleScatter(ScaledForce(pilot, SensorInputsOf(s).AreaScale()), s.freq_hz);
  }
 public:
  std::string write_dir_;  // see Pipeline::WriteInto

 private:
  // Problems a scene can only show at run time (missing files) are reported
  // like parse errors: file, key, and what is wrong.
  void Validate(const scene::Scene& s) {
    auto fail = [&](const std::string& key, const std::string& msg) {
      throw scene::SceneError(s.path, s.LineOf(key), key, msg);
    };
    const auto& d = s.direction;
    if (s.force_model != "full" && !(d[0] == 0.0 && d[1] == 0.0 && d[2] == 1.0))
      fail("vibration.direction",
           "a direction other than [0, 0, 1] needs force.model = \"full\" (the reduced model is fitted for "
           "vertical vibration only; \"" + s.force_model + "\" given)");
    if (!NeedsCircuit(s)) return;
    if (s.averaging == "auto" && s.duration_s > 0.0)
      fail("force.duration_s", Fmt("%.6g s given", s.duration_s) +
                                   ", but with circuit.averaging = \"auto\" it must be 0 (auto): the force record's length follows the cycles the reading averages "
                                   "(circuit.scatter_pilot_cycles, circuit.max_average_cycles)");
    if (s.duration_s > 0.0) {
      const double needed = CircuitCycles(s) / s.freq_hz;
      if (s.duration_s + 1e-12 < needed)
        fail("force.duration_s", Fmt("%.6g s is shorter than the ", s.duration_s) + Fmt("%.6g s", needed) + " (" +
                                     std::to_string(CircuitCycles(s)) + " cycles at " + Fmt("%.6g Hz", s.freq_hz) +
                                     ") the circuit stage replays; use 0 (auto) or at least " + Fmt("%.6g s", needed));
    }
    Bench(s);
    if (!s.params.empty()) CheckParamNames(s);
  }

  // The scene's bench netlist, confined and checked (see netlist_check.h).
  const circuit::CheckedNetlist& Bench(const scene::Scene& s) {
    const std::string id = s.path + "\n" + s.bench_netlist;
    auto it = benches_.find(id);
    if (it != benches_.end()) return it->second;
    try {
      return benches_.emplace(id, circuit::CheckSceneNetlist(s.bench_netlist, s.path)).first->second;
    } catch (const circuit::NetlistProblem& e) {
      throw scene::SceneError(s.path, s.LineOf("circuit.bench_netlist"), "circuit.bench_netlist", e.what());
    }
  }

  // Every circuit.params name must be an instance of the loaded bench circuit
  // (the grammar was checked when the scene was read).
  void CheckParamNames(const scene::Scene& s) {
    circuit::Chain& chain = ChainFor(s);
    if (instances_.empty()) instances_ = circuit::InstanceNames(chain.engine());
    for (const auto& [name, value] : s.params) {
      std::string lower = name;
      for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
      const auto externals = spice::ExternalSourceNames(Bench(s).lines);
      if (std::find(externals.begin(), externals.end(), lower) != externals.end())
        throw scene::SceneError(s.path, s.LineOf("circuit.params." + name), "circuit.params." + name,
                                "an EXTERNAL source (a sensor input fed by seedsim) cannot be altered");
      if (instances_.count(lower)) continue;
      // "model:NAME:PARAM" and "param:SUBCKT PARAM" overrides are set by
      // programs (Monte Carlo), never parsed from scene text (the scene
      // grammar has no ':'); the engine checks each of their tokens.
      if (lower.rfind("model:", 0) == 0 || lower.rfind("param:", 0) == 0) continue;
      // A few similar names help the user.
      std::string hint;
      int shown = 0;
      for (const auto& i : instances_)
        if (i[0] == lower[0] && shown < 6 && i.find(lower.substr(lower.rfind('.') + 1)) != std::string::npos) {
          hint += (hint.empty() ? "" : ", ") + i;
          ++shown;
        }
      throw scene::SceneError(s.path, s.LineOf("circuit.params." + name), "circuit.params." + name,
                              "no instance of that name in the bench netlist " + s.bench_netlist +
                                  (hint.empty() ? "" : " (similar: " + hint + ")") + "; see netlists/README.md");
    }
  }


 public:  // for Pipeline::AlterableInstances
  std::set<std::string> AlterableInstances(const scene::Scene& s) {
    circuit::Chain& chain = ChainFor(s);
    if (instances_.empty()) instances_ = circuit::InstanceNames(chain.engine());
    std::set<std::string> names = instances_;
    for (const auto& e : spice::ExternalSourceNames(Bench(s).lines)) names.erase(e);
    return names;
  }

 private:

  static bool NeedsCircuit(const scene::Scene& s) {
    return s.want_reading || s.want_spectra || !s.node_waveforms.empty();
  }


  // The force stage's inputs for a record of `duration_s` of the scene at κ = sma.
  ForceInputs ForceInputsOf(const scene::Scene& s, double sma, double duration_s, bool fluctuating) const {
    ForceInputs in;
    in.settings = ForceSettingsOf(s, sma, duration_s);
    in.model = s.force_model == "cached" ? "reduced" : s.force_model;
    in.model_id = ForceModelId(in.model);
    in.fluctuating = fluctuating;
    return in;
  }

  // Cycles of force the circuit stage replays (see reading.h), as one block,
  // for a reading averaging `average_cycles` (default: the scene's).
  static int CircuitCycles(const scene::Scene& s, int average_cycles = 0) {
    return std::max(s.warm_cycles, average_cycles > 0 ? average_cycles : s.average_cycles);
  }
  // Whole cycles of a reading's force record: one more than the block, so
  // the block can start in the flight phase (reading_block.h).
  static int RecordCycles(const scene::Scene& s, int average_cycles = 0) {
    return CircuitCycles(s, average_cycles) + 1;
  }
  // A fixed-mode reading's record length: the scene's force.duration_s, or
  // (0, auto) its record cycles.
  static double RecordDuration(const scene::Scene& s) {
    return s.duration_s > 0 ? s.duration_s : RecordCycles(s) / s.freq_hz;
  }

  // Whole cycles of the auto-averaging pilot record (at least a reading's record at the scene's average_cycles).
  static int PilotCycles(const scene::Scene& s) { return std::max(s.scatter_pilot_cycles, RecordCycles(s)); }

  // The auto-averaging pilot's force inputs: the scene's, PilotCycles long.
  // The pilot stands for what the bed delivers from window to window: with
  // the reduced model, the fluctuation fitted to the full DEM is on (the
  // impact's width scatter and the stored momentum), so the scatter estimate
  // and the averaging time follow the DEM's statistics. (The full DEM carries
  // its own.) A fixed-mode reading's own record is the expected force: the
  // calibration curves are those of the expected reading.
  ForceInputs PilotInputsOf(const scene::Scene& s, double sma) const {
    return ForceInputsOf(s, sma, PilotCycles(s) / s.freq_hz, true);
  }

  // The force cache key of `in`; "cached": whichever model already computed
  // this request (the full DEM first).
  std::string ForceKeyFor(const scene::Scene& s, const ForceInputs& in) const {
    std::string key = in.Key();
    if (s.force_model == "cached") {
      ForceInputs full = in;
      full.model = "full";
      full.model_id = ForceModelId("full");
      const std::string full_key = full.Key();
      if (force_cache_.Load(full_key)) key = full_key;
    }
    return key;
  }
  // The force record of `req` (key from ForceKeyFor): from the cache, the
  // empty tray for κ = 0, or the scene's model.
  // store = false: a computed record is not written to the cache (pilot
  // records of the cheap reduced model: megabytes each, recomputed in a
  // fraction of a second).
  // The force record of `req` through the cache. A full-DEM record carries
  // the small-patch note of its request (dem::SmallPatchNote) whether it was
  // computed now or cached before the note existed.
  dem::ForceWaveform GetForce(const scene::Scene& s, const dem::ForceRequest& req, const std::string& key,
                              const std::string& model, bool* hit, bool store = true) {
    dem::ForceWaveform w = GetForceRecord(s, req, key, model, hit, store);
    if (w.model == "full" && w.range_note.empty()) {
      w.range_note = dem::SmallPatchNote(req);
      w.in_validated_range = w.range_note.empty();
    }
    return w;
  }
  dem::ForceWaveform GetForceRecord(const scene::Scene& s, const dem::ForceRequest& req, const std::string& key,
                                    const std::string& model, bool* hit, bool store) {
    *hit = false;
    if (s.force_model == "cached") {
      auto cached = force_cache_.Load(key);
      if (!cached)
        throw scene::SceneError(s.path, 0, "force.model",
                                "\"cached\" but no cached force waveform matches this scene (key " + key +
                                    "); run it once with model = \"full\" or \"reduced\"");
      *hit = true;
      return std::move(*cached);
    }
    if (req.sma_g_cm2 == 0.0) return EmptyTray(req);  // κ = 0: the empty-tray baseline, no seeds to simulate
    auto compute = [&] {
      Progress("  force: running the " + model + " model");
      try {
        return model == "full" ? dem::RunFullDem(req, options_.on_progress) : dem::RunReducedModel(req, Reduced());
      } catch (const std::invalid_argument& e) {
        // A request the model refuses (e.g. a patch smaller than its seeds allow) is a scene problem.
        throw scene::SceneError(s.path, s.LineOf("force.model"), "force.model",
                                "the " + model + " force model cannot run this scene: " + e.what());
      }
    };
    if (options_.store_forces && store) return force_cache_.GetOrCompute(key, compute, hit);
    if (auto cached = force_cache_.Load(key)) {
      *hit = true;
      return std::move(*cached);
    }
    return compute();
  }


  // The sensor signals over a reading's block: the sensors simulated over
  // the whole record (so their filters are running where the block starts),
  // each waveform then cut to the block's samples, its time re-based like the
  // block's force (the chain replays them from its own t = 0). The clip
  // statistics stay those of the whole record.
  static sensors::SensorSignals BlockSignals(const SensorInputs& in, const dem::ForceWaveform& record,
                                            const ReadingBlockResult& block) {
    const sensors::Vibration vib{in.freq_hz, in.amp_mm * 1e-3 * in.direction_z};
    sensors::SensorSignals sig = sensors::SimulateSensors(ScaledForce(record, in.AreaScale()), vib, in.PairOptions());
    const std::size_t first = block.first_sample, n = block.force.force_n.size();
    for (spice::Waveform* w : {&sig.sensor1_v, &sig.sensor2_v, &sig.residual_inertia_v, &sig.inertia_n}) {
      if (w->values.size() < first + n) continue;
      w->values = std::vector<double>(w->values.begin() + std::ptrdiff_t(first),
                                      w->values.begin() + std::ptrdiff_t(first + n));
      if (!block.force.t_s.empty()) w->t0_s = block.force.t_s.front();
    }
    return sig;
  }
  // The patch force scaled to the tray area carried by sensor 1, as a waveform.
  static spice::Waveform ScaledForce(const dem::ForceWaveform& force, double area_scale) {
    spice::Waveform w;
    w.dt_s = 1.0 / force.sample_hz;
    w.t0_s = force.t_s.empty() ? 0.0 : force.t_s.front();
    w.values.resize(force.force_n.size());
    for (std::size_t i = 0; i < force.force_n.size(); ++i) w.values[i] = force.force_n[i] * area_scale;
    return w;
  }

  // The first `cycles` whole cycles of a record (as many samples as a record
  // of that duration has), its mean force over them.
  static dem::ForceWaveform FirstCycles(const dem::ForceWaveform& w, double freq_hz, int cycles) {
    dem::ForceWaveform out = w;
    const std::size_t n = std::min(w.force_n.size(), std::size_t(std::llround(cycles / freq_hz * w.sample_hz)));
    out.t_s.resize(std::min(n, out.t_s.size()));
    out.floor_z_m.resize(std::min(n, out.floor_z_m.size()));
    out.force_n.resize(n);
    if (!out.sensor_n.empty()) out.sensor_n.resize(std::min(n, out.sensor_n.size()));
    out.whole_cycles = cycles;
    double sum = 0.0;
    for (double f : out.force_n) sum += f;
    if (n > 0) out.mean_force_n = sum / double(n);
    return out;
  }

  std::string ForceModelId(const std::string& model) const {
    if (model == "full") return "full-v" + std::to_string(dem::kFullModelVersion);
    const std::string path = ReducedParamsPath();
    return dem::ReducedModelId(path, dem::LoadReducedParams(path).model_version);
  }

  // The scene a reading at κ = sma runs: with fixed averaging, a setting where
  // the bed skips landings (the reduced model's momentum transfer is non-zero
  // there: thick beds at high Γ) averages at least
  // circuit.skipping_bed_average_cycles. Over 8 cycles the skipped and hard
  // landings scatter a reading there by about ±2 % of κ (full DEM, seed type
  // 1, 12 Hz / 5 mm, κ 1.8: +1.5 … +5.4 % over 4 insertions); over 64 the
  // insertions spread by about ±1 %. The rule follows the setting, whatever
  // the force model, so a full-DEM reading averages what the calibration's
  // did. Not with an explicit force.duration_s (the record is the user's).
  scene::Scene ForReading(const scene::Scene& s, double sma) {
    if (s.averaging != "fixed" || s.duration_s > 0 || sma <= 0 || s.skipping_bed_average_cycles <= s.average_cycles ||
        !NeedsCircuit(s))
      return s;
    if (!(Reduced().Shape(s.seed_type, dem::Gamma(s.freq_hz, s.amp_mm * 1e-3), sma).momentum_sd > 0)) return s;
    scene::Scene r = s;
    r.average_cycles = s.skipping_bed_average_cycles;
    return r;
  }


  // What a point runs and its keys, known before any stage runs.
  struct PointPlan {
    scene::Scene s;            // the point's scene (ForReading)
    double sma = 0.0;
    bool need_circuit = false;
    // circuit.averaging = "auto" with a circuit stage: the circuit result is
    // a function of the pilot force record (its key) and the averaging keys;
    // the record the reading uses is known only once the pilot's scatter has
    // chosen the cycles (ChooseAveraging).
    bool auto_avg = false;
    ForceInputs pilot, record;         // pilot: auto averaging only
    std::string pilot_key, force_key;
    SensorInputs sensors;
    CircuitInputs circuit;
    std::string circuit_key_text;  // every input: what the cache stores and checks
    std::string circuit_key;       // the entry's name, in the stage records
  };
  // The cycles the reading averages. Fixed: the scene's. Auto: the fewest
  // meeting the scatter budget on the pilot record's estimate (or the cached
  // result's choice).
  struct Averaging {
    int cycles = 0;
    analysis::CycleScatter pilot_scatter;
    std::optional<dem::ForceWaveform> pilot;
    bool pilot_hit = false;
    double pilot_wall_s = 0.0;
  };
  // The force stage's record, the reading's block cut from it, and the
  // block's seed force on sensor 1's area.
  struct ForceStage {
    dem::ForceWaveform record;
    ReadingBlockResult block;
    spice::Waveform seed_force;
  };
  struct SensorStage {
    sensors::SensorSignals sig;
    sensors::Vibration vib;  // the block's tray phase, for what re-simulates the sensors on the block (spectra)
  };

  PointPlan Plan(const scene::Scene& scene_in, double sma) {
    PointPlan plan;
    plan.s = ForReading(scene_in, sma);
    plan.sma = sma;
    const scene::Scene& s = plan.s;
    plan.need_circuit = NeedsCircuit(s);
    plan.auto_avg = s.averaging == "auto" && plan.need_circuit;
    if (plan.auto_avg) {
      plan.pilot = PilotInputsOf(s, sma);
      plan.pilot_key = ForceKeyFor(s, plan.pilot);
    }
    plan.record = ForceInputsOf(s, sma, RecordDuration(s), false);
    if (!plan.auto_avg) plan.force_key = ForceKeyFor(s, plan.record);
    plan.sensors = SensorInputsOf(s);
    if (plan.need_circuit) {
      plan.circuit = CircuitInputsOf(s, plan.auto_avg ? plan.pilot_key : plan.force_key,
                                     CircuitFilesHash(Bench(s).path, Bench(s).files), plan.auto_avg);
      plan.circuit_key_text = plan.circuit.KeyText();
      plan.circuit_key = dem::ContentName(plan.circuit_key_text);
    }
    return plan;
  }

  PointResult RunPoint(const scene::Scene& scene_in, double sma, const std::string& suffix) {
    PointPlan plan = Plan(scene_in, sma);
    const scene::Scene& s = plan.s;
    PointResult p;
    p.sma_g_cm2 = sma;
    p.averaging = plan.auto_avg ? "auto" : "fixed";
    p.scatter_budget_rel = s.scatter_budget_rel;
    std::optional<CircuitResult> circuit = CachedCircuit(plan);
    const bool need_sensors = (plan.need_circuit && !circuit) || s.want_sensor_csv;
    const bool need_force = need_sensors || s.want_force_csv;
    Averaging avg = ChooseAveraging(plan, circuit);
    p.average_cycles = avg.cycles;
    p.average_s = avg.cycles / s.freq_hz;
    const ForceStage force = RunForce(plan, avg, need_force, p);
    const SensorStage sensors = RunSensors(plan, force, need_sensors, p);
    if (plan.need_circuit) {
      const auto t0 = Clock::now();
      const bool reused = circuit.has_value();
      if (!reused) {
        circuit = RunCircuit(plan, avg, force, sensors, p);
        if (options_.cache_circuit) circuit_cache_.Put("circuit", plan.circuit_key_text, EncodeCircuitResult(*circuit));
      }
      p.stages.push_back({"circuit", reused ? StageStatus::kReused : StageStatus::kComputed, Seconds(t0), plan.circuit_key});
      ReportCircuit(plan, avg.cycles, *circuit, p);
    } else {
      p.stages.push_back({"circuit", StageStatus::kSkipped, 0.0, plan.circuit_key});
    }
    Measure(plan, circuit ? &*circuit : nullptr, p);
    WriteOutputs(plan, force, sensors.sig, circuit ? &*circuit : nullptr, suffix, p);
    return p;
  }

  // The circuit result from the cache, if there is a usable one.
  std::optional<CircuitResult> CachedCircuit(const PointPlan& plan) {
    if (!plan.need_circuit || !options_.cache_circuit) return std::nullopt;
    const std::optional<Blob> blob = circuit_cache_.Get("circuit", plan.circuit_key_text);
    if (!blob) return std::nullopt;
    std::string why;
    std::optional<CircuitResult> r = DecodeCircuitResult(*blob, &why);
    if (!r) Warn("cache entry " + circuit_cache_.PathOf("circuit", plan.circuit_key_text) + " " + why + "; recomputing");
    if (r && plan.auto_avg && !r->averaged_cycles) r.reset();
    return r;
  }

  // Fixed: the scene's cycles. Auto: the cached result's choice, or the
  // pilot's; then the reading's record: the pilot's first cycles when they
  // cover what the circuit replays, else a record of its own of that length.
  Averaging ChooseAveraging(PointPlan& plan, const std::optional<CircuitResult>& cached) {
    const scene::Scene& s = plan.s;
    Averaging avg;
    avg.cycles = s.average_cycles;
    if (!plan.auto_avg) return avg;
    if (cached) {
      avg.cycles = *cached->averaged_cycles;
    } else {
      const auto t0 = Clock::now();
      Progress("  force: pilot record for the scatter estimate");
      avg.pilot = GetForce(s, plan.pilot.Request(), plan.pilot_key, plan.pilot.model, &avg.pilot_hit,
                           plan.pilot.model == "full");
      avg.pilot_scatter = analysis::EstimateCycleScatter(ScaledForce(*avg.pilot, plan.sensors.AreaScale()), s.freq_hz);
      avg.cycles = Pipeline::AutoAverageCycles(avg.pilot_scatter, s);
      avg.pilot_wall_s = Seconds(t0);
    }
    // An auto-mode reading averages what the bed delivers, as its pilot.
    plan.record = ForceInputsOf(s, plan.sma, RecordCycles(s, avg.cycles) / s.freq_hz, true);
    plan.force_key = RecordCycles(s, avg.cycles) <= PilotCycles(s) ? plan.pilot_key : ForceKeyFor(s, plan.record);
    return avg;
  }

  ForceStage RunForce(const PointPlan& plan, Averaging& avg, bool need_force, PointResult& p) {
    const scene::Scene& s = plan.s;
    ForceStage f;
    if (!need_force) {
      p.stages.push_back({"force", StageStatus::kSkipped, 0.0, plan.force_key});
      return f;
    }
    const auto t0 = Clock::now();
    bool hit = false;
    if (plan.auto_avg && plan.force_key == plan.pilot_key) {
      if (!avg.pilot)
        avg.pilot = GetForce(s, plan.pilot.Request(), plan.pilot_key, plan.pilot.model, &avg.pilot_hit,
                             plan.pilot.model == "full");
      f.record = FirstCycles(*avg.pilot, s.freq_hz, RecordCycles(s, avg.cycles));
      hit = avg.pilot_hit;
    } else {
      f.record = GetForce(s, plan.record.Request(), plan.force_key, plan.record.model, &hit);
    }
    p.stages.push_back({"force", hit ? StageStatus::kReused : StageStatus::kComputed, Seconds(t0) + avg.pilot_wall_s,
                        plan.force_key});
    p.seed_count = f.record.seed_count;
    p.in_validated_range = f.record.in_validated_range;
    p.range_note = f.record.range_note;
    CheckFloorPhase(plan.record.settings, f.record);
    // Scale the patch force to the tray area carried by sensor 1. The
    // circuit sees the reading's block (reading_block.h), cut from the
    // sensors' outputs over the whole record (so the sensors' filters are
    // running where the block starts).
    const double area_scale = plan.sensors.AreaScale();
    f.block = ReadingBlock(f.record, s.freq_hz, CircuitCycles(s, avg.cycles));
    f.seed_force = ScaledForce(f.block.force, area_scale);
    p.weight_n = f.record.weight_n * area_scale;
    p.sma_bed_g_cm2 = BedSma(p.weight_n, s.sensor_area_cm2);
    p.mean_force_n = f.block.force.mean_force_n * area_scale;
    return f;
  }

  // The sensor model puts the floor at z = A sin(2πft) with t from the
  // start of the written window: check the force generator agrees.
  static void CheckFloorPhase(const ForceSettings& f, const dem::ForceWaveform& force) {
    if (force.floor_z_m.empty()) return;
    const double amp_m = f.amp_mm * 1e-3;
    const double w = 2 * std::numbers::pi * f.freq_hz;
    for (std::size_t i : {std::size_t(0), force.floor_z_m.size() / 3}) {
      const double expected = amp_m * f.direction[2] * std::sin(w * force.t_s[i]);
      if (std::fabs(force.floor_z_m[i] - expected) > 1e-6 * amp_m)
        throw std::runtime_error("force waveform's floor phase does not start at z = 0 rising (t = " +
                                 Fmt("%.9g", force.t_s[i]) + " s)");
    }
  }

  SensorStage RunSensors(const PointPlan& plan, const ForceStage& force, bool need_sensors, PointResult& p) {
    const SensorInputs& in = plan.sensors;
    SensorStage st;
    st.vib = {in.freq_hz, in.amp_mm * 1e-3 * in.direction_z, force.block.start_s};
    if (!need_sensors) {
      p.stages.push_back({"sensors", StageStatus::kSkipped, 0.0, ""});
      return st;
    }
    const auto t0 = Clock::now();
    st.sig = BlockSignals(in, force.record, force.block);
    p.stages.push_back({"sensors", StageStatus::kComputed, Seconds(t0), ""});
    return st;
  }

  // The circuit stage: the reading of the block, with the force figures,
  // the cycle scatter and the sensors' margins, so a reused result reports
  // them too.
  CircuitResult RunCircuit(const PointPlan& plan, const Averaging& avg, const ForceStage& force,
                           const SensorStage& sensors, const PointResult& p) {
    const circuit::CheckedNetlist& bench = Bench(plan.s);
    CircuitResult r = ReadCircuit(plan.circuit, avg.cycles, bench, {plan.s.name, plan.s.path}, sensors, force.seed_force);
    r.force_in_validated_range = p.in_validated_range;
    r.force_range_note = p.range_note;
    r.weight_n = p.weight_n;
    r.mean_force_n = p.mean_force_n;
    r.seed_count = p.seed_count;
    // Auto: the pilot's estimate (what chose the cycles); fixed: the record's own cycles.
    const analysis::CycleScatter sc =
        plan.auto_avg ? avg.pilot_scatter : analysis::EstimateCycleScatter(force.seed_force, plan.s.freq_hz);
    if (plan.auto_avg) r.averaged_cycles = avg.cycles;
    r.scatter_cycles = sc.cycles;
    r.cycle_scatter_rel = sc.cycle_rel;
    r.scatter_lag1 = sc.lag1_correlation;
    const sensors::SensorSignals& sig = sensors.sig;
    r.sensor1_min_v = sig.clip1.min_v;
    r.sensor1_max_v = sig.clip1.max_v;
    r.sensor2_min_v = sig.clip2.min_v;
    r.sensor2_max_v = sig.clip2.max_v;
    r.sensor_clipped_samples = long(sig.clip1.clipped_samples + sig.clip2.clipped_samples);
    return r;
  }

  // A point's figures from its circuit result (computed or reused).
  void ReportCircuit(const PointPlan& plan, int averaged_cycles, const CircuitResult& r, PointResult& p) {
    const scene::Scene& s = plan.s;
    p.in_validated_range = r.force_in_validated_range;
    p.range_note = r.force_range_note;
    p.weight_n = r.weight_n;
    p.sma_bed_g_cm2 = BedSma(p.weight_n, s.sensor_area_cm2);
    p.mean_force_n = r.mean_force_n;
    p.seed_count = r.seed_count;
    for (const char* node : kStageNodes)
      if (auto it = r.stage_swing_v.find(node); it != r.stage_swing_v.end()) p.stage_swing_v[node] = it->second;
    ReportScatter(plan, averaged_cycles, r, p);
    ReportSensorMargins(plan, r, p);
    if (r.spectra) {
      const CircuitSpectra& sp = *r.spectra;
      p.spectra = SpectraFigures{sp.psi_deg, sp.residual_inertia_v, sp.seed_signal_v,
                                 sp.residual_inertia_v / sp.seed_signal_v};
    }
    p.settled = r.settled;
    p.cycles_simulated = r.cycles_simulated;
    p.time_points = r.time_points;
    p.ac_points = r.ac_points;
    p.reading_path = r.reading_path;
    p.reading_path_note = r.reading_path_note;
    p.guard_margin_v = r.guard_margin_v.value_or(0.0);
    p.reading_error_estimate_v = r.error_estimate_v;
  }

  void ReportScatter(const PointPlan& plan, int averaged_cycles, const CircuitResult& r, PointResult& p) {
    const scene::Scene& s = plan.s;
    p.scatter_cycles = r.scatter_cycles;
    p.cycle_scatter_rel = r.cycle_scatter_rel;
    p.scatter_lag1 = r.scatter_lag1;
    analysis::CycleScatter sc;
    sc.cycles = p.scatter_cycles;
    sc.cycle_rel = p.cycle_scatter_rel;
    sc.lag1_correlation = p.scatter_lag1;
    p.reading_scatter_rel = sc.RelativeScatter(averaged_cycles);
    p.average_cycles_for_budget = sc.cycles >= 3 ? sc.CyclesForBudget(s.scatter_budget_rel) : 0;
    p.average_s_for_budget = p.average_cycles_for_budget / s.freq_hz;
    p.budget_met = sc.cycles >= 3 && p.reading_scatter_rel <= s.scatter_budget_rel;
    if (plan.auto_avg && !p.budget_met)
      PointWarning(plan, Fmt("the reading's scatter %.3g %% of the seed signal", 100 * p.reading_scatter_rel) +
                             Fmt(" misses the budget of %.3g %%", 100 * s.scatter_budget_rel) + " at the cap of " +
                             std::to_string(s.max_average_cycles) + " cycles (circuit.max_average_cycles; " +
                             std::to_string(p.average_cycles_for_budget) + " would meet it)",
                   p);
  }

  void ReportSensorMargins(const PointPlan& plan, const CircuitResult& r, PointResult& p) {
    const scene::Scene& s = plan.s;
    SensorMargins m;
    m.min_v = std::min(r.sensor1_min_v, r.sensor2_min_v);
    m.max_v = std::max(r.sensor1_max_v, r.sensor2_max_v);
    m.margin_low_v = m.min_v - s.rail_low_v;
    m.margin_high_v = s.rail_high_v - m.max_v;
    m.clipped_samples = r.sensor_clipped_samples;
    p.sensor_margins = m;
    if (m.clipped_samples > 0) {
      char text[256];
      std::snprintf(text, sizeof text,
                    "sensor front-end clipped %ld samples (outputs %.3g..%.3g V, rails %.3g..%.3g V): "
                    "the scene is outside the front-end's linear range",
                    m.clipped_samples, m.min_v, m.max_v, s.rail_low_v, s.rail_high_v);
      PointWarning(plan, text, p);
    }
  }

  // A condition that makes the point's result doubtful: kept with the point and reported.
  void PointWarning(const PointPlan& plan, const std::string& m, PointResult& p) {
    p.warnings.push_back(m);
    Warn(plan.s.name + Fmt(" sma %.3g: ", plan.sma) + m);
  }

  void Measure(const PointPlan& plan, const CircuitResult* circuit, PointResult& p) {
    if (!plan.s.want_reading) {
      p.stages.push_back({"measurement", StageStatus::kSkipped, 0.0, ""});
      return;
    }
    const auto t0 = Clock::now();
    p.has_reading = true;
    p.reading_v = circuit->reading_v;
    if (!p.settled)
      PointWarning(plan, "the chain output did not settle within " + std::to_string(plan.s.settle_max_cycles) + " cycles",
                   p);
    p.stages.push_back({"measurement", StageStatus::kComputed, Seconds(t0), ""});
  }

  // The waveform files the scene asks for (outputs.*).
  void WriteOutputs(const PointPlan& plan, const ForceStage& force, const sensors::SensorSignals& sig,
                    const CircuitResult* circuit, const std::string& suffix, PointResult& p) {
    const scene::Scene& s = plan.s;
    const auto t0 = Clock::now();
    const fs::path final_dir = fs::path(options_.out_dir) / s.name;
    const fs::path out_dir = write_dir_.empty() ? final_dir : fs::path(write_dir_);
    auto write = [&](const std::string& stem, const std::string& text) {
      const std::string path = (out_dir / (stem + suffix + ".csv")).string();
      WriteFileAtomically(path, text);
      p.files.push_back((final_dir / fs::path(path).filename()).string());
    };
    if (s.want_force_csv) write("force", ForceCsv(force.record, plan.sensors.AreaScale()));
    if (s.want_sensor_csv) write("sensors", SensorCsv(sig));
    if (!s.node_waveforms.empty()) write("nodes", NodeCsv(s.node_waveforms, *circuit));
    if (s.want_spectra) write("spectra", SpectraCsv(*circuit->spectra));
    p.stages.push_back({"outputs", p.files.empty() ? StageStatus::kSkipped : StageStatus::kComputed, Seconds(t0), ""});
  }

  static std::string ForceCsv(const dem::ForceWaveform& force, double area_scale) {
    std::vector<double> sensor_force(force.force_n.size());
    for (std::size_t i = 0; i < sensor_force.size(); ++i) sensor_force[i] = force.force_n[i] * area_scale;
    return CsvHeaderAndRows({"t_s", "floor_z_m", "force_n", "sensor_force_n"},
                            {&force.t_s, &force.floor_z_m, &force.force_n, &sensor_force});
  }
  static std::string SensorCsv(const sensors::SensorSignals& sig) {
    std::vector<double> t(sig.sensor1_v.values.size());
    for (std::size_t i = 0; i < t.size(); ++i) t[i] = sig.sensor1_v.t0_s + double(i) * sig.sensor1_v.dt_s;
    return CsvHeaderAndRows({"t_s", "sensor1_v", "sensor2_v", "inertia_n", "residual_inertia_v"},
                            {&t, &sig.sensor1_v.values, &sig.sensor2_v.values, &sig.inertia_n.values,
                             &sig.residual_inertia_v.values});
  }
  static std::string NodeCsv(const std::vector<std::string>& vectors, const CircuitResult& r) {
    std::vector<std::string> header = {"t_s"};
    std::vector<const std::vector<double>*> cols = {&r.node_time_s};
    for (const auto& v : vectors) {
      header.push_back(v + "_v");
      cols.push_back(&r.node_values.at(v));
    }
    return CsvHeaderAndRows(header, cols);
  }
  static std::string SpectraCsv(const CircuitSpectra& sp) {
    std::vector<std::string> header = {"freq_hz"};
    std::vector<const std::vector<double>*> cols = {&sp.freq_hz};
    for (const auto& [name, v] : sp.amplitude) {
      header.push_back(name);
      cols.push_back(&v);
    }
    return CsvHeaderAndRows(header, cols);
  }
  // The force of an empty tray: zero at every sample of the requested window.
  static dem::ForceWaveform EmptyTray(const dem::ForceRequest& req) {
    dem::ForceWaveform w;
    w.model = "empty";
    w.sample_hz = req.sample_hz;
    const std::size_t n = std::size_t(std::llround(req.duration_s * req.sample_hz));
    w.t_s.resize(n);
    w.floor_z_m.resize(n);
    w.force_n.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      w.t_s[i] = (double(i) + 0.5) / req.sample_hz;
      w.floor_z_m[i] = req.amp_m * std::sin(2 * std::numbers::pi * req.freq_hz * w.t_s[i]);
    }
    w.patch_area_m2 = req.patch_m * req.patch_m;
    w.whole_cycles = int(std::floor(req.duration_s * req.freq_hz));
    return w;
  }

  void Warn(const std::string& m) const {
    if (options_.on_warning)
      options_.on_warning(m);
    else
      log::Warning(m);
  }

  const dem::ReducedParams& Reduced() {
    if (!reduced_params_) reduced_params_ = std::make_unique<dem::ReducedParams>(
                              dem::LoadReducedParams(ReducedParamsPath()));
    return *reduced_params_;
  }
  std::string ReducedParamsPath() const {
    return options_.reduced_params_path.empty() ? dem::DefaultReducedParamsPath() : options_.reduced_params_path;
  }


  circuit::Chain& ChainFor(const scene::Scene& s) { return ChainFor(Bench(s), ChainSettingsOf(s)); }
  circuit::Chain& ChainFor(const circuit::CheckedNetlist& bench, const ChainSettings& c) {
    // The bench as loaded (its canonical path): two scenes in different
    // folders may name different files with the same relative path.
    const std::string id = bench.path + Fmt("|%.9g", c.reltol) + Fmt("|%.9g", c.step_rel_tol) +
                           Fmt("|%.9g", c.tmax_s) + Fmt("|%.9g", c.limiter_tau_s) + "|" + c.method +
                           Fmt("|%.9g", c.temperature_c);
    if (!chain_ || chain_id_ != id) {
      circuit::Chain::Options o;
      o.bench_netlist = bench.path;  // absolute: confined and checked
      o.bench_lines = bench.lines;   // what ngspice gets: read and vetted by seedsim
      instances_.clear();
      o.reltol = c.reltol;
      o.external_step_rel_tol = c.step_rel_tol;
      o.max_step_s = c.tmax_s;
      o.external_filter_tau_s = c.limiter_tau_s;
      if (c.method != "trap") o.extra_netlist_lines.push_back(".options method=" + c.method);
      for (const std::string& l : circuit::TemperatureLines(c.temperature_c)) o.extra_netlist_lines.push_back(l);
      chain_ = std::make_unique<circuit::Chain>(o);
      chain_id_ = id;
    }
    return *chain_;
  }

  // Names a point in warnings and errors (not an input of any result).
  struct Where {
    const std::string& scene_name;
    const std::string& scene_path;
  };

  static spice::Waveform Debiased(const spice::Waveform& w) {
    spice::Waveform d = w;
    for (double& v : d.values) v -= kBenchSensorBiasV;
    return d;
  }

  // The reading of the block the sensors give, from `in` and the cycles it
  // averages only: split when it can, else by shooting (or fixed point)
  // through the convergence recovery ladder; node waveforms and spectra
  // when asked for.
  CircuitResult ReadCircuit(const CircuitInputs& in, int average_cycles, const circuit::CheckedNetlist& bench,
                            Where where, const SensorStage& sensors, const spice::Waveform& seed_force) {
    circuit::Chain& chain = ChainFor(bench, in.chain);
    std::map<std::string, double> params = in.params;
    params.emplace("rsens1", in.sensors.sensor.output_impedance_ohm);
    params.emplace("rsens2", in.sensors.sensor.output_impedance_ohm);
    chain.SetParams(params);
    const spice::Waveform s1 = Debiased(sensors.sig.sensor1_v), s2 = Debiased(sensors.sig.sensor2_v);
    const circuit::ReadingOptions ro = ReadingOptionsOf(in, average_cycles);
    std::string fallback_note;
    if (in.reading_method == "split") {
      if (std::optional<circuit::ReadingResult> split =
              ReadSplit(in, average_cycles, bench, where, params, s1, s2, &fallback_note)) {
        CircuitResult r = CircuitResultOf(*split, 0);
        r.reading_path = "split";
        return r;
      }
    }
    Progress("  circuit: ngspice transient");
    Shooting sh = MeasureWithRecovery(chain, params, s1, s2, ro, where);
    circuit::ReadingResult& rr = sh.rr;
    // Each stage's swing over the reading's block, for margins to the rails.
    for (const char* node : kStageNodes) {
      const std::string v = std::string("v(") + node + ")";
      if (!rr.last_tran.has(v)) continue;
      const auto [mn, mx] = std::minmax_element(rr.last_tran.at(v).real.begin(), rr.last_tran.at(v).real.end());
      rr.node_swing_v[node] = {*mn, *mx};
    }
    CircuitResult r = CircuitResultOf(rr, sh.rung);
    r.reading_path = ro.method == circuit::ReadingOptions::Method::kFixedPoint ? "fixed_point" : "shooting";
    r.reading_path_note = fallback_note;
    if (!in.node_waveforms.empty()) {
      r.node_time_s = rr.last_tran.at("time").real;
      for (const auto& v : in.node_waveforms) {
        if (!rr.last_tran.has(v))
          throw scene::SceneError(where.scene_path, 0, "outputs.node_waveforms", "no vector '" + v + "' in the chain's results");
        r.node_values[v] = rr.last_tran.at(v).real;
      }
    }
    if (in.want_spectra)
      r.spectra = Spectra(in, average_cycles, sensors, seed_force, sh.rescue ? *sh.rescue : chain, rr);
    return r;
  }

  // The shooting (or fixed-point) reading's options; a split reading that
  // falls back reads by shooting.
  static circuit::ReadingOptions ReadingOptionsOf(const CircuitInputs& in, int average_cycles) {
    circuit::ReadingOptions ro;
    ro.freq_hz = in.sensors.freq_hz;
    ro.warm_start = in.warm_start;
    ro.max_cycles = in.settle_max_cycles;
    ro.block_cycles = ro.average_cycles = average_cycles;
    ro.settle_tol_v = in.settle_tol_v;
    ro.method = in.reading_method == "fixed_point" ? circuit::ReadingOptions::Method::kFixedPoint
                                                   : circuit::ReadingOptions::Method::kShooting;
    ro.coarse_factor = in.coarse_factor;
    ro.warm_cycles = in.warm_cycles;
    ro.fine_tail_cycles = in.fine_tail_cycles;
    ro.coarse_blocks = in.coarse_blocks;
    return ro;
  }

  struct Shooting {
    circuit::ReadingResult rr;
    int rung = 0;                             // the recovery rung that succeeded
    std::unique_ptr<circuit::Chain> rescue;   // the chain of that rung (none: the scene's)
  };
  // Convergence recovery ladder: the scene's settings; then more gmin and
  // source stepping and iterations; then also a 10x smaller maximum step;
  // then a clear error naming every rung tried and what failed last.
  Shooting MeasureWithRecovery(circuit::Chain& chain, const std::map<std::string, double>& params,
                               const spice::Waveform& s1, const spice::Waveform& s2, const circuit::ReadingOptions& ro,
                               Where where) {
    Shooting sh;
    circuit::Chain* used = &chain;
    std::string tried = "scene settings";
    for (;; ++sh.rung) {
      try {
        sh.rr = circuit::MeasureReading(*used, s1, s2, ro);
        return sh;
      } catch (const spice::SpiceError& e) {
        if (e.kind() != spice::ErrorKind::kConvergence) throw;
        if (sh.rung == 2)
          throw spice::SpiceError(spice::ErrorKind::kConvergence,
                                  "no convergence after the recovery ladder (" + tried + "); last failure: " + e.what(),
                                  e.context(), e.log());
        circuit::Chain::Options o = chain.options();
        o.extra_netlist_lines.push_back(".options gminsteps=100 srcsteps=100 itl1=500 itl4=100");
        tried += ", gmin/source stepping 100 steps";
        if (sh.rung == 1) {
          o.max_step_s /= 10;
          tried += Fmt(" + tmax %.3g s", o.max_step_s);
        }
        const std::string first_line = std::string(e.what()).substr(0, std::string(e.what()).find('\n'));
        Warn(where.scene_name + ": ngspice did not converge (" + first_line + "); retrying with " +
             tried.substr(tried.rfind(", ") + 2));
        sh.rescue = std::make_unique<circuit::Chain>(o);
        sh.rescue->SetParams(params);
        used = sh.rescue.get();
      }
    }
  }

  // The circuit-stage record of a reading, whatever its path.
  static CircuitResult CircuitResultOf(const circuit::ReadingResult& rr, int rung) {
    CircuitResult r;
    r.recovery_rung = rung;
    r.reading_v = rr.reading_v;
    r.settled = rr.settled;
    r.cycles_simulated = rr.cycles_simulated;
    r.time_points = long(rr.time_points);
    r.ac_points = long(rr.ac_points);
    r.circuit_wall_s = rr.wall_s;
    r.error_estimate_v = rr.error_estimate_v;
    r.stage_swing_v = rr.node_swing_v;
    if (rr.reading_path == "split") {
      r.guard_margin_v = rr.guard_margin_v;
      r.guard_slew_fraction = rr.guard_slew_fraction;
    }
    return r;
  }

  // The split reading of the scene's block (circuit/split_reading.h), or
  // nothing when the scene needs the whole chain in one transient (another
  // bench, node waveforms, spectra), the front end is outside its linear
  // range, or the back end did not converge: `why` says which, and the caller
  // reads by shooting.
  std::optional<circuit::ReadingResult> ReadSplit(const CircuitInputs& in, int average_cycles,
                                                  const circuit::CheckedNetlist& bench, Where where,
                                                  const std::map<std::string, double>& params,
                                                  const spice::Waveform& s1, const spice::Waveform& s2,
                                                  std::string* why) {
    const circuit::SplitBench split_bench;
    std::error_code ec;
    if (fs::weakly_canonical(bench.path, ec) != fs::weakly_canonical(circuit::DataPath(split_bench.bench_netlist), ec)) {
      *why = "the split reading has no description of the bench " + in.bench_netlist + "; read by shooting";
      return std::nullopt;
    }
    if (!in.node_waveforms.empty() || in.want_spectra) {
      *why = "node waveforms and spectra need the whole chain in one transient; read by shooting";
      return std::nullopt;
    }
    Progress("  circuit: ngspice .ac + transient (split)");
    circuit::SplitOptions so;
    so.freq_hz = in.sensors.freq_hz;
    so.block_cycles = average_cycles;
    so.reltol = in.chain.reltol;
    so.fine_max_step_s = in.split_fine_step_s;
    so.coarse_max_step_s = in.split_coarse_step_s;
    so.ac_points_per_decade = in.split_ac_points_per_decade;
    so.rail_margin_v = in.split_rail_margin_v;
    so.settle_tol_v = in.settle_tol_v;
    try {
      circuit::SplitChain& split = SplitFor(in.chain);
      split.SetParams(params);
      circuit::ReadingResult r = split.Measure(s1, s2, so);
      if (r.reading_path == "split") return r;
      *why = r.path_note + "; read by shooting";
    } catch (const spice::SpiceError& e) {
      if (e.kind() != spice::ErrorKind::kConvergence && e.kind() != spice::ErrorKind::kFatal) throw;
      const std::string first = std::string(e.what()).substr(0, std::string(e.what()).find('\n'));
      *why = "the split reading's back end failed (" + first + "); read by shooting";
    }
    Warn(where.scene_name + ": " + *why);
    return std::nullopt;
  }

  circuit::SplitChain& SplitFor(const ChainSettings& c) {
    const std::string id = c.method + Fmt("|%.9g", c.temperature_c);
    if (!split_ || split_id_ != id) {
      circuit::SplitChain::Options o;
      if (c.method != "trap") o.extra_netlist_lines.push_back(".options method=" + c.method);
      for (const std::string& l : circuit::TemperatureLines(c.temperature_c)) o.extra_netlist_lines.push_back(l);
      split_ = std::make_unique<circuit::SplitChain>(o);
      split_id_ = id;
    }
    return *split_;
  }

  // Spectra of the force, each sensor and each stage output over the last
  // whole cycles, and the inertia residue after the difference amplifier:
  // the diff-amp output at f for an inertia-only drive (no seeds, no noise)
  // against the seeds' part in the full run.
  CircuitSpectra Spectra(const CircuitInputs& in, int average_cycles, const SensorStage& sensors,
                         const spice::Waveform& seed_force, circuit::Chain& chain, const circuit::ReadingResult& rr) {
    const double f = in.sensors.freq_hz;
    // The last 4 cycles, or the whole last block when the reading averages fewer.
    const int cycles = std::min(4, average_cycles);
    const double dt = seed_force.dt_s;
    CircuitSpectra out;
    auto put = [&](const std::string& name, const analysis::Spectrum& sp) {
      if (out.freq_hz.empty()) out.freq_hz = sp.freq_hz;
      std::vector<double> mag(sp.amplitude.size());
      for (std::size_t i = 0; i < mag.size(); ++i) mag[i] = std::abs(sp.amplitude[i]);
      out.amplitude[name] = std::move(mag);
    };
    auto spectrum = [&](const std::vector<double>& x) {
      return analysis::AmplitudeSpectrum(analysis::LastWholeCycles(x, dt, f, cycles), dt);
    };
    const sensors::SensorSignals& sig = sensors.sig;
    const analysis::Spectrum sf = spectrum(seed_force.values), si = spectrum(sig.inertia_n.values);
    put("force_n", sf);
    put("inertia_n", si);
    put("sensor1_v", spectrum(sig.sensor1_v.values));
    put("sensor2_v", spectrum(sig.sensor2_v.values));
    // Stage outputs: resample ngspice's non-uniform points on the force grid.
    const auto& t = rr.last_tran.at("time").real;
    const std::size_t n = std::size_t(std::llround(cycles / f / dt));
    const double t_from = t.back() - double(n) * dt;
    for (const char* node : kStageNodes)
      put(std::string(node) + "_v", analysis::AmplitudeSpectrum(analysis::Resample(t, rr.last_tran.at(node).real, t_from, dt, n), dt));
    // ψ: phase of the seed force's fundamental relative to the inertia force's.
    out.psi_deg = std::arg(sf.At(f) / si.At(f)) * 180.0 / std::numbers::pi;
    const std::complex<double> residual = InertiaOnlyDiffAmp(in, average_cycles, sensors, seed_force, chain);
    const std::complex<double> total = DiffAmpAt(rr.last_tran, f, dt);
    out.residual_inertia_v = std::abs(residual);
    out.seed_signal_v = std::abs(total - residual);
    return out;
  }

  // The diff-amp output's component at f over the last two cycles of `tran`.
  static std::complex<double> DiffAmpAt(const spice::AnalysisResult& tran, double f, double dt) {
    const std::size_t m = std::size_t(std::llround(2 / f / dt));
    const auto& tt = tran.at("time").real;
    const auto y = analysis::Resample(tt, tran.at("v(out_diff)").real, tt.back() - double(m) * dt, dt, m);
    return analysis::AmplitudeSpectrum(y, dt).At(f);
  }

  // Inertia-only drive: the same sensors, zero seed force, no noise; the
  // diff-amp output's component at f.
  std::complex<double> InertiaOnlyDiffAmp(const CircuitInputs& in, int average_cycles, const SensorStage& sensors,
                                          const spice::Waveform& seed_force, circuit::Chain& chain) {
    const double f = in.sensors.freq_hz;
    spice::Waveform zero = seed_force;
    std::fill(zero.values.begin(), zero.values.end(), 0.0);
    sensors::SensorPairOptions so = in.sensors.PairOptions();
    so.sensor1.noise_v_per_sqrt_hz = so.sensor2.noise_v_per_sqrt_hz = 0.0;
    const sensors::SensorSignals inertia_only = sensors::SimulateSensors(zero, sensors.vib, so);
    chain.SetInitialConditions({});
    // The difference amplifier settles within milliseconds; the sensor waveforms cover the circuit's cycles.
    const int diff_cycles = std::min(3, std::max(in.warm_cycles, average_cycles));
    const circuit::Chain::Result io = chain.Run(Debiased(inertia_only.sensor1_v), Debiased(inertia_only.sensor2_v),
                                                diff_cycles / f, 1.0 / f, {"v(out_diff)"});
    return DiffAmpAt(io.tran, f, seed_force.dt_s);
  }
  Options options_;
  progress::Reporter* reporter_ = nullptr;  // during Run
  dem::ForceCache force_cache_;
  ContentCache circuit_cache_;
  std::unique_ptr<circuit::Chain> chain_;
  std::string chain_id_;
  std::unique_ptr<circuit::SplitChain> split_;
  std::string split_id_;
  std::set<std::string> instances_;                          // of chain_'s circuit (lower case)
  std::map<std::string, circuit::CheckedNetlist> benches_;   // scene path + netlist -> checked file
  std::unique_ptr<dem::ReducedParams> reduced_params_;
};

Pipeline::Pipeline(Options options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Pipeline::~Pipeline() = default;
RunResult Pipeline::Run(const scene::Scene& scene) { return impl_->Run(scene); }
Pipeline::ChainInputs Pipeline::ChainInputsFor(const scene::Scene& scene, double sma_g_cm2) {
  return impl_->ChainInputsFor(scene, sma_g_cm2);
}
dem::ForceWaveform Pipeline::ReadingForce(const scene::Scene& scene, double sma_g_cm2) {
  return impl_->ReadingForce(scene, sma_g_cm2);
}
void Pipeline::WriteInto(std::string dir) { impl_->write_dir_ = std::move(dir); }
std::set<std::string> Pipeline::AlterableInstances(const scene::Scene& scene) { return impl_->AlterableInstances(scene); }
analysis::CycleScatter Pipeline::PilotScatter(const scene::Scene& scene, double sma_g_cm2) {
  return impl_->PilotScatter(scene, sma_g_cm2);
}
int Pipeline::AutoAverageCycles(const analysis::CycleScatter& sc, const scene::Scene& s) {
  if (sc.cycles < 3) return s.average_cycles;
  return std::clamp(sc.CyclesForBudget(s.scatter_budget_rel, s.max_average_cycles), s.average_cycles,
                    s.max_average_cycles);
}

}  // namespace seedsim::pipeline
