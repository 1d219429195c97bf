#include "pipeline/content_cache.h"

#include "dem/force_cache.h"  // dem::Fnv1a64

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {
// Format 2: the entry records its own stage and key (format 1 did not, so two
// swapped entries went unnoticed). Layout: magic | u64 payload length |
// u64 FNV-1a of the payload | payload, where the payload starts with the
// stage and key strings, then the arrays, scalars and strings.
constexpr char kMagic[8] = {'S', 'E', 'E', 'D', 'C', 'A', 'C', '2'};
constexpr char kMagicV1[8] = {'S', 'E', 'E', 'D', 'C', 'A', 'C', '1'};

void PutU64(std::string& out, std::uint64_t v) { out.append(reinterpret_cast<const char*>(&v), 8); }
void PutStr(std::string& out, const std::string& s) {
  PutU64(out, s.size());
  out += s;
}

struct ReadCursor {
  const std::string& s;
  std::size_t pos = 0;
  bool ok = true;
  std::uint64_t U64() {
    if (pos + 8 > s.size()) return ok = false, 0;
    std::uint64_t v;
    std::memcpy(&v, s.data() + pos, 8);
    pos += 8;
    return v;
  }
  std::string Str() {
    const std::uint64_t n = U64();
    if (!ok || pos + n > s.size()) return ok = false, std::string();
    std::string r = s.substr(pos, n);
    pos += n;
    return r;
  }
};
}  // namespace

void KeyBuilder::Mix(const void* data, std::size_t n) { h_ = dem::Fnv1a64(data, n, h_); }

KeyBuilder& KeyBuilder::Add(const std::string& name, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "=%.17g;", v);
  Mix(name.data(), name.size());
  Mix(buf, std::strlen(buf));
  return *this;
}
KeyBuilder& KeyBuilder::Add(const std::string& name, const std::string& v) {
  Mix(name.data(), name.size());
  const std::uint64_t n = v.size();
  Mix(&n, sizeof n);
  Mix(v.data(), v.size());
  return *this;
}
KeyBuilder& KeyBuilder::Add(const std::string& name, const std::vector<double>& v) {
  Mix(name.data(), name.size());
  const std::uint64_t n = v.size();
  Mix(&n, sizeof n);
  Mix(v.data(), v.size() * sizeof(double));
  return *this;
}
std::string KeyBuilder::Hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
  return buf;
}

ContentCache::ContentCache(std::string dir) : dir_(std::move(dir)) {}

std::string ContentCache::PathOf(const std::string& stage, const std::string& key) const {
  return (fs::path(dir_) / stage / (key + ".bin")).string();
}

std::optional<Blob> ContentCache::Get(const std::string& stage, const std::string& key) const {
  if (!enabled()) return std::nullopt;
  const std::string path = PathOf(stage, key);
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto reject = [&](const std::string& why) -> std::optional<Blob> {
    ++corrupt_;
    std::error_code ec;
    fs::remove(path, ec);
    Warn("cache entry " + path + " " + why + "; recomputing");
    return std::nullopt;
  };
  if (data.size() >= 8 && std::memcmp(data.data(), kMagicV1, 8) == 0)
    return reject("has the old format (it does not record its key)");
  if (data.size() < 24 || std::memcmp(data.data(), kMagic, 8) != 0) return reject("is corrupt or partial");
  std::uint64_t length, checksum;
  std::memcpy(&length, data.data() + 8, 8);
  std::memcpy(&checksum, data.data() + 16, 8);
  if (length != data.size() - 24) return reject("is corrupt or partial (length)");
  if (dem::Fnv1a64(data.data() + 24, length) != checksum) return reject("is corrupt (checksum mismatch)");
  const std::string payload = data.substr(24);
  ReadCursor c{payload};
  const std::string stored_stage = c.Str();
  const std::string stored_key = c.Str();
  if (!c.ok) return reject("is corrupt or partial");
  if (stored_stage != stage || stored_key != key)
    return reject("belongs to another input (stored key " + stored_stage + "/" + stored_key.substr(0, 40) + ")");
  Blob b;
  const std::uint64_t na = c.U64();
  for (std::uint64_t i = 0; c.ok && i < na; ++i) {
    std::string name = c.Str();
    std::string raw = c.Str();
    if (raw.size() % sizeof(double)) return reject("is corrupt");
    std::vector<double> v(raw.size() / sizeof(double));
    if (!raw.empty()) std::memcpy(v.data(), raw.data(), raw.size());
    b.arrays[name] = std::move(v);
  }
  const std::uint64_t ns = c.U64();
  for (std::uint64_t i = 0; c.ok && i < ns; ++i) {
    std::string name = c.Str();
    const std::uint64_t bits = c.U64();
    double v;
    std::memcpy(&v, &bits, 8);
    b.scalars[name] = v;
  }
  const std::uint64_t nt = c.U64();
  for (std::uint64_t i = 0; c.ok && i < nt; ++i) {
    std::string name = c.Str();
    b.strings[name] = c.Str();
  }
  if (!c.ok || c.pos != payload.size()) return reject("is corrupt or partial");
  std::error_code ec;
  fs::last_write_time(path, fs::file_time_type::clock::now(), ec);  // last use, for LRU eviction
  return b;
}

void ContentCache::Warn(const std::string& message) const {
  if (warn_) warn_(message);
}

void ContentCache::Put(const std::string& stage, const std::string& key, const Blob& b) const {
  if (!enabled()) return;
  std::string payload;
  PutStr(payload, stage);
  PutStr(payload, key);
  PutU64(payload, b.arrays.size());
  for (const auto& [name, v] : b.arrays) {
    PutStr(payload, name);
    PutStr(payload, std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double)));
  }
  PutU64(payload, b.scalars.size());
  for (const auto& [name, v] : b.scalars) {
    PutStr(payload, name);
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    PutU64(payload, bits);
  }
  PutU64(payload, b.strings.size());
  for (const auto& [name, v] : b.strings) {
    PutStr(payload, name);
    PutStr(payload, v);
  }
  std::string file(kMagic, 8);
  PutU64(file, payload.size());
  PutU64(file, dem::Fnv1a64(payload.data(), payload.size()));
  file += payload;
  const fs::path path = PathOf(stage, key);
  fs::create_directories(path.parent_path());
  static std::atomic<unsigned> counter{0};
  const fs::path tmp = path.string() + ".tmp" + std::to_string(::getpid()) + "." + std::to_string(counter++);
  {
    std::ofstream out(tmp, std::ios::binary);
    out.write(file.data(), std::streamsize(file.size()));
    out.flush();
    if (!out) throw std::runtime_error("cannot write cache entry " + tmp.string());
  }
  fs::rename(tmp, path);
}

}  // namespace seedsim::pipeline
