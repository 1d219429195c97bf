#include "pipeline/content_cache.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "dem/cache_auth.h"

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {
// Format 3: authenticated with a keyed tag and keyed by the full input text
// (format 2 had a recomputable FNV-1a checksum and a 64-bit key hash; format 1
// did not record its key).
constexpr char kMagic[8] = {'S', 'E', 'E', 'D', 'C', 'A', 'C', '3'};
constexpr std::size_t kHeader = 8 + 8 + dem::kCacheTagBytes;

void PutU64(std::string& out, std::uint64_t v) { out.append(reinterpret_cast<const char*>(&v), 8); }
void PutStr(std::string& out, std::string_view s) {
  PutU64(out, s.size());
  out += s;
}

struct ReadCursor {
  std::string_view s;
  std::size_t pos = 0;
  bool ok = true;
  std::uint64_t U64() {
    if (!ok || s.size() - pos < 8) return ok = false, 0;
    std::uint64_t v;
    std::memcpy(&v, s.data() + pos, 8);
    pos += 8;
    return v;
  }
  std::string_view Str() {
    const std::uint64_t n = U64();
    if (!ok || n > s.size() - pos) return ok = false, std::string_view();
    std::string_view r = s.substr(pos, n);
    pos += n;
    return r;
  }
};

std::string G17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
}  // namespace

KeyBuilder& KeyBuilder::Add(const std::string& name, double v) {
  text_.append(name).append("=").append(G17(v)).append(";");
  return *this;
}
KeyBuilder& KeyBuilder::Add(const std::string& name, const std::string& v) {
  text_.append(name).append(":").append(std::to_string(v.size())).append(":").append(v).append(";");
  return *this;
}
KeyBuilder& KeyBuilder::Add(const std::string& name, const std::vector<double>& v) {
  text_.append(name).append("[").append(std::to_string(v.size())).append("]=");
  for (std::size_t i = 0; i < v.size(); ++i) text_.append(i ? "," : "").append(G17(v[i]));
  text_.append(";");
  return *this;
}
KeyBuilder& KeyBuilder::AddDigest(const std::string& name, std::string_view bytes) {
  unsigned char h[32];
  crypto_generichash(h, sizeof h, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), nullptr, 0);
  static const char* digits = "0123456789abcdef";
  std::string hex;
  for (unsigned char c : h) hex += {digits[c >> 4], digits[c & 15]};
  text_.append(name).append("#b2=").append(hex).append(";");
  return *this;
}
std::string KeyBuilder::Hex() const { return dem::ContentName(text_); }

std::string EncodeEntry(const std::string& stage, const std::string& key_text, const Blob& b,
                        const dem::CacheAuthenticator& auth) {
  std::string payload;
  PutStr(payload, stage);
  PutStr(payload, key_text);
  PutU64(payload, b.arrays.size());
  for (const auto& [name, v] : b.arrays) {
    PutStr(payload, name);
    PutStr(payload, std::string_view(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double)));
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
  std::string head(kMagic, 8);
  PutU64(head, payload.size());
  std::string file = head + auth.Tag(head, payload);
  file += payload;
  return file;
}

std::optional<Blob> DecodeEntry(std::string_view data, const std::string& stage, const std::string& key_text,
                                const dem::CacheAuthenticator& auth, std::string* why) {
  auto reject = [&](const char* reason) -> std::optional<Blob> {
    if (why) *why = reason;
    return std::nullopt;
  };
  if (data.size() >= 8 && std::memcmp(data.data(), kMagic, 7) == 0 && data[7] >= '1' && data[7] < kMagic[7])
    return reject("has an old format (not authenticated)");
  if (data.size() < kHeader || std::memcmp(data.data(), kMagic, 8) != 0) return reject("is corrupt or partial");
  std::uint64_t length;
  std::memcpy(&length, data.data() + 8, 8);
  if (length != data.size() - kHeader) return reject("is corrupt or partial (length)");
  const std::string_view payload = data.substr(kHeader);
  if (!auth.Verify(data.substr(16, dem::kCacheTagBytes), data.substr(0, 16), payload))
    return reject("is corrupt or forged (its tag does not verify with this cache key)");
  ReadCursor c{payload};
  const std::string_view stored_stage = c.Str();
  const std::string_view stored_key = c.Str();
  if (!c.ok) return reject("is corrupt or partial");
  if (stored_stage != stage || stored_key != key_text) return reject("belongs to another input (its stored key differs)");
  Blob b;
  const std::uint64_t na = c.U64();
  for (std::uint64_t i = 0; c.ok && i < na; ++i) {
    const std::string_view name = c.Str();
    const std::string_view raw = c.Str();
    if (!c.ok) break;
    if (raw.size() % sizeof(double)) return reject("is corrupt");
    std::vector<double> v(raw.size() / sizeof(double));
    if (!raw.empty()) std::memcpy(v.data(), raw.data(), raw.size());
    b.arrays[std::string(name)] = std::move(v);
  }
  const std::uint64_t ns = c.U64();
  for (std::uint64_t i = 0; c.ok && i < ns; ++i) {
    const std::string_view name = c.Str();
    const std::uint64_t bits = c.U64();
    double v;
    std::memcpy(&v, &bits, 8);
    if (c.ok) b.scalars[std::string(name)] = v;
  }
  const std::uint64_t nt = c.U64();
  for (std::uint64_t i = 0; c.ok && i < nt; ++i) {
    const std::string_view name = c.Str();
    const std::string_view v = c.Str();
    if (c.ok) b.strings[std::string(name)] = std::string(v);
  }
  if (!c.ok || c.pos != payload.size()) return reject("is corrupt or partial");
  return b;
}

struct ContentCache::Written {
  std::mutex mu;
  std::set<std::string> names;
};

ContentCache::ContentCache(std::string dir) : dir_(std::move(dir)), written_(std::make_shared<Written>()) {
  if (!dir_.empty()) auth_ = &dem::CacheAuthenticator::Default();
}

std::string ContentCache::PathOf(const std::string& stage, const std::string& key) const {
  return (fs::path(dir_) / stage / (dem::ContentName(key) + ".bin")).string();
}

bool ContentCache::StageIsSafe(const std::string& stage) const {
  struct stat st {};
  const std::string d = (fs::path(dir_) / stage).string();
  if (::lstat(d.c_str(), &st) != 0) return errno == ENOENT;  // created on the first Put
  if (S_ISDIR(st.st_mode)) return true;
  Warn("cache stage folder " + d + " is not a directory (a symbolic link?); not used");
  return false;
}

std::set<std::string> ContentCache::TakeWritten() const {
  std::lock_guard<std::mutex> lock(written_->mu);
  std::set<std::string> out;
  out.swap(written_->names);
  return out;
}

std::optional<Blob> ContentCache::Get(const std::string& stage, const std::string& key) const {
  if (!enabled() || !StageIsSafe(stage)) return std::nullopt;
  const std::string path = PathOf(stage, key);
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ELOOP) {
      ++corrupt_;
      Warn("cache entry " + path + " is a symbolic link; not followed, recomputing");
    }
    return std::nullopt;
  }
  struct stat st {};
  std::string data;
  const bool regular = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  if (regular) {
    char chunk[65536];
    for (ssize_t got; (got = ::read(fd, chunk, sizeof chunk)) > 0;) data.append(chunk, std::size_t(got));
  }
  ::close(fd);
  if (!regular) {
    ++corrupt_;
    Warn("cache entry " + path + " is not a regular file; not used, recomputing");
    return std::nullopt;
  }
  std::string why;
  std::optional<Blob> b = DecodeEntry(data, stage, key, *auth_, &why);
  std::error_code ec;
  if (!b) {
    ++corrupt_;
    fs::remove(path, ec);
    Warn("cache entry " + path + " " + why + "; recomputing");
    return std::nullopt;
  }
  fs::last_write_time(path, fs::file_time_type::clock::now(), ec);  // last use, for LRU eviction
  return b;
}

void ContentCache::Warn(const std::string& message) const {
  if (warn_) warn_(message);
}

void ContentCache::Put(const std::string& stage, const std::string& key, const Blob& b) const {
  if (!enabled() || !StageIsSafe(stage)) return;
  const std::string file = EncodeEntry(stage, key, b, *auth_);
  const fs::path path = PathOf(stage, key);
  fs::create_directories(path.parent_path());
  if (!StageIsSafe(stage)) return;
  static std::atomic<unsigned> counter{0};
  const fs::path tmp = path.string() + ".tmp" + std::to_string(::getpid()) + "." + std::to_string(counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write cache entry " + tmp.string());
  std::size_t done = 0;
  while (done < file.size()) {
    const ssize_t n = ::write(fd, file.data() + done, file.size() - done);
    if (n <= 0) break;
    done += std::size_t(n);
  }
  if (::close(fd) != 0 || done != file.size()) {
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot write cache entry " + tmp.string());
  }
  fs::rename(tmp, path);
  std::lock_guard<std::mutex> lock(written_->mu);
  written_->names.insert(stage + "/" + path.filename().string());
}

}  // namespace seedsim::pipeline
