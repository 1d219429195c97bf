// seedsim::pipeline::ContentCache — results on disk under content hashes.
//
// An entry is a named set of arrays and scalars stored in one file
// <dir>/<stage>/<key>.bin, written to a temporary file and renamed, with a
// header holding a magic string, the payload length and an FNV-1a checksum;
// the payload records the entry's own stage and full key. A corrupt, partial
// or misplaced entry (its stored key is not the one asked for, e.g. two
// entries swapped) is detected on read, reported once through the warning
// callback, removed, and treated as a miss, never used. A hit sets the
// entry's modification time to now (its last use, for least-recently-used
// eviction: pipeline/cache_limit.h).
//
// Thread-safety: distinct keys may be written concurrently; writers of the
// same key race harmlessly (last rename wins, both complete).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace seedsim::pipeline {

struct Blob {
  std::map<std::string, std::vector<double>> arrays;
  std::map<std::string, double> scalars;
  std::map<std::string, std::string> strings;
};

// Builds a content key: feed every input, then Hex().
class KeyBuilder {
 public:
  KeyBuilder& Add(const std::string& name, double v);
  KeyBuilder& Add(const std::string& name, const std::string& v);
  KeyBuilder& Add(const std::string& name, const std::vector<double>& v);
  std::string Hex() const;

 private:
  std::uint64_t h_ = 1469598103934665603ull;
  void Mix(const void* data, std::size_t n);
};

class ContentCache {
 public:
  // An empty dir disables the cache (every Get misses, Put does nothing).
  explicit ContentCache(std::string dir);
  std::optional<Blob> Get(const std::string& stage, const std::string& key) const;
  void Put(const std::string& stage, const std::string& key, const Blob& blob) const;
  std::string PathOf(const std::string& stage, const std::string& key) const;
  bool enabled() const { return !dir_.empty(); }
  int corrupt_entries_seen() const { return corrupt_; }
  // Receives one message per rejected entry (default: none).
  void SetWarningCallback(std::function<void(const std::string&)> warn) { warn_ = std::move(warn); }

 private:
  void Warn(const std::string& message) const;
  std::string dir_;
  mutable int corrupt_ = 0;
  std::function<void(const std::string&)> warn_;
};

}  // namespace seedsim::pipeline
