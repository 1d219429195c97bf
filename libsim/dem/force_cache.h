// seedsim::dem::ForceCache — force waveforms cached on disk.
//
// Key: a canonical text of every input of the request (all fields that can
// change the numbers, printed with 17 significant digits), the model name and
// the model identity (kFullModelVersion, or the reduced model's version plus
// a hash of its parameter file). The thread count is left out on purpose: the
// full DEM is bit-identical for 1 and 2 threads. File name: 64-bit FNV-1a of
// the key, in hex, ".wf".
//
// File layout (little-endian):
//   "SEEDSIMWF" + format byte | u64 header bytes | header (JSON: key text +
//   scalar results) | u64 sample count | u32 channel count | doubles |
//   u64 FNV-1a checksum of everything before it.
// Written to a unique temporary file in the same directory, flushed, then
// renamed over the final name (atomic on POSIX), so readers never see a
// partial entry. On load, magic, lengths (against the file size), checksum
// and the full key text are verified; any mismatch counts as a miss, the bad
// file is removed, reported once through the warning callback, and the
// waveform is recomputed.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "force_model.h"

namespace seedsim::dem {

constexpr int kFullModelVersion = 2;  // 2: bodies numbered bottom to top at insertion
// Revision of the reduced model's generator code, part of its id beside the
// parameter file's version and hash: bump it when a code change alters the
// waveforms for the same parameters (2: shape tapered to the rigid bed's
// between Γ = 1 and the lowest node).
constexpr int kReducedCodeRevision = 2;

// 64-bit FNV-1a (offset basis 14695981039346656037). Not a checksum against
// tampering: entries are authenticated with dem/cache_auth.h.
uint64_t Fnv1a64(const void* data, size_t n, uint64_t h = 14695981039346656037ull);

class CacheAuthenticator;
// Decodes the bytes of a force cache entry for `key`; nullopt (and the reason
// in *why) unless the magic, lengths, tag and stored key all check out.
// Never throws on bad bytes.
std::optional<ForceWaveform> DecodeForceEntry(std::string_view file, const std::string& key,
                                              const CacheAuthenticator& auth, std::string* why);
// The bytes of the entry for `key` (what Store writes).
std::string EncodeForceEntry(const std::string& key, const ForceWaveform& w, const CacheAuthenticator& auth);

class ForceCache {
 public:
  // An empty dir disables the cache: Load misses, Store does nothing. A hit
  // sets the entry's modification time to now (its last use, for
  // least-recently-used eviction, pipeline/cache_limit.h). An enabled cache
  // reads the key (CacheAuthenticator::Default(); throws CacheKeyError).
  explicit ForceCache(std::string dir);
  static std::string KeyFor(const ForceRequest& req, const std::string& model, const std::string& model_id);
  std::string PathFor(const std::string& key) const;
  std::optional<ForceWaveform> Load(const std::string& key) const;
  void Store(const std::string& key, const ForceWaveform& w) const;
  // Returns the cached waveform, or runs `compute`, stores and returns it.
  ForceWaveform GetOrCompute(const std::string& key, const std::function<ForceWaveform()>& compute,
                             bool* hit = nullptr) const;
  const std::string& dir() const { return dir_; }
  // Receives one message per rejected entry (default: none).
  void SetWarningCallback(std::function<void(const std::string&)> warn) { warn_ = std::move(warn); }
  // File names of the entries this object stored since the last call (for
  // eviction limited to what a run wrote, pipeline/cache_limit.h).
  std::set<std::string> TakeWritten() const;

 private:
  bool FolderIsSafe() const;
  std::string dir_;
  const CacheAuthenticator* auth_ = nullptr;
  std::function<void(const std::string&)> warn_;
  struct Written;
  std::shared_ptr<Written> written_;
};

// Identity string of a reduced-parameter file: version + FNV-1a of its bytes.
std::string ReducedModelId(const std::string& params_path, int model_version);

}  // namespace seedsim::dem
