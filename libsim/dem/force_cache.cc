#include "force_cache.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace seedsim::dem {

namespace fs = std::filesystem;
namespace {
constexpr char kMagic[10] = {'S', 'E', 'E', 'D', 'S', 'I', 'M', 'W', 'F', 1};

std::string G17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
}  // namespace

uint64_t Fnv1a64(const void* data, size_t n, uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

ForceCache::ForceCache(std::string dir) : dir_(std::move(dir)) {
  if (dir_.empty()) return;  // disabled
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (!fs::is_directory(dir_)) throw std::runtime_error("cannot create cache directory " + dir_);
}

std::string ForceCache::KeyFor(const ForceRequest& r, const std::string& model, const std::string& model_id) {
  std::ostringstream k;
  k << "model=" << model << ";id=" << model_id << ";seed_type=" << r.seed_type << ";f=" << G17(r.freq_hz)
    << ";A=" << G17(r.amp_m) << ";sma=" << G17(r.sma_g_cm2) << ";T=" << G17(r.duration_s)
    << ";seed=" << r.seed << ";patch=" << G17(r.patch_m) << ";rate=" << G17(r.sample_hz);
  if (model == "reduced" && r.stored_momentum) k << ";stored_momentum=1";
  if (model == "reduced" && r.momentum_transfer && !r.stored_momentum) k << ";momentum_transfer=1";
  if (model == "reduced" && !r.width_scatter) k << ";width_scatter=0";
  if (model == "reduced" && r.window_in_flight) k << ";in_flight=1";
  if (model == "full") {
    k << ";spheres=" << r.spheres_per_seed << ";dtf=" << G17(r.dt_fraction) << ";warmup=" << r.warmup_cycles
      << ";dir=" << G17(r.direction[0]) << "," << G17(r.direction[1]) << "," << G17(r.direction[2])
      << ";sensor=" << r.sensor;
    if (r.warmup_cycles == kWarmupUntilStationary)
      k << ";warmup_max=" << r.warmup_max_cycles << ";warmup_com_tol=" << G17(r.warmup_com_tol_rel)
        << ";warmup_impulse_tol=" << G17(r.warmup_impulse_tol_rel);
    if (r.sensor)
      for (double b : r.sensor_box) k << "," << G17(b);
  }
  return k.str();
}

std::string ForceCache::PathFor(const std::string& key) const {
  char h[32];
  std::snprintf(h, sizeof h, "%016llx", static_cast<unsigned long long>(Fnv1a64(key.data(), key.size())));
  return (fs::path(dir_) / (std::string(h) + ".wf")).string();
}

static nlohmann::json Scalars(const ForceWaveform& w) {
  return {{"model", w.model},           {"sample_hz", w.sample_hz},       {"seed_count", w.seed_count},
          {"seed_mass_kg", w.seed_mass_kg}, {"patch_area_m2", w.patch_area_m2}, {"weight_n", w.weight_n},
          {"mean_force_n", w.mean_force_n}, {"whole_cycles", w.whole_cycles}, {"wall_s", w.wall_s},
          {"sphere_count", w.sphere_count}, {"steps", w.steps},           {"dt_s", w.dt_s},
          {"settle_s", w.settle_s},         {"sphere_steps_per_s", w.sphere_steps_per_s},
          {"settle_wall_s", w.settle_wall_s}, {"vibrate_wall_s", w.vibrate_wall_s},
          {"vibrate_sim_s", w.vibrate_sim_s}, {"vibrate_sphere_steps_per_s", w.vibrate_sphere_steps_per_s},
          {"bed_height_m", w.bed_height_m}, {"in_validated_range", w.in_validated_range},
          {"range_note", w.range_note},     {"balance_factor", w.balance_factor},
          {"warmup_cycles", w.warmup_cycles}, {"warmup_stationary", w.warmup_stationary},
          {"warmup_com_m", w.warmup_com_m}, {"warmup_impulse_rel", w.warmup_impulse_rel}};
}

void ForceCache::Store(const std::string& key, const ForceWaveform& w) const {
  if (dir_.empty()) return;
  nlohmann::json h = Scalars(w);
  h["key"] = key;
  const std::string header = h.dump();
  const uint64_t n = w.force_n.size();
  const uint32_t ch = w.sensor_n.empty() ? 3 : 4;
  std::string buf(kMagic, sizeof kMagic);
  auto put = [&](const void* p, size_t len) { buf.append(static_cast<const char*>(p), len); };
  const uint64_t hl = header.size();
  put(&hl, 8);
  buf += header;
  put(&n, 8);
  put(&ch, 4);
  put(w.t_s.data(), n * 8);
  put(w.floor_z_m.data(), n * 8);
  put(w.force_n.data(), n * 8);
  if (ch == 4) put(w.sensor_n.data(), n * 8);
  const uint64_t sum = Fnv1a64(buf.data(), buf.size());
  put(&sum, 8);
  static std::atomic<unsigned> counter{0};
  const std::string final_path = PathFor(key);
  const std::string tmp = final_path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  {
    std::FILE* fp = std::fopen(tmp.c_str(), "wb");
    if (!fp) throw std::runtime_error("cannot write cache entry " + tmp);
    const bool ok = std::fwrite(buf.data(), 1, buf.size(), fp) == buf.size() && std::fflush(fp) == 0 &&
                    ::fsync(::fileno(fp)) == 0;
    if (std::fclose(fp) != 0 || !ok) {
      std::remove(tmp.c_str());
      throw std::runtime_error("error writing cache entry " + tmp);
    }
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot rename cache entry to " + final_path);
  }
}

std::optional<ForceWaveform> ForceCache::Load(const std::string& key) const {
  if (dir_.empty()) return std::nullopt;
  const std::string path = PathFor(key);
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  const std::string buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const char* why = "is corrupt or partial";
  auto bad = [&]() -> std::optional<ForceWaveform> {
    std::error_code ec;
    fs::remove(path, ec);  // corrupt or partial: never used, recomputed by the caller
    if (warn_) warn_("force cache entry " + path + " " + why + "; recomputing");
    return std::nullopt;
  };
  size_t pos = 0;
  auto get = [&](void* p, size_t len) {
    if (pos + len > buf.size()) return false;
    std::memcpy(p, buf.data() + pos, len);
    pos += len;
    return true;
  };
  if (buf.size() < sizeof kMagic + 8 + 8 + 4 + 8 || std::memcmp(buf.data(), kMagic, sizeof kMagic) != 0) return bad();
  pos = sizeof kMagic;
  uint64_t hl = 0, n = 0;
  uint32_t ch = 0;
  if (!get(&hl, 8) || hl > buf.size()) return bad();
  if (pos + hl > buf.size()) return bad();
  const std::string header = buf.substr(pos, hl);
  pos += hl;
  if (!get(&n, 8) || !get(&ch, 4) || (ch != 3 && ch != 4)) return bad();
  if (n > buf.size() / 8 || pos + ch * n * 8 + 8 != buf.size()) return bad();  // length check
  uint64_t sum = 0;
  std::memcpy(&sum, buf.data() + buf.size() - 8, 8);
  if (sum != Fnv1a64(buf.data(), buf.size() - 8)) {
    why = "is corrupt (checksum mismatch)";
    return bad();
  }
  ForceWaveform w;
  try {
    const nlohmann::json h = nlohmann::json::parse(header);
    if (h.at("key").get<std::string>() != key) {  // swapped, copied or a hash collision: not ours
      why = "belongs to another input (its stored key differs)";
      return bad();
    }
    w.model = h.at("model");
    w.sample_hz = h.at("sample_hz");
    w.seed_count = h.at("seed_count");
    w.seed_mass_kg = h.at("seed_mass_kg");
    w.patch_area_m2 = h.at("patch_area_m2");
    w.weight_n = h.at("weight_n");
    w.mean_force_n = h.at("mean_force_n");
    w.whole_cycles = h.at("whole_cycles");
    w.wall_s = h.at("wall_s");
    w.sphere_count = h.at("sphere_count");
    w.steps = h.at("steps");
    w.dt_s = h.at("dt_s");
    w.settle_s = h.at("settle_s");
    w.sphere_steps_per_s = h.at("sphere_steps_per_s");
    w.settle_wall_s = h.at("settle_wall_s");
    w.vibrate_wall_s = h.at("vibrate_wall_s");
    w.vibrate_sim_s = h.at("vibrate_sim_s");
    w.vibrate_sphere_steps_per_s = h.at("vibrate_sphere_steps_per_s");
    w.bed_height_m = h.at("bed_height_m");
    w.in_validated_range = h.at("in_validated_range");
    w.range_note = h.at("range_note");
    w.balance_factor = h.at("balance_factor");
    // Entries written before the warm-up was reported: fixed warm-up, figures unknown.
    w.warmup_cycles = h.value("warmup_cycles", 0);
    w.warmup_stationary = h.value("warmup_stationary", true);
    w.warmup_com_m = h.value("warmup_com_m", std::vector<double>{});
    w.warmup_impulse_rel = h.value("warmup_impulse_rel", std::vector<double>{});
  } catch (const std::exception&) {
    return bad();
  }
  auto vec = [&](std::vector<double>& v) {
    v.resize(n);
    get(v.data(), n * 8);
  };
  vec(w.t_s);
  vec(w.floor_z_m);
  vec(w.force_n);
  if (ch == 4) vec(w.sensor_n);
  std::error_code ec;
  fs::last_write_time(path, fs::file_time_type::clock::now(), ec);  // last use, for LRU eviction
  return w;
}

ForceWaveform ForceCache::GetOrCompute(const std::string& key, const std::function<ForceWaveform()>& compute,
                                       bool* hit) const {
  if (auto w = Load(key)) {
    if (hit) *hit = true;
    return *w;
  }
  if (hit) *hit = false;
  ForceWaveform w = compute();
  Store(key, w);
  return w;
}

std::string ReducedModelId(const std::string& params_path, int model_version) {
  std::ifstream in(params_path, std::ios::binary);
  const std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  char b[64];
  std::snprintf(b, sizeof b, "reduced-v%d.%d-%016llx", model_version, kReducedCodeRevision,
                static_cast<unsigned long long>(Fnv1a64(s.data(), s.size())));
  return b;
}

}  // namespace seedsim::dem
