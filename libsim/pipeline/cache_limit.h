// seedsim::pipeline — the on-disk cache folder as a whole: where it is, how
// big it is, and keeping it under a size cap by evicting the least recently
// used entries.
//
// Layout: <dir>/force/*.wf (dem::ForceCache) and <dir>/<stage>/*.bin
// (ContentCache). An entry's modification time is its last use: both caches
// set it on every hit, so eviction by oldest modification time is
// least-recently-used eviction. Only files with those extensions, and the
// caches' own temporary files (*.tmp*), are ever removed; nothing else in the
// folder is touched.
//
// Thread-safety: several processes or threads may evict from the same folder
// at once (a file removed by another is skipped). Eviction never corrupts an
// entry; a reader that loses an entry just recomputes it.
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace seedsim::pipeline {

// Default size cap of the cache folder, MB (1 MB = 10^6 bytes). 0 = no cap.
constexpr double kDefaultCacheMaxMb = 2048.0;

// The cache folder every command uses unless told otherwise:
// $SEEDSIM_CACHE_DIR if set, else ".seedsim-cache" (in the working directory).
std::string DefaultCacheDir();

struct CacheUsage {
  std::uint64_t bytes = 0;        // entries only
  std::size_t entries = 0;
  struct Stage {
    std::uint64_t bytes = 0;
    std::size_t entries = 0;
  };
  std::map<std::string, Stage> stages;  // by subfolder ("force", "circuit")
  std::size_t temporary_files = 0;      // leftovers of interrupted writes
};
CacheUsage ScanCache(const std::string& dir);

struct Eviction {
  std::size_t entries = 0;
  std::uint64_t bytes = 0;
};
// Removes the least recently used entries until the entries' total size is at
// most max_bytes (0: no limit, nothing removed), and temporary files older
// than an hour.
Eviction EnforceCacheLimit(const std::string& dir, std::uint64_t max_bytes);
// Removes every entry and temporary file, then the stage folders and `dir`
// itself if they are left empty.
Eviction ClearCache(const std::string& dir);

// max_mb (MB) as bytes; negative or NaN are refused by the callers.
inline std::uint64_t MbToBytes(double max_mb) { return std::uint64_t(max_mb * 1e6); }

}  // namespace seedsim::pipeline
