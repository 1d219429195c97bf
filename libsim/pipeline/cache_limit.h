// seedsim::pipeline — the on-disk cache folder as a whole: where it is, how
// big it is, and keeping it under a size cap by evicting the least recently
// used entries.
//
// Layout: <dir>/force/*.wf (dem::ForceCache) and <dir>/<stage>/*.bin
// (ContentCache). An entry's modification time is its last use: both caches
// set it on every hit, so eviction by oldest modification time is
// least-recently-used eviction. Only regular files with the caches' names
// (16 or 32 hex digits, ".wf" or ".bin", or their temporary files "*.tmp*")
// that start with the caches' magic bytes are ever counted or removed, and
// only in stage folders that are real directories: a symbolic link (stage
// folder or entry) is never followed, never removed; nothing else in the
// folder is touched. Removal goes through the stage folder's descriptor
// (unlinkat), so swapping a stage folder for a link mid-walk cannot point it
// elsewhere.
//
// Thread-safety: several processes or threads may evict from the same folder
// at once (a file removed by another is skipped). Eviction never corrupts an
// entry; a reader that loses an entry just recomputes it.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>

namespace seedsim::pipeline {

// Default size cap of the cache folder, MB (1 MB = 10^6 bytes). 0 = no cap.
// A default calibration (calibration/default.toml) leaves 1533 MB (1422 force
// waveforms, 1529 MB; 1422 circuit results, 4 MB), so this holds two with
// a third of the cap to spare.
constexpr double kDefaultCacheMaxMb = 4096.0;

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
// than an hour. With `only`, just the entries named there ("<stage>/<file
// name>", e.g. what one run wrote: ContentCache/ForceCache::TakeWritten) may
// be removed, however far the folder stays above the cap; the temporary files
// are then left alone too.
Eviction EnforceCacheLimit(const std::string& dir, std::uint64_t max_bytes,
                           const std::set<std::string>* only = nullptr);
// Removes every entry and temporary file, then the stage folders and `dir`
// itself if they are left empty.
Eviction ClearCache(const std::string& dir);

// The cap in force: what the last run that enforced a cap on `dir` used,
// recorded in <dir>/cap-in-force (a small text file, data only).
struct CapInForce {
  double max_mb = kDefaultCacheMaxMb;
  std::string source = "default";  // "--cache-max-mb" or "default"
};
// Records `cap` (best effort: a failure to write is ignored; nothing is
// written through a symbolic link or into a folder that does not exist).
void RecordCapInForce(const std::string& dir, const CapInForce& cap);
// The recorded cap, or nullopt if none (or unreadable).
std::optional<CapInForce> ReadCapInForce(const std::string& dir);

// max_mb (MB) as bytes; negative or NaN are refused by the callers.
inline std::uint64_t MbToBytes(double max_mb) { return std::uint64_t(max_mb * 1e6); }

}  // namespace seedsim::pipeline
