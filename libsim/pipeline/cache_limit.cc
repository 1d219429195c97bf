#include "pipeline/cache_limit.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <vector>

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {

// The caches' own file names: a 16-digit hex key, ".wf" or ".bin", and for a
// temporary file a ".tmp..." suffix. Anything else is not ours and is left alone.
bool OwnName(const std::string& name, bool* temporary) {
  if (name.size() < 19) return false;
  for (int i = 0; i < 16; ++i)
    if (!std::isxdigit(static_cast<unsigned char>(name[std::size_t(i)]))) return false;
  std::string rest = name.substr(16);
  *temporary = false;
  if (const std::size_t t = rest.find(".tmp"); t != std::string::npos) {
    *temporary = true;
    rest = rest.substr(0, t);
  }
  return rest == ".wf" || rest == ".bin";
}

struct File {
  fs::path path;
  std::string stage;
  std::uint64_t bytes;
  fs::file_time_type used;
  bool temporary;
};

// Entries are exactly two levels down: <dir>/<stage>/<key>.<ext>.
std::vector<File> List(const std::string& dir) {
  std::vector<File> files;
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return files;
  for (fs::directory_iterator st(dir, ec), end; !ec && st != end; st.increment(ec)) {
    std::error_code e1;
    if (!st->is_directory(e1)) continue;
    for (fs::directory_iterator it(st->path(), e1); !e1 && it != end; it.increment(e1)) {
      std::error_code e2;
      if (!it->is_regular_file(e2)) continue;
      File f{it->path(), st->path().filename().string(), 0, {}, false};
      if (!OwnName(f.path.filename().string(), &f.temporary)) continue;
      f.bytes = it->file_size(e2);
      if (e2) continue;  // removed meanwhile
      f.used = it->last_write_time(e2);
      if (e2) continue;
      files.push_back(std::move(f));
    }
  }
  return files;
}

}  // namespace

std::string DefaultCacheDir() {
  if (const char* d = std::getenv("SEEDSIM_CACHE_DIR"); d && *d) return d;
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

Eviction EnforceCacheLimit(const std::string& dir, std::uint64_t max_bytes) {
  Eviction ev;
  std::vector<File> files = List(dir);
  const auto stale = fs::file_time_type::clock::now() - std::chrono::hours(1);
  std::uint64_t total = 0;
  std::vector<File> entries;
  for (File& f : files) {
    if (f.temporary) {
      std::error_code ec;
      if (f.used < stale) fs::remove(f.path, ec);
      continue;
    }
    total += f.bytes;
    entries.push_back(std::move(f));
  }
  if (max_bytes == 0 || total <= max_bytes) return ev;
  std::sort(entries.begin(), entries.end(), [](const File& a, const File& b) {
    return a.used != b.used ? a.used < b.used : a.path < b.path;
  });
  for (const File& f : entries) {
    if (total <= max_bytes) break;
    std::error_code ec;
    if (fs::remove(f.path, ec) && !ec) {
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
    std::error_code ec;
    if (fs::remove(f.path, ec) && !ec && !f.temporary) {
      ++ev.entries;
      ev.bytes += f.bytes;
    }
  }
  // Remove the stage folders and the folder itself if that left them empty
  // (fs::remove refuses a folder that is not empty).
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return ev;
  std::vector<fs::path> stages;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_directory(ec)) stages.push_back(it->path());
  for (const fs::path& d : stages) fs::remove(d, ec);
  fs::remove(dir, ec);
  return ev;
}

}  // namespace seedsim::pipeline
