#include "force_cache.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <mutex>

#include "cache_auth.h"

#include <atomic>
#include <cerrno>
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
// Format 2: a keyed tag (format 1 had an FNV-1a checksum anyone could recompute).
constexpr char kMagic[10] = {'S', 'E', 'E', 'D', 'S', 'I', 'M', 'W', 'F', 2};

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

struct ForceCache::Written {
  std::mutex mu;
  std::set<std::string> names;
};

ForceCache::ForceCache(std::string dir) : dir_(std::move(dir)), written_(std::make_shared<Written>()) {
  if (dir_.empty()) return;  // disabled
  auth_ = &CacheAuthenticator::Default();
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (!fs::is_directory(dir_)) throw std::runtime_error("cannot create cache directory " + dir_);
}

bool ForceCache::FolderIsSafe() const {
  struct stat st {};
  if (::lstat(dir_.c_str(), &st) != 0 && errno == ENOENT) {  // removed meanwhile (cache clear): made again
    std::error_code ec;
    fs::create_directories(dir_, ec);
  }
  if (::lstat(dir_.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return true;
  if (warn_) warn_("force cache folder " + dir_ + " is not a directory (a symbolic link?); not used");
  return false;
}

std::set<std::string> ForceCache::TakeWritten() const {
  std::lock_guard<std::mutex> lock(written_->mu);
  std::set<std::string> out;
  out.swap(written_->names);
  return out;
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
    // Single spheres take the sphere fast path since it came in (same
    // physics, other rounding): their earlier entries are not reused.
    if (r.spheres_per_seed == 1) k << ";sphere_path=1";
    if (r.warmup_cycles == kWarmupUntilStationary)
      k << ";warmup_max=" << r.warmup_max_cycles << ";warmup_com_tol=" << G17(r.warmup_com_tol_rel)
        << ";warmup_impulse_tol=" << G17(r.warmup_impulse_tol_rel);
    if (r.sensor)
      for (double b : r.sensor_box) k << "," << G17(b);
  }
  return k.str();
}

std::string ForceCache::PathFor(const std::string& key) const {
  return (fs::path(dir_) / (ContentName(key) + ".wf")).string();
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

std::string EncodeForceEntry(const std::string& key, const ForceWaveform& w, const CacheAuthenticator& auth) {
  nlohmann::json h = Scalars(w);
  h["key"] = key;
  const std::string header = h.dump();
  const uint64_t n = w.force_n.size();
  const uint32_t ch = w.sensor_n.empty() ? 3 : 4;
  std::string buf(kMagic, sizeof kMagic);
  auto put = [&](const void* p, size_t len) { buf.append(static_cast<const char*>(p), len); };
  auto put_vec = [&](const std::vector<double>& v) {
    if (v.size() == n) return put(v.data(), n * 8);
    std::vector<double> c(v);
    c.resize(n);  // every channel has n samples
    put(c.data(), n * 8);
  };
  const uint64_t hl = header.size();
  put(&hl, 8);
  buf += header;
  put(&n, 8);
  put(&ch, 4);
  put_vec(w.t_s);
  put_vec(w.floor_z_m);
  put_vec(w.force_n);
  if (ch == 4) put_vec(w.sensor_n);
  buf += auth.Tag(buf);
  return buf;
}

void ForceCache::Store(const std::string& key, const ForceWaveform& w) const {
  if (dir_.empty() || !FolderIsSafe()) return;
  const std::string buf = EncodeForceEntry(key, w, *auth_);
  static std::atomic<unsigned> counter{0};
  const std::string final_path = PathFor(key);
  const std::string tmp = final_path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  {
    // O_EXCL | O_NOFOLLOW: never write through a file or link someone planted.
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    std::FILE* fp = fd >= 0 ? ::fdopen(fd, "wb") : nullptr;
    if (!fp) {
      if (fd >= 0) ::close(fd);
      throw std::runtime_error("cannot write cache entry " + tmp);
    }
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
  std::lock_guard<std::mutex> lock(written_->mu);
  written_->names.insert(fs::path(final_path).filename().string());
}

std::optional<ForceWaveform> DecodeForceEntry(std::string_view file, const std::string& key,
                                              const CacheAuthenticator& auth, std::string* why) {
  const std::string buf(file);
  auto bad = [&](const char* reason) -> std::optional<ForceWaveform> {
    if (why) *why = reason;
    return std::nullopt;
  };
  size_t pos = 0;
  auto get = [&](void* p, size_t len) {
    if (len > buf.size() - pos) return false;
    std::memcpy(p, buf.data() + pos, len);
    pos += len;
    return true;
  };
  if (buf.size() >= sizeof kMagic && std::memcmp(buf.data(), kMagic, sizeof kMagic - 1) == 0 &&
      buf[sizeof kMagic - 1] == 1)
    return bad("has the old format (not authenticated)");
  if (buf.size() < sizeof kMagic + 8 + 8 + 4 + kCacheTagBytes || std::memcmp(buf.data(), kMagic, sizeof kMagic) != 0)
    return bad("is corrupt or partial");
  pos = sizeof kMagic;
  uint64_t hl = 0, n = 0;
  uint32_t ch = 0;
  if (!get(&hl, 8) || hl > buf.size() - pos) return bad("is corrupt or partial");
  const std::string header = buf.substr(pos, hl);
  pos += hl;
  if (!get(&n, 8) || !get(&ch, 4) || (ch != 3 && ch != 4)) return bad("is corrupt or partial");
  if (n > buf.size() / 8 || pos + ch * n * 8 + kCacheTagBytes != buf.size())
    return bad("is corrupt or partial (length)");
  const std::string_view body(buf.data(), buf.size() - kCacheTagBytes);
  if (!auth.Verify(std::string_view(buf).substr(body.size()), body))
    return bad("is corrupt or forged (its tag does not verify with this cache key)");
  ForceWaveform w;
  try {
    const nlohmann::json h = nlohmann::json::parse(header);
    if (h.at("key").get<std::string>() != key)  // swapped, copied or a name collision: not ours
      return bad("belongs to another input (its stored key differs)");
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
    w.warmup_cycles = h.at("warmup_cycles");
    w.warmup_stationary = h.at("warmup_stationary");
    w.warmup_com_m = h.at("warmup_com_m").get<std::vector<double>>();
    w.warmup_impulse_rel = h.at("warmup_impulse_rel").get<std::vector<double>>();
  } catch (const std::exception&) {
    return bad("is corrupt (header)");
  }
  auto vec = [&](std::vector<double>& v) {
    v.resize(n);
    if (n) get(v.data(), n * 8);
  };
  vec(w.t_s);
  vec(w.floor_z_m);
  vec(w.force_n);
  if (ch == 4) vec(w.sensor_n);
  return w;
}

std::optional<ForceWaveform> ForceCache::Load(const std::string& key) const {
  if (dir_.empty() || !FolderIsSafe()) return std::nullopt;
  const std::string path = PathFor(key);
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ELOOP && warn_) warn_("force cache entry " + path + " is a symbolic link; not followed, recomputing");
    return std::nullopt;
  }
  struct stat st {};
  std::string buf;
  const bool regular = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  if (regular) {
    char chunk[65536];
    for (ssize_t got; (got = ::read(fd, chunk, sizeof chunk)) > 0;) buf.append(chunk, std::size_t(got));
  }
  ::close(fd);
  if (!regular) {
    if (warn_) warn_("force cache entry " + path + " is not a regular file; not used, recomputing");
    return std::nullopt;
  }
  std::string why;
  std::optional<ForceWaveform> w = DecodeForceEntry(buf, key, *auth_, &why);
  std::error_code ec;
  if (!w) {
    fs::remove(path, ec);  // never used, recomputed by the caller
    if (warn_) warn_("force cache entry " + path + " " + why + "; recomputing");
    return std::nullopt;
  }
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
