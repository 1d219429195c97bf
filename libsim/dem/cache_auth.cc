#include "cache_auth.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "base/user_env.h"

namespace seedsim::dem {

namespace fs = std::filesystem;

namespace {

void InitSodium() {
  if (sodium_init() < 0) throw CacheKeyError("cache key: libsodium failed to initialise");
}

std::string Err(const std::string& path, const std::string& what) {
  return "cache key file " + path + ": " + what +
         " (set SEEDSIM_CACHE_KEY to another path, or fix the file: a regular file of 32 bytes, owned by you, "
         "mode 0600)";
}

// Reads an existing key file, refusing anything unsafe. Returns false if the
// file does not exist.
bool ReadKey(const std::string& path, CacheAuthenticator::Key& key) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ENOENT) return false;
    if (errno == ELOOP) throw CacheKeyError(Err(path, "is a symbolic link"));
    throw CacheKeyError(Err(path, std::string("cannot be opened: ") + std::strerror(errno)));
  }
  struct Close {
    int fd;
    ~Close() { ::close(fd); }
  } close_fd{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw CacheKeyError(Err(path, "cannot be examined"));
  if (!S_ISREG(st.st_mode)) throw CacheKeyError(Err(path, "is not a regular file"));
  if (st.st_uid != ::geteuid()) throw CacheKeyError(Err(path, "is not owned by you"));
  if (st.st_mode & 077) throw CacheKeyError(Err(path, "is accessible by group or others"));
  if (st.st_size != static_cast<off_t>(key.size())) throw CacheKeyError(Err(path, "is not 32 bytes long"));
  std::size_t got = 0;
  while (got < key.size()) {
    const ssize_t n = ::read(fd, key.data() + got, key.size() - got);
    if (n <= 0) throw CacheKeyError(Err(path, "cannot be read"));
    got += std::size_t(n);
  }
  return true;
}

// Writes a fresh random key to a private temporary file beside `path` and
// links it into place; if another process got there first, its key stays.
void CreateKey(const std::string& path) {
  const fs::path p(path);
  if (p.has_parent_path() && !fs::exists(p.parent_path())) {
    // mkdir with 0700, one level at a time (the user's own folders above stay as they are).
    std::error_code ec;
    fs::create_directories(p.parent_path().parent_path(), ec);
    if (::mkdir(p.parent_path().c_str(), 0700) != 0 && errno != EEXIST)
      throw CacheKeyError(Err(path, "its folder cannot be created: " + std::string(std::strerror(errno))));
  }
  CacheAuthenticator::Key key;
  randombytes_buf(key.data(), key.size());
  char suffix[40];
  std::snprintf(suffix, sizeof suffix, ".tmp.%ld.%08x", long(::getpid()), unsigned(randombytes_random()));
  const std::string tmp = path + suffix;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) throw CacheKeyError(Err(path, std::string("cannot be created: ") + std::strerror(errno)));
  const bool ok = ::write(fd, key.data(), key.size()) == ssize_t(key.size()) && ::fsync(fd) == 0;
  sodium_memzero(key.data(), key.size());
  if (::close(fd) != 0 || !ok) {
    ::unlink(tmp.c_str());
    throw CacheKeyError(Err(path, "cannot be written"));
  }
  const int linked = ::link(tmp.c_str(), path.c_str());
  const int link_errno = errno;
  ::unlink(tmp.c_str());
  if (linked != 0 && link_errno != EEXIST)
    throw CacheKeyError(Err(path, std::string("cannot be created: ") + std::strerror(link_errno)));
}

}  // namespace

std::string DefaultCacheKeyPath() {
  if (std::string k = base::UserEnv("SEEDSIM_CACHE_KEY"); !k.empty()) return k;
  if (std::string x = base::UserEnv("XDG_CONFIG_HOME"); !x.empty()) return (fs::path(x) / "seedsim" / "cache.key").string();
  if (std::string h = base::UserEnv("HOME"); !h.empty()) return (fs::path(h) / ".config" / "seedsim" / "cache.key").string();
  throw CacheKeyError("cache key: none of SEEDSIM_CACHE_KEY, XDG_CONFIG_HOME, HOME is set (set SEEDSIM_CACHE_KEY to "
                      "the path of a key file, created if absent)");
}

CacheAuthenticator CacheAuthenticator::FromFile(const std::string& path) {
  InitSodium();
  Key key;
  if (!ReadKey(path, key)) {
    CreateKey(path);
    if (!ReadKey(path, key)) throw CacheKeyError(Err(path, "vanished after it was created"));
  }
  CacheAuthenticator a(key);
  sodium_memzero(key.data(), key.size());
  return a;
}

const CacheAuthenticator& CacheAuthenticator::Default() {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<CacheAuthenticator>> loaded;
  const std::string path = DefaultCacheKeyPath();
  std::lock_guard<std::mutex> lock(mu);
  auto& slot = loaded[path];
  if (!slot) slot = std::make_unique<CacheAuthenticator>(FromFile(path));
  return *slot;
}

std::string CacheAuthenticator::Tag(std::string_view a, std::string_view b) const {
  crypto_generichash_state st;
  crypto_generichash_init(&st, key_.data(), key_.size(), kCacheTagBytes);
  crypto_generichash_update(&st, reinterpret_cast<const unsigned char*>(a.data()), a.size());
  crypto_generichash_update(&st, reinterpret_cast<const unsigned char*>(b.data()), b.size());
  std::string tag(kCacheTagBytes, '\0');
  crypto_generichash_final(&st, reinterpret_cast<unsigned char*>(tag.data()), tag.size());
  return tag;
}

bool CacheAuthenticator::Verify(std::string_view tag, std::string_view a, std::string_view b) const {
  if (tag.size() != kCacheTagBytes) return false;
  const std::string want = Tag(a, b);
  return sodium_memcmp(want.data(), tag.data(), kCacheTagBytes) == 0;
}

std::string ContentName(std::string_view text) {
  InitSodium();
  unsigned char h[16];
  crypto_generichash(h, sizeof h, reinterpret_cast<const unsigned char*>(text.data()), text.size(), nullptr, 0);
  static const char* digits = "0123456789abcdef";
  std::string out(32, '0');
  for (int i = 0; i < 16; ++i) {
    out[std::size_t(2 * i)] = digits[h[i] >> 4];
    out[std::size_t(2 * i + 1)] = digits[h[i] & 15];
  }
  return out;
}

}  // namespace seedsim::dem
