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
#include "circuit/chain.h"
#include "circuit/data_dir.h"
#include "circuit/netlist_check.h"
#include "circuit/reading.h"
#include "circuit/split_reading.h"
#include "circuit/temperature.h"
#include "dem/force_cache.h"
#include "dem/force_model.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"
#include "pipeline/cache_limit.h"
#include "pipeline/content_cache.h"
#include "pipeline/manifest.h"
#include "sensors/sensor_pair.h"

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {

// Version of the circuit-stage cache layout and of the reading procedure:
// bump when MeasureReading or the stored fields change.
// 2: force figures stored with the result; 3: shooting reading; 4: the block
// starts in the flight phase, and the stored scatter comes from the
// chain-filtered trough series (analysis/scatter.h); 5: the block is cut from
// the sensors' outputs over the whole record.
// 6: the split reading (circuit.reading_method = "split", the default) and
// the path a reading took.
constexpr int kCircuitStageVersion = 6;
// Version of the auto-averaging choice (pilot record, cycle rule), keyed in auto mode only.
// 2: the pilot and the reading carry the fitted fluctuation; 3: the cycles
// follow the trough series' scatter.
constexpr int kAutoAveragingVersion = 3;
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
    const dem::ForceRequest req = ForceRequestFor(s, sma);
    const std::string model = s.force_model == "cached" ? "reduced" : s.force_model;
    const std::string key = dem::ForceCache::KeyFor(req, model, ForceModelId(model));
    return sma == 0.0 ? EmptyTray(req) : force_cache_.GetOrCompute(key, [&] {
      return model == "full" ? dem::RunFullDem(req) : dem::RunReducedModel(req, Reduced());
    });
  }
  Pipeline::ChainInputs ChainInputsFor(const scene::Scene& scene_in, double sma) {
    const scene::Scene s = ForReading(scene_in, sma);
    const dem::ForceWaveform force = ForceOfReading(s, sma);
    const double area_scale = AreaScale(s);
    const sensors::SensorSignals sig = BlockSignals(s, force, ReadingBlock(force, s.freq_hz, CircuitCycles(s)));
    Pipeline::ChainInputs in{sig.sensor1_v, sig.sensor2_v, force.weight_n * area_scale, s.average_cycles};
    for (double& v : in.sensor1_v.values) v -= kBenchSensorBiasV;
    for (double& v : in.sensor2_v.values) v -= kBenchSensorBiasV;
    return in;
  }
  analysis::CycleScatter PilotScatter(const scene::Scene& s, double sma) {
    const std::string model = s.force_model == "cached" ? "reduced" : s.force_model;
    const dem::ForceRequest req = PilotRequest(s, sma);
    bool hit = false;
    const dem::ForceWaveform pilot = GetForce(s, req, ForceKeyFor(s, req, model), model, &hit, model == "full");
    return analysis::EstimateCycleScatter(ScaledForce(pilot, AreaScale(s)), s.freq_hz);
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

  dem::ForceRequest ForceRequestFor(const scene::Scene& s, double sma) const {
    dem::ForceRequest r;
    r.seed_type = s.seed_type;
    r.freq_hz = s.freq_hz;
    r.amp_m = s.amp_mm * 1e-3;
    r.sma_g_cm2 = sma;
    r.duration_s = s.duration_s > 0 ? s.duration_s : RecordCycles(s) / s.freq_hz;
    r.seed = s.force_seed;
    r.patch_m = s.patch_mm * 1e-3;
    r.sample_hz = s.sample_hz;
    r.spheres_per_seed = s.spheres_per_seed;
    r.threads = s.dem_threads;
    r.warmup_cycles = s.warmup_cycles;
    for (int k = 0; k < 3; ++k) r.direction[k] = s.direction[std::size_t(k)];
    // The reduced model's expected force: no width scatter, no landing
    // jitter. A fixed-mode reading is the expected reading; what the bed's
    // fluctuation adds is the pilot's business (PilotRequest, FluctuatingRequest).
    // Except the momentum transfer between landings (thick beds at high Γ
    // only, models/reduced/README.md): the envelope detector holds the hard
    // landings that follow a skipped one, so the bed's mean reading there
    // is not the reading of its mean force; the record carries it.
    r.width_scatter = false;
    r.stored_momentum = false;
    r.momentum_transfer = true;
    return r;
  }
  // The reduced model with the bed's fluctuation as fitted to the full DEM:
  // the impact's width scatter and the stored momentum (landing jitter).
  dem::ForceRequest FluctuatingRequest(const scene::Scene& s, double sma) const {
    dem::ForceRequest r = ForceRequestFor(s, sma);
    r.width_scatter = true;
    r.stored_momentum = true;
    // Written from the flight phase, so that the model's balance holds for
    // every whole cycle of the block (ReadingBlock then reads it from its
    // start): with the landings jittered, a window from phase 0 would cut a
    // varying share of its end landings, and the balance over that window
    // would scale every impulse of the block (8-cycle readings at 13 Hz /
    // 5 mm, κ 1.0, scattered 3.5 % from that alone). The expected force is
    // periodic, so its record stays at phase 0.
    r.window_in_flight = true;
    return r;
  }

  // Cycles of force the circuit stage replays (see reading.h), as one block.
  static int CircuitCycles(const scene::Scene& s) {
    return std::max(s.warm_cycles, s.average_cycles);
  }
  // Whole cycles of a reading's force record: one more than the block, so
  // the block can start in the flight phase (reading_block.h).
  static int RecordCycles(const scene::Scene& s) { return CircuitCycles(s) + 1; }

  // Whole cycles of the auto-averaging pilot record (at least a reading's record at the scene's average_cycles).
  static int PilotCycles(const scene::Scene& s) { return std::max(s.scatter_pilot_cycles, RecordCycles(s)); }


  // The auto-averaging pilot's force request: the scene's, PilotCycles long.
  // The pilot stands for what the bed delivers from window to window: with
  // the reduced model, the fluctuation fitted to the full DEM is on (the
  // impact's width scatter and the stored momentum), so the scatter estimate
  // and the averaging time follow the DEM's statistics. (The full DEM carries
  // its own.) A fixed-mode reading's own record is the expected force: the
  // calibration curves are those of the expected reading.
  dem::ForceRequest PilotRequest(const scene::Scene& s, double sma) const {
    dem::ForceRequest req = FluctuatingRequest(s, sma);
    req.duration_s = PilotCycles(s) / s.freq_hz;
    return req;
  }

  // Patch force -> force on the tray area carried by sensor 1.
  static double AreaScale(const scene::Scene& s) {
    return (s.sensor_area_cm2 * 1e-4) / (s.patch_mm * s.patch_mm * 1e-6);
  }

  // The force cache key of `req` under the scene's force model; "cached":
  // whichever model already computed this request (the full DEM first).
  std::string ForceKeyFor(const scene::Scene& s, const dem::ForceRequest& req, const std::string& model) const {
    std::string key = dem::ForceCache::KeyFor(req, model, ForceModelId(model));
    if (s.force_model == "cached") {
      const std::string full_key = dem::ForceCache::KeyFor(req, "full", ForceModelId("full"));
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
  static sensors::SensorSignals BlockSignals(const scene::Scene& s, const dem::ForceWaveform& record,
                                            const ReadingBlockResult& block) {
    const sensors::Vibration vib{s.freq_hz, s.amp_mm * 1e-3 * s.direction[2]};
    sensors::SensorSignals sig = sensors::SimulateSensors(ScaledForce(record, AreaScale(s)), vib, SensorOptions(s));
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

  PointResult RunPoint(const scene::Scene& scene_in, double sma, const std::string& suffix) {
    const scene::Scene s = ForReading(scene_in, sma);
    PointResult p;
    p.sma_g_cm2 = sma;
    const fs::path final_dir = fs::path(options_.out_dir) / s.name;
    const fs::path out_dir = write_dir_.empty() ? final_dir : fs::path(write_dir_);
    auto named = [&](const std::string& path) { return (final_dir / fs::path(path).filename()).string(); };
    const bool need_circuit = NeedsCircuit(s);
    p.averaging = s.averaging == "auto" && need_circuit ? "auto" : "fixed";
    p.scatter_budget_rel = s.scatter_budget_rel;

    // --- keys (cheap: no stage has to run to know them) ---------------------
    const std::string model = s.force_model == "cached" ? "reduced" : s.force_model;
    // Auto averaging: the circuit result is a function of the pilot force
    // record (its key) and the averaging keys; the record the reading uses is
    // known only once the pilot's scatter has chosen the cycles.
    const bool auto_avg = s.averaging == "auto" && need_circuit;
    const dem::ForceRequest pilot_req = PilotRequest(s, sma);
    const std::string pilot_key = auto_avg ? ForceKeyFor(s, pilot_req, model) : std::string();
    dem::ForceRequest req = ForceRequestFor(s, sma);
    std::string force_key = auto_avg ? std::string() : ForceKeyFor(s, req, model);
    KeyBuilder ck;
    ck.Add("version", kCircuitStageVersion)
        .Add("force", auto_avg ? pilot_key : force_key)
        .Add("files", NeedsCircuit(s) ? CircuitFilesHash(Bench(s).path, Bench(s).files) : std::string())
        .Add("bench", s.bench_netlist)
        .Add("sensor_area_cm2", s.sensor_area_cm2)
        .Add("reltol", s.reltol)
        .Add("step_rel_tol", s.step_rel_tol)
        .Add("tmax_s", s.tmax_s)
        .Add("limiter_tau_s", s.limiter_tau_s)
        .Add("method", s.method)
        .Add("reading_method", s.reading_method)
        .Add("split_fine_step_s", s.reading_method == "split" ? s.split_fine_step_s : 0.0)
        .Add("split_coarse_step_s", s.reading_method == "split" ? s.split_coarse_step_s : 0.0)
        .Add("split_ac_points_per_decade", s.reading_method == "split" ? s.split_ac_points_per_decade : 0)
        .Add("split_rail_margin_v", s.reading_method == "split" ? s.split_rail_margin_v : 0.0)
        .Add("coarse_factor", s.coarse_factor)
        .Add("warm_cycles", s.warm_cycles)
        .Add("fine_tail_cycles", s.fine_tail_cycles)
        .Add("coarse_blocks", s.coarse_blocks)
        .Add("warm_start", s.warm_start ? 1.0 : 0.0)
        .Add("settle_max_cycles", s.settle_max_cycles)
        .Add("average_cycles", s.average_cycles)
        .Add("settle_tol_v", s.settle_tol_v);
    // coarse_blocks = 0 with coarse_factor > 1 once read every block at
    // coarse accuracy (circuit/reading.cc): such entries get new keys, every
    // other entry keeps its own.
    if (s.coarse_blocks == 0 && s.coarse_factor > 1.0) ck.Add("no_coarse_runs", 1.0);
    if (s.temperature_c != circuit::kNominalTemperatureC) ck.Add("temperature_c", s.temperature_c);  // 27: old keys
    if (auto_avg)  // only in auto mode, so fixed-mode entries keep their keys
      ck.Add("averaging", s.averaging)
          .Add("version_auto", kAutoAveragingVersion)
          .Add("scatter_budget_rel", s.scatter_budget_rel)
          .Add("max_average_cycles", s.max_average_cycles)
          .Add("scatter_pilot_cycles", s.scatter_pilot_cycles);
    AddSensorKey(ck, s);
    for (const auto& [name, v] : s.params) ck.Add("param:" + name, v);
    for (const auto& v : s.node_waveforms) ck.Add("node", v);
    ck.Add("spectra", s.want_spectra ? 1.0 : 0.0);
    const std::string circuit_key = ck.Hex();        // the entry's name, in the stage records
    const std::string& circuit_key_text = ck.Text();  // every input: what the cache stores and checks

    // --- circuit result from the cache? --------------------------------------
    std::optional<Blob> circuit_blob;
    if (need_circuit && options_.cache_circuit) circuit_blob = circuit_cache_.Get("circuit", circuit_key_text);
    if (circuit_blob && auto_avg && !circuit_blob->scalars.count("averaged_cycles")) circuit_blob.reset();
    const bool need_sensors = (need_circuit && !circuit_blob) || s.want_sensor_csv;
    const bool need_force = need_sensors || s.want_force_csv;
    const double area_scale = AreaScale(s);

    // --- averaging: the cycles the reading averages ------------------------------
    // Fixed: the scene's. Auto: the fewest meeting the scatter budget on the
    // pilot record's estimate (or the cached result's choice).
    int averaged_cycles = s.average_cycles;
    analysis::CycleScatter pilot_scatter;
    std::optional<dem::ForceWaveform> pilot;
    double pilot_wall_s = 0.0;
    bool pilot_hit = false;
    if (auto_avg) {
      if (circuit_blob) {
        averaged_cycles = int(circuit_blob->scalars.at("averaged_cycles"));
      } else {
        const auto t0 = Clock::now();
        Progress("  force: pilot record for the scatter estimate");
        pilot = GetForce(s, pilot_req, pilot_key, model, &pilot_hit, model == "full");
        pilot_scatter = analysis::EstimateCycleScatter(ScaledForce(*pilot, area_scale), s.freq_hz);
        averaged_cycles = Pipeline::AutoAverageCycles(pilot_scatter, s);
        pilot_wall_s = Seconds(t0);
      }
    }
    // The circuit stage's scene: the scene with the cycles actually averaged.
    scene::Scene rs = s;
    rs.average_cycles = averaged_cycles;
    p.average_cycles = averaged_cycles;
    p.average_s = averaged_cycles / s.freq_hz;
    if (auto_avg) {
      req = FluctuatingRequest(rs, sma);  // an auto-mode reading averages what the bed delivers, as its pilot
      // The reading's record: the pilot's first cycles when they cover what
      // the circuit replays, else a record of its own of that length.
      force_key = RecordCycles(rs) <= PilotCycles(s) ? pilot_key : ForceKeyFor(s, req, model);
    }

    // --- force ----------------------------------------------------------------
    dem::ForceWaveform force;
    if (need_force) {
      const auto t0 = Clock::now();
      bool hit = false;
      if (auto_avg && force_key == pilot_key) {
        if (!pilot) pilot = GetForce(s, pilot_req, pilot_key, model, &pilot_hit, model == "full");
        force = FirstCycles(*pilot, s.freq_hz, RecordCycles(rs));
        hit = pilot_hit;
      } else {
        force = GetForce(s, req, force_key, model, &hit);
      }
      p.stages.push_back({"force", hit ? "reused" : "computed", Seconds(t0) + pilot_wall_s, force_key});
      p.seed_count = force.seed_count;
      p.in_validated_range = force.in_validated_range;
      p.range_note = force.range_note;
    } else {
      p.stages.push_back({"force", "skipped", 0.0, force_key});
    }

    // The sensor model puts the floor at z = A sin(2πft) with t from the
    // start of the written window: check the force generator agrees.
    if (need_force && !force.floor_z_m.empty()) {
      const double w = 2 * std::numbers::pi * s.freq_hz;
      for (std::size_t i : {std::size_t(0), force.floor_z_m.size() / 3}) {
        const double expected = req.amp_m * req.direction[2] * std::sin(w * force.t_s[i]);
        if (std::fabs(force.floor_z_m[i] - expected) > 1e-6 * req.amp_m)
          throw std::runtime_error("force waveform's floor phase does not start at z = 0 rising (t = " +
                                   Fmt("%.9g", force.t_s[i]) + " s)");
      }
    }
    // Scale the patch force to the tray area carried by sensor 1 (area_scale).
    // The circuit sees the reading's block (reading_block.h), cut from the
    // sensors' outputs over the whole record (so the sensors' filters are
    // running where the block starts).
    spice::Waveform seed_force;
    ReadingBlockResult block;
    if (need_force) {
      block = ReadingBlock(force, s.freq_hz, CircuitCycles(rs));
      seed_force = ScaledForce(block.force, area_scale);
      p.weight_n = force.weight_n * area_scale;
      p.sma_bed_g_cm2 = BedSma(p.weight_n, s.sensor_area_cm2);
      p.mean_force_n = block.force.mean_force_n * area_scale;
    }

    // --- sensors --------------------------------------------------------------
    sensors::SensorSignals sig;
    // The block's tray phase, for what re-simulates the sensors on the block (spectra).
    const sensors::Vibration vib{s.freq_hz, s.amp_mm * 1e-3 * s.direction[2], block.start_s};
    if (need_sensors) {
      const auto t0 = Clock::now();
      sig = BlockSignals(s, force, block);
      p.stages.push_back({"sensors", "computed", Seconds(t0), ""});
    } else {
      p.stages.push_back({"sensors", "skipped", 0.0, ""});
    }

    // --- circuit ----------------------------------------------------------------
    if (need_circuit) {
      const auto t0 = Clock::now();
      if (circuit_blob) {
        p.stages.push_back({"circuit", "reused", Seconds(t0), circuit_key});
      } else {
        circuit_blob = RunCircuit(rs, sig, seed_force, vib);
        circuit_blob->scalars["force_in_validated_range"] = p.in_validated_range ? 1.0 : 0.0;
        // The force figures, so a reused circuit result reports them too.
        circuit_blob->scalars["weight_n"] = p.weight_n;
        circuit_blob->scalars["mean_force_n"] = p.mean_force_n;
        circuit_blob->scalars["seed_count"] = p.seed_count;
        {
          // Auto: the pilot's estimate (what chose the cycles); fixed: the record's own cycles.
          const analysis::CycleScatter sc =
              auto_avg ? pilot_scatter : analysis::EstimateCycleScatter(seed_force, s.freq_hz);
          if (auto_avg) circuit_blob->scalars["averaged_cycles"] = averaged_cycles;
          circuit_blob->scalars["scatter_cycles"] = sc.cycles;
          circuit_blob->scalars["cycle_scatter_rel"] = sc.cycle_rel;
          circuit_blob->scalars["scatter_lag1"] = sc.lag1_correlation;
        }
        // The sensors' margins to the front-end rails, so a reused result reports them too.
        circuit_blob->scalars["sensor1_min_v"] = sig.clip1.min_v;
        circuit_blob->scalars["sensor1_max_v"] = sig.clip1.max_v;
        circuit_blob->scalars["sensor2_min_v"] = sig.clip2.min_v;
        circuit_blob->scalars["sensor2_max_v"] = sig.clip2.max_v;
        circuit_blob->scalars["sensor_clipped_samples"] = double(sig.clip1.clipped_samples + sig.clip2.clipped_samples);
        circuit_blob->strings["force_range_note"] = p.range_note;
        if (options_.cache_circuit) circuit_cache_.Put("circuit", circuit_key_text, *circuit_blob);
        p.stages.push_back({"circuit", "computed", Seconds(t0), circuit_key});
      }
      const Blob& b = *circuit_blob;
      if (b.scalars.count("force_in_validated_range")) {
        p.in_validated_range = b.scalars.at("force_in_validated_range") != 0.0;
        p.range_note = b.strings.count("force_range_note") ? b.strings.at("force_range_note") : "";
      }
      if (b.scalars.count("weight_n")) {
        p.weight_n = b.scalars.at("weight_n");
        p.sma_bed_g_cm2 = BedSma(p.weight_n, s.sensor_area_cm2);
      }
      if (b.scalars.count("mean_force_n")) p.mean_force_n = b.scalars.at("mean_force_n");
      if (b.scalars.count("seed_count")) p.seed_count = int(b.scalars.at("seed_count"));
      for (const char* node : kStageNodes)
        if (b.scalars.count(std::string("stage_min_v:") + node))
          p.stage_swing_v[node] = {b.scalars.at(std::string("stage_min_v:") + node),
                                   b.scalars.at(std::string("stage_max_v:") + node)};
      if (b.scalars.count("scatter_cycles")) {
        p.scatter_cycles = int(b.scalars.at("scatter_cycles"));
        p.cycle_scatter_rel = b.scalars.at("cycle_scatter_rel");
        p.scatter_lag1 = b.scalars.at("scatter_lag1");
        analysis::CycleScatter sc;
        sc.cycles = p.scatter_cycles;
        sc.cycle_rel = p.cycle_scatter_rel;
        sc.lag1_correlation = p.scatter_lag1;
        p.reading_scatter_rel = sc.RelativeScatter(averaged_cycles);
        p.average_cycles_for_budget = sc.cycles >= 3 ? sc.CyclesForBudget(s.scatter_budget_rel) : 0;
        p.average_s_for_budget = p.average_cycles_for_budget / s.freq_hz;
        p.budget_met = sc.cycles >= 3 && p.reading_scatter_rel <= s.scatter_budget_rel;
        if (auto_avg && !p.budget_met) {
          const std::string m = Fmt("the reading's scatter %.3g %% of the seed signal", 100 * p.reading_scatter_rel) +
                                Fmt(" misses the budget of %.3g %%", 100 * s.scatter_budget_rel) + " at the cap of " +
                                std::to_string(s.max_average_cycles) + " cycles (circuit.max_average_cycles; " +
                                std::to_string(p.average_cycles_for_budget) + " would meet it)";
          p.warnings.push_back(m);
          Warn(s.name + Fmt(" sma %.3g: ", sma) + m);
        }
      }
      if (b.scalars.count("sensor1_min_v")) {
        p.has_sensor_margins = true;
        p.sensor_min_v = std::min(b.scalars.at("sensor1_min_v"), b.scalars.at("sensor2_min_v"));
        p.sensor_max_v = std::max(b.scalars.at("sensor1_max_v"), b.scalars.at("sensor2_max_v"));
        p.sensor_margin_low_v = p.sensor_min_v - s.rail_low_v;
        p.sensor_margin_high_v = s.rail_high_v - p.sensor_max_v;
        p.sensor_clipped_samples = long(b.scalars.at("sensor_clipped_samples"));
        if (p.sensor_clipped_samples > 0) {
          char m[256];
          std::snprintf(m, sizeof m,
                        "sensor front-end clipped %ld samples (outputs %.3g..%.3g V, rails %.3g..%.3g V): "
                        "the scene is outside the front-end's linear range",
                        p.sensor_clipped_samples, p.sensor_min_v, p.sensor_max_v, s.rail_low_v, s.rail_high_v);
          p.warnings.push_back(m);
          Warn(s.name + Fmt(" sma %.3g: ", sma) + m);
        }
      }
      if (s.want_spectra) {
        p.has_spectra = true;
        p.psi_deg = b.scalars.at("psi_deg");
        p.residual_inertia_v = b.scalars.at("residual_inertia_v");
        p.seed_signal_v = b.scalars.at("seed_signal_v");
        p.residual_inertia_rel = p.residual_inertia_v / p.seed_signal_v;
      }
      p.settled = b.scalars.at("settled") != 0.0;
      p.cycles_simulated = int(b.scalars.at("cycles_simulated"));
      p.time_points = b.scalars.count("time_points") ? long(b.scalars.at("time_points")) : 0;
      p.ac_points = b.scalars.count("ac_points") ? long(b.scalars.at("ac_points")) : 0;
      p.reading_path = b.strings.count("reading_path") ? b.strings.at("reading_path") : "shooting";
      p.reading_path_note = b.strings.count("reading_path_note") ? b.strings.at("reading_path_note") : "";
      if (b.scalars.count("guard_margin_v")) p.guard_margin_v = b.scalars.at("guard_margin_v");
      p.reading_error_estimate_v = b.scalars.count("error_estimate_v") ? b.scalars.at("error_estimate_v") : 0.0;
    } else {
      p.stages.push_back({"circuit", "skipped", 0.0, circuit_key});
    }

    // --- measurement -------------------------------------------------------------
    if (s.want_reading) {
      const auto t0 = Clock::now();
      p.has_reading = true;
      p.reading_v = circuit_blob->scalars.at("reading_v");
      if (!p.settled) {
        const std::string m = "the chain output did not settle within " + std::to_string(s.settle_max_cycles) + " cycles";
        p.warnings.push_back(m);
        Warn(s.name + Fmt(" sma %.3g: ", sma) + m);
      }
      p.stages.push_back({"measurement", "computed", Seconds(t0), ""});
    } else {
      p.stages.push_back({"measurement", "skipped", 0.0, ""});
    }

    // --- outputs -------------------------------------------------------------------
    const auto t0 = Clock::now();
    bool wrote = false;
    if (s.want_force_csv) {
      const std::string path = (out_dir / ("force" + suffix + ".csv")).string();
      std::vector<double> sensor_force(force.force_n.size());
      for (std::size_t i = 0; i < sensor_force.size(); ++i) sensor_force[i] = force.force_n[i] * area_scale;
      WriteFileAtomically(path, CsvHeaderAndRows({"t_s", "floor_z_m", "force_n", "sensor_force_n"},
                                                 {&force.t_s, &force.floor_z_m, &force.force_n, &sensor_force}));
      p.files.push_back(named(path));
      wrote = true;
    }
    if (s.want_sensor_csv) {
      const std::string path = (out_dir / ("sensors" + suffix + ".csv")).string();
      std::vector<double> t(sig.sensor1_v.values.size());
      for (std::size_t i = 0; i < t.size(); ++i) t[i] = sig.sensor1_v.t0_s + double(i) * sig.sensor1_v.dt_s;
      WriteFileAtomically(path, CsvHeaderAndRows({"t_s", "sensor1_v", "sensor2_v", "inertia_n", "residual_inertia_v"},
                                                 {&t, &sig.sensor1_v.values, &sig.sensor2_v.values,
                                                  &sig.inertia_n.values, &sig.residual_inertia_v.values}));
      p.files.push_back(named(path));
      wrote = true;
    }
    if (!s.node_waveforms.empty()) {
      const std::string path = (out_dir / ("nodes" + suffix + ".csv")).string();
      std::vector<std::string> header = {"t_s"};
      std::vector<const std::vector<double>*> cols = {&circuit_blob->arrays.at("time")};
      for (const auto& v : s.node_waveforms) {
        header.push_back(v + "_v");
        cols.push_back(&circuit_blob->arrays.at("node:" + v));
      }
      WriteFileAtomically(path, CsvHeaderAndRows(header, cols));
      p.files.push_back(named(path));
      wrote = true;
    }
    if (s.want_spectra) {
      const std::string path = (out_dir / ("spectra" + suffix + ".csv")).string();
      const Blob& b = *circuit_blob;
      std::vector<std::string> header = {"freq_hz"};
      std::vector<const std::vector<double>*> cols = {&b.arrays.at("spectrum:freq_hz")};
      for (const auto& [name, v] : b.arrays)
        if (name.rfind("spectrum:", 0) == 0 && name != "spectrum:freq_hz") {
          header.push_back(name.substr(9));
          cols.push_back(&v);
        }
      WriteFileAtomically(path, CsvHeaderAndRows(header, cols));
      p.files.push_back(named(path));
      wrote = true;
    }
    p.stages.push_back({"outputs", wrote ? "computed" : "skipped", Seconds(t0), ""});
    return p;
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
      std::fprintf(stderr, "seedsim: warning: %s\n", m.c_str());
  }

  const dem::ReducedParams& Reduced() {
    if (!reduced_params_) reduced_params_ = std::make_unique<dem::ReducedParams>(
                              dem::LoadReducedParams(ReducedParamsPath()));
    return *reduced_params_;
  }
  std::string ReducedParamsPath() const {
    return options_.reduced_params_path.empty() ? dem::DefaultReducedParamsPath() : options_.reduced_params_path;
  }

  static void AddSensorKey(KeyBuilder& k, const scene::Scene& s) {
    const auto& p = s.sensor;
    k.Add("S", p.sensitivity_v_per_n).Add("m", p.carried_mass_kg).Add("fn", p.natural_freq_hz)
        .Add("zeta", p.damping_ratio).Add("bias", p.output_bias_v).Add("zout", p.output_impedance_ohm)
        .Add("noise", p.noise_v_per_sqrt_hz).Add("noise_bw", s.noise_bandwidth_hz)
        .Add("noise_seed", double(s.noise_seed)).Add("fe_bw", s.frontend_bandwidth_hz)
        .Add("rail_lo", s.rail_low_v).Add("rail_hi", s.rail_high_v).Add("mm_S", s.mismatch_sensitivity_rel)
        .Add("mm_m", s.mismatch_mass_rel).Add("mm_fn", s.mismatch_natural_freq_rel)
        .Add("mm_phase", s.mismatch_phase_deg).Add("dir_z", s.direction[2]).Add("amp_mm", s.amp_mm)
        .Add("freq_hz", s.freq_hz);
  }

  static sensors::SensorPairOptions SensorOptions(const scene::Scene& s) {
    sensors::SensorPairOptions o = sensors::MismatchedPair(s.sensor, s.mismatch_sensitivity_rel, s.mismatch_mass_rel,
                                                           s.mismatch_natural_freq_rel, s.mismatch_phase_deg, s.freq_hz);
    o.noise_bandwidth_hz = s.noise_bandwidth_hz;
    o.noise_seed = s.noise_seed;
    o.frontend_bandwidth_hz = s.frontend_bandwidth_hz;
    o.rail_low_v = s.rail_low_v;
    o.rail_high_v = s.rail_high_v;
    o.sensor2.noise_v_per_sqrt_hz = s.sensor.noise_v_per_sqrt_hz;
    o.preroll_s = 1.0 / s.freq_hz;  // the tray has been vibrating before the record
    return o;
  }

  circuit::Chain& ChainFor(const scene::Scene& s) {
    // The bench as loaded (its canonical path): two scenes in different
    // folders may name different files with the same relative path.
    const std::string id = Bench(s).path + Fmt("|%.9g", s.reltol) + Fmt("|%.9g", s.step_rel_tol) +
                           Fmt("|%.9g", s.tmax_s) + Fmt("|%.9g", s.limiter_tau_s) + "|" + s.method +
                           Fmt("|%.9g", s.temperature_c);
    if (!chain_ || chain_id_ != id) {
      circuit::Chain::Options o;
      o.bench_netlist = Bench(s).path;  // absolute: confined and checked
      o.bench_lines = Bench(s).lines;   // what ngspice gets: read and vetted by seedsim
      instances_.clear();
      o.reltol = s.reltol;
      o.external_step_rel_tol = s.step_rel_tol;
      o.max_step_s = s.tmax_s;
      o.external_filter_tau_s = s.limiter_tau_s;
      if (s.method != "trap") o.extra_netlist_lines.push_back(".options method=" + s.method);
      for (const std::string& l : circuit::TemperatureLines(s.temperature_c)) o.extra_netlist_lines.push_back(l);
      chain_ = std::make_unique<circuit::Chain>(o);
      chain_id_ = id;
    }
    return *chain_;
  }

  Blob RunCircuit(const scene::Scene& s, const sensors::SensorSignals& sig, const spice::Waveform& seed_force,
                  const sensors::Vibration& vib) {
    circuit::Chain& chain = ChainFor(s);
    std::map<std::string, double> params = s.params;
    params.emplace("rsens1", s.sensor.output_impedance_ohm);
    params.emplace("rsens2", s.sensor.output_impedance_ohm);
    chain.SetParams(params);
    auto debias = [](const spice::Waveform& w) {
      spice::Waveform d = w;
      for (double& v : d.values) v -= kBenchSensorBiasV;
      return d;
    };
    const spice::Waveform s1 = debias(sig.sensor1_v), s2 = debias(sig.sensor2_v);
    circuit::ReadingOptions ro;
    ro.freq_hz = s.freq_hz;
    ro.warm_start = s.warm_start;
    ro.max_cycles = s.settle_max_cycles;
    ro.block_cycles = ro.average_cycles = s.average_cycles;
    ro.settle_tol_v = s.settle_tol_v;
    ro.method = s.reading_method == "fixed_point" ? circuit::ReadingOptions::Method::kFixedPoint
                                                   : circuit::ReadingOptions::Method::kShooting;
    ro.coarse_factor = s.coarse_factor;
    ro.warm_cycles = s.warm_cycles;
    ro.fine_tail_cycles = s.fine_tail_cycles;
    ro.coarse_blocks = s.coarse_blocks;
    circuit::ReadingResult rr;
    std::string fallback_note;
    if (s.reading_method == "split") {
      if (std::optional<circuit::ReadingResult> split = ReadSplit(s, params, s1, s2, &fallback_note)) {
        Blob b = CircuitBlob(s, *split, 0);
        b.strings["reading_path"] = "split";
        return b;
      }
      ro.method = circuit::ReadingOptions::Method::kShooting;
    }
    Progress("  circuit: ngspice transient");
    // Convergence recovery ladder: the scene's settings; then more gmin and
    // source stepping and iterations; then also a 10x smaller maximum step;
    // then a clear error naming every rung tried and what failed last.
    circuit::Chain* used = &chain;
    std::unique_ptr<circuit::Chain> rescue;
    std::string tried = "scene settings";
    int rung = 0;
    for (;; ++rung) {
      try {
        rr = circuit::MeasureReading(*used, s1, s2, ro);
        break;
      } catch (const spice::SpiceError& e) {
        if (e.kind() != spice::ErrorKind::kConvergence) throw;
        if (rung == 2)
          throw spice::SpiceError(spice::ErrorKind::kConvergence,
                                  "no convergence after the recovery ladder (" + tried + "); last failure: " + e.what(),
                                  e.context(), e.log());
        circuit::Chain::Options o = chain.options();
        o.extra_netlist_lines.push_back(".options gminsteps=100 srcsteps=100 itl1=500 itl4=100");
        tried += ", gmin/source stepping 100 steps";
        if (rung == 1) {
          o.max_step_s /= 10;
          tried += Fmt(" + tmax %.3g s", o.max_step_s);
        }
        const std::string first_line = std::string(e.what()).substr(0, std::string(e.what()).find('\n'));
        Warn(s.name + ": ngspice did not converge (" + first_line + "); retrying with " + tried.substr(tried.rfind(", ") + 2));
        rescue = std::make_unique<circuit::Chain>(o);
        rescue->SetParams(params);
        used = rescue.get();
      }
    }
    // Each stage's swing over the reading's block, for margins to the rails.
    for (const char* node : kStageNodes) {
      const std::string v = std::string("v(") + node + ")";
      if (!rr.last_tran.has(v)) continue;
      const auto [mn, mx] = std::minmax_element(rr.last_tran.at(v).real.begin(), rr.last_tran.at(v).real.end());
      rr.node_swing_v[node] = {*mn, *mx};
    }
    Blob b = CircuitBlob(s, rr, rung);
    b.strings["reading_path"] = ro.method == circuit::ReadingOptions::Method::kFixedPoint ? "fixed_point" : "shooting";
    if (!fallback_note.empty()) b.strings["reading_path_note"] = fallback_note;
    const auto& time = rr.last_tran.at("time").real;
    if (!s.node_waveforms.empty()) {
      b.arrays["time"] = time;
      for (const auto& v : s.node_waveforms) {
        if (!rr.last_tran.has(v))
          throw scene::SceneError(s.path, 0, "outputs.node_waveforms", "no vector '" + v + "' in the chain's results");
        b.arrays["node:" + v] = rr.last_tran.at(v).real;
      }
    }
    if (s.want_spectra) AddSpectra(s, sig, seed_force, vib, *used, rr, b);
    return b;
  }

  // The circuit-stage record of a reading, whatever its path.
  static Blob CircuitBlob(const scene::Scene& s, const circuit::ReadingResult& rr, int rung) {
    (void)s;
    Blob b;
    b.scalars["recovery_rung"] = rung;
    b.scalars["reading_v"] = rr.reading_v;
    b.scalars["settled"] = rr.settled ? 1.0 : 0.0;
    b.scalars["cycles_simulated"] = rr.cycles_simulated;
    b.scalars["time_points"] = double(rr.time_points);
    b.scalars["ac_points"] = double(rr.ac_points);
    b.scalars["circuit_wall_s"] = rr.wall_s;
    b.scalars["error_estimate_v"] = rr.error_estimate_v;
    for (const auto& [node, mm] : rr.node_swing_v) {
      b.scalars["stage_min_v:" + node] = mm.first;
      b.scalars["stage_max_v:" + node] = mm.second;
    }
    if (rr.reading_path == "split") {
      b.scalars["guard_margin_v"] = rr.guard_margin_v;
      b.scalars["guard_slew_fraction"] = rr.guard_slew_fraction;
    }
    return b;
  }

  // The split reading of the scene's block (circuit/split_reading.h), or
  // nothing when the scene needs the whole chain in one transient (another
  // bench, node waveforms, spectra), the front end is outside its linear
  // range, or the back end did not converge: `why` says which, and the caller
  // reads by shooting.
  std::optional<circuit::ReadingResult> ReadSplit(const scene::Scene& s, const std::map<std::string, double>& params,
                                                  const spice::Waveform& s1, const spice::Waveform& s2,
                                                  std::string* why) {
    const circuit::SplitBench bench;
    std::error_code ec;
    if (fs::weakly_canonical(Bench(s).path, ec) != fs::weakly_canonical(circuit::DataPath(bench.bench_netlist), ec)) {
      *why = "the split reading has no description of the bench " + s.bench_netlist + "; read by shooting";
      return std::nullopt;
    }
    if (!s.node_waveforms.empty() || s.want_spectra) {
      *why = "node waveforms and spectra need the whole chain in one transient; read by shooting";
      return std::nullopt;
    }
    Progress("  circuit: ngspice .ac + transient (split)");
    circuit::SplitOptions so;
    so.freq_hz = s.freq_hz;
    so.block_cycles = s.average_cycles;
    so.reltol = s.reltol;
    so.fine_max_step_s = s.split_fine_step_s;
    so.coarse_max_step_s = s.split_coarse_step_s;
    so.ac_points_per_decade = s.split_ac_points_per_decade;
    so.rail_margin_v = s.split_rail_margin_v;
    so.settle_tol_v = s.settle_tol_v;
    try {
      circuit::SplitChain& split = SplitFor(s);
      split.SetParams(params);
      circuit::ReadingResult r = split.Measure(s1, s2, so);
      if (r.reading_path == "split") return r;
      *why = r.path_note + "; read by shooting";
    } catch (const spice::SpiceError& e) {
      if (e.kind() != spice::ErrorKind::kConvergence && e.kind() != spice::ErrorKind::kFatal) throw;
      const std::string first = std::string(e.what()).substr(0, std::string(e.what()).find('\n'));
      *why = "the split reading's back end failed (" + first + "); read by shooting";
    }
    Warn(s.name + ": " + *why);
    return std::nullopt;
  }

  circuit::SplitChain& SplitFor(const scene::Scene& s) {
    const std::string id = s.method + Fmt("|%.9g", s.temperature_c);
    if (!split_ || split_id_ != id) {
      circuit::SplitChain::Options o;
      if (s.method != "trap") o.extra_netlist_lines.push_back(".options method=" + s.method);
      for (const std::string& l : circuit::TemperatureLines(s.temperature_c)) o.extra_netlist_lines.push_back(l);
      split_ = std::make_unique<circuit::SplitChain>(o);
      split_id_ = id;
    }
    return *split_;
  }

  // Spectra of the force, each sensor and each stage output over the last
  // whole cycles, and the inertia residue after the difference amplifier:
  // the diff-amp output at f for an inertia-only drive (no seeds, no noise)
  // against the seeds' part in the full run.
  void AddSpectra(const scene::Scene& s, const sensors::SensorSignals& sig, const spice::Waveform& seed_force,
                  const sensors::Vibration& vib, circuit::Chain& chain, const circuit::ReadingResult& rr, Blob& b) {
    const double f = s.freq_hz;
    // The last 4 cycles, or the whole last block when circuit.average_cycles is smaller.
    const int cycles = std::min(4, s.average_cycles);
    const double dt = seed_force.dt_s;
    auto spectrum = [&](const std::vector<double>& x) {
      return analysis::AmplitudeSpectrum(analysis::LastWholeCycles(x, dt, f, cycles), dt);
    };
    auto put = [&](const std::string& name, const analysis::Spectrum& sp) {
      if (!b.arrays.count("spectrum:freq_hz")) b.arrays["spectrum:freq_hz"] = sp.freq_hz;
      std::vector<double> mag(sp.amplitude.size());
      for (std::size_t i = 0; i < mag.size(); ++i) mag[i] = std::abs(sp.amplitude[i]);
      b.arrays["spectrum:" + name] = std::move(mag);
    };
    const analysis::Spectrum sf = spectrum(seed_force.values), si = spectrum(sig.inertia_n.values);
    put("force_n", sf);
    put("inertia_n", si);
    put("sensor1_v", spectrum(sig.sensor1_v.values));
    put("sensor2_v", spectrum(sig.sensor2_v.values));
    // Stage outputs: resample ngspice's non-uniform points on the force grid.
    const auto& t = rr.last_tran.at("time").real;
    const double t_end = t.back();
    const std::size_t n = std::size_t(std::llround(cycles / f / dt));
    const double t_from = t_end - double(n) * dt;
    for (const char* node : {"out_diff", "out_lpf", "out_bias", "out_env", "out"}) {
      const auto y = analysis::Resample(t, rr.last_tran.at(node).real, t_from, dt, n);
      auto sp = analysis::AmplitudeSpectrum(y, dt);
      if (!b.arrays.count("spectrum:freq_hz")) b.arrays["spectrum:freq_hz"] = sp.freq_hz;
      std::vector<double> mag(sp.amplitude.size());
      for (std::size_t i = 0; i < mag.size(); ++i) mag[i] = std::abs(sp.amplitude[i]);
      b.arrays["spectrum:" + std::string(node) + "_v"] = std::move(mag);
    }
    // ψ: phase of the seed force's fundamental relative to the inertia force's.
    double psi = std::arg(sf.At(f) / si.At(f)) * 180.0 / std::numbers::pi;
    b.scalars["psi_deg"] = psi;
    // Inertia-only drive: same sensors, zero seed force, no noise.
    spice::Waveform zero = seed_force;
    std::fill(zero.values.begin(), zero.values.end(), 0.0);
    sensors::SensorPairOptions so = SensorOptions(s);
    so.sensor1.noise_v_per_sqrt_hz = so.sensor2.noise_v_per_sqrt_hz = 0.0;
    sensors::SensorSignals inertia_only = sensors::SimulateSensors(zero, vib, so);
    for (double& v : inertia_only.sensor1_v.values) v -= kBenchSensorBiasV;
    for (double& v : inertia_only.sensor2_v.values) v -= kBenchSensorBiasV;
    chain.SetInitialConditions({});
    // The difference amplifier settles within milliseconds; the sensor waveforms cover CircuitCycles.
    const int diff_cycles = std::min(3, CircuitCycles(s));
    circuit::Chain::Result io =
        chain.Run(inertia_only.sensor1_v, inertia_only.sensor2_v, diff_cycles / f, 1.0 / f, {"v(out_diff)"});
    const std::size_t m = std::size_t(std::llround(2 / f / dt));
    auto diff_component = [&](const spice::AnalysisResult& tran) {
      const auto& tt = tran.at("time").real;
      const auto y = analysis::Resample(tt, tran.at("v(out_diff)").real, tt.back() - double(m) * dt, dt, m);
      return analysis::AmplitudeSpectrum(y, dt).At(f);
    };
    const std::complex<double> residual = diff_component(io.tran);
    const std::complex<double> total = diff_component(rr.last_tran);
    b.scalars["residual_inertia_v"] = std::abs(residual);
    b.scalars["seed_signal_v"] = std::abs(total - residual);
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
