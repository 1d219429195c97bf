#include "pipeline/cache_limit.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <tuple>
#include <vector>

#include "base/user_env.h"

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {

constexpr const char* kCapFile = "cap-in-force";

// The caches' own file names: a 16- or 32-digit hex key, ".wf" or ".bin", and
// for a temporary file a ".tmp..." suffix. Anything else is not ours.
bool OwnName(const std::string& name, bool* temporary, bool* force) {
  std::size_t digits = 0;
  while (digits < name.size() && std::isxdigit(static_cast<unsigned char>(name[digits]))) ++digits;
  if (digits != 16 && digits != 32) return false;
  std::string rest = name.substr(digits);
  *temporary = false;
  if (const std::size_t t = rest.find(".tmp"); t != std::string::npos) {
    *temporary = true;
    rest = rest.substr(0, t);
  }
  *force = rest == ".wf";
  return rest == ".wf" || rest == ".bin";
}

// Whether the regular file `name` in the folder `dfd` starts with the magic
// bytes of the caches (any format). An empty temporary file (a write
// interrupted before its first byte) counts as ours too.
bool OwnContent(int dfd, const std::string& name, bool force, bool temporary, const struct stat& st) {
  const int fd = ::openat(dfd, name.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return false;
  char head[8] = {};
  struct stat fst {};
  const bool same = ::fstat(fd, &fst) == 0 && S_ISREG(fst.st_mode) && fst.st_ino == st.st_ino && fst.st_dev == st.st_dev;
  const ssize_t n = same ? ::pread(fd, head, sizeof head, 0) : -1;
  ::close(fd);
  if (!same) return false;
  if (n == 0) return temporary;
  if (n != 8) return false;
  return std::memcmp(head, force ? "SEEDSIMW" : "SEEDCAC", force ? 8 : 7) == 0;
}

struct File {
  std::string stage, name;
  std::uint64_t bytes;
  fs::file_time_type used;
  bool temporary;
};

fs::file_time_type ToFileTime(const struct timespec& ts) {
  // file_time_type's clock and the file system's times: convert through the
  // current offset (exact enough to order last uses).
  const auto now_sys = std::chrono::system_clock::now();
  const auto now_file = fs::file_time_type::clock::now();
  const auto t = std::chrono::system_clock::time_point(std::chrono::duration_cast<std::chrono::system_clock::duration>(
      std::chrono::seconds(ts.tv_sec) + std::chrono::nanoseconds(ts.tv_nsec)));
  return now_file + std::chrono::duration_cast<fs::file_time_type::duration>(t - now_sys);
}

// The stage folder `stage` of the cache folder `root` as a descriptor, or -1
// if it is not a real directory (a symbolic link is not followed).
int OpenStage(int root, const std::string& stage) {
  return ::openat(root, stage.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
}

int OpenRoot(const std::string& dir) { return ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); }

std::vector<std::string> Names(int dfd) {
  std::vector<std::string> names;
  const int dup = ::dup(dfd);
  if (dup < 0) return names;
  DIR* d = ::fdopendir(dup);
  if (!d) {
    ::close(dup);
    return names;
  }
  while (const dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (n != "." && n != "..") names.push_back(n);
  }
  ::closedir(d);
  return names;
}

// Entries are exactly two levels down: <dir>/<stage>/<key>.<ext>.
std::vector<File> List(const std::string& dir) {
  std::vector<File> files;
  if (dir.empty()) return files;
  const int root = OpenRoot(dir);
  if (root < 0) return files;
  for (const std::string& stage : Names(root)) {
    const int sfd = OpenStage(root, stage);
    if (sfd < 0) continue;  // not a directory, or a symbolic link
    for (const std::string& name : Names(sfd)) {
      File f{stage, name, 0, {}, false};
      bool force = false;
      if (!OwnName(name, &f.temporary, &force)) continue;
      struct stat st {};
      if (::fstatat(sfd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0 || !S_ISREG(st.st_mode)) continue;
      if (!OwnContent(sfd, name, force, f.temporary, st)) continue;
      f.bytes = std::uint64_t(st.st_size);
      f.used = ToFileTime(st.st_mtim);
      files.push_back(std::move(f));
    }
    ::close(sfd);
  }
  ::close(root);
  return files;
}

// Removes <dir>/<stage>/<name> if it is still a regular file in a real stage
// folder; true if this call removed it.
bool Remove(const std::string& dir, const File& f) {
  const int root = OpenRoot(dir);
  if (root < 0) return false;
  const int sfd = OpenStage(root, f.stage);
  ::close(root);
  if (sfd < 0) return false;
  struct stat st {};
  const bool ok = ::fstatat(sfd, f.name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISREG(st.st_mode) &&
                  ::unlinkat(sfd, f.name.c_str(), 0) == 0;
  ::close(sfd);
  return ok;
}

}  // namespace

std::string DefaultCacheDir() {
  if (std::string d = base::UserEnv("SEEDSIM_CACHE_DIR"); !d.empty()) return d;
  return ".seedsim-cache";
}

CacheUsage ScanCache(const std::string& dir) {
  CacheUsage u;
  for (const File& f : List(dir)) {
    if (f.temporary) {
      ++u.temporary_files;
      continue;
    }
    u.bytes += f.bytes;
    ++u.entries;
    u.stages[f.stage].bytes += f.bytes;
    ++u.stages[f.stage].entries;
  }
  return u;
}

Eviction EnforceCacheLimit(const std::string& dir, std::uint64_t max_bytes, const std::set<std::string>* only) {
  Eviction ev;
  std::vector<File> files = List(dir);
  const auto stale = fs::file_time_type::clock::now() - std::chrono::hours(1);
  std::uint64_t total = 0;
  std::vector<File> entries;
  for (File& f : files) {
    if (f.temporary) {
      if (!only && f.used < stale) Remove(dir, f);
      continue;
    }
    total += f.bytes;
    if (!only || only->count(f.stage + "/" + f.name)) entries.push_back(std::move(f));
  }
  if (max_bytes == 0 || total <= max_bytes) return ev;
  std::sort(entries.begin(), entries.end(), [](const File& a, const File& b) {
    return a.used != b.used ? a.used < b.used : std::tie(a.stage, a.name) < std::tie(b.stage, b.name);
  });
  for (const File& f : entries) {
    if (total <= max_bytes) break;
    if (Remove(dir, f)) {
      ++ev.entries;
      ev.bytes += f.bytes;
    }
    total -= f.bytes;  // gone either way (removed here or by another process)
  }
  return ev;
}

Eviction ClearCache(const std::string& dir) {
  Eviction ev;
  for (const File& f : List(dir)) {
    if (Remove(dir, f) && !f.temporary) {
      ++ev.entries;
      ev.bytes += f.bytes;
    }
  }
  // Remove the cap record, the stage folders and the folder itself if that
  // left them empty (rmdir refuses a folder that is not empty, and a link).
  const int root = OpenRoot(dir);
  if (root < 0) return ev;
  struct stat st {};
  if (::fstatat(root, kCapFile, &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISREG(st.st_mode)) ::unlinkat(root, kCapFile, 0);
  for (const std::string& name : Names(root))
    if (::fstatat(root, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISDIR(st.st_mode))
      ::unlinkat(root, name.c_str(), AT_REMOVEDIR);
  ::close(root);
  ::rmdir(dir.c_str());
  return ev;
}

void RecordCapInForce(const std::string& dir, const CapInForce& cap) {
  const int root = OpenRoot(dir);
  if (root < 0) return;
  char tmp[64];
  std::snprintf(tmp, sizeof tmp, "%s.tmp.%ld", kCapFile, long(::getpid()));
  const int fd = ::openat(root, tmp, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd >= 0) {
    char text[128];
    const int n = std::snprintf(text, sizeof text, "%.17g %s\n", cap.max_mb, cap.source.c_str());
    const bool ok = n > 0 && ::write(fd, text, std::size_t(n)) == n;
    ::close(fd);
    if (!ok || ::renameat(root, tmp, root, kCapFile) != 0) ::unlinkat(root, tmp, 0);
  }
  ::close(root);
}

std::optional<CapInForce> ReadCapInForce(const std::string& dir) {
  const int root = OpenRoot(dir);
  if (root < 0) return std::nullopt;
  const int fd = ::openat(root, kCapFile, O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  ::close(root);
  if (fd < 0) return std::nullopt;
  char text[128] = {};
  struct stat st {};
  const ssize_t n = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? ::read(fd, text, sizeof text - 1) : -1;
  ::close(fd);
  if (n <= 0) return std::nullopt;
  char source[64] = {};
  CapInForce c;
  if (std::sscanf(text, "%lf %63s", &c.max_mb, source) != 2 || !(c.max_mb >= 0) || c.max_mb > 1e7) return std::nullopt;
  c.source = source;
  if (c.source != "--cache-max-mb" && c.source != "default") return std::nullopt;
  return c;
}

}  // namespace seedsim::pipeline
