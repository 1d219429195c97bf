// seedsim::pipeline::ContentCache — results on disk under content keys.
//
// An entry is a named set of arrays and scalars stored in one file
// <dir>/<stage>/<name>.bin, name = dem::ContentName(key text) (32 hex
// digits), written to a temporary file (O_EXCL, never through a symbolic
// link) and renamed. Format 3: magic | u64 payload length | 32-byte tag |
// payload, where the payload starts with the entry's stage and its full key
// text (every input, KeyBuilder::Text), then the arrays, scalars and strings,
// and the tag is keyed BLAKE2b over magic, length and payload
// (dem/cache_auth.h; the key lives outside the cache folder). An entry that
// is corrupt, partial, of an older format, forged (its tag does not verify)
// or misplaced (its stored key is not the one asked for) is reported once
// through the warning callback, removed, and treated as a miss, never used.
// A symbolic link in place of an entry or of the stage folder is never
// followed (a miss; nothing is stored through it). A hit sets the entry's
// modification time to now (its last use, for least-recently-used eviction:
// pipeline/cache_limit.h).
//
// Thread-safety: distinct keys may be written concurrently; writers of the
// same key race harmlessly (last rename wins, both complete).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace seedsim::dem {
class CacheAuthenticator;
}

namespace seedsim::pipeline {

struct Blob {
  std::map<std::string, std::vector<double>> arrays;
  std::map<std::string, double> scalars;
  std::map<std::string, std::string> strings;
  bool operator==(const Blob&) const = default;
};

// Builds a content key: feed every input, then Text() (the full canonical
// text of the inputs, stored in the entry and compared on read) or Hex() (its
// 32-hex-digit name, dem::ContentName). Numbers are printed with 17
// significant digits, strings length-prefixed, so distinct inputs give
// distinct texts.
class KeyBuilder {
 public:
  KeyBuilder& Add(const std::string& name, double v);
  KeyBuilder& Add(const std::string& name, const std::string& v);
  KeyBuilder& Add(const std::string& name, const std::vector<double>& v);
  // A large input (e.g. a file's bytes) by its BLAKE2b-256 digest.
  KeyBuilder& AddDigest(const std::string& name, std::string_view bytes);
  const std::string& Text() const { return text_; }
  std::string Hex() const;

 private:
  std::string text_;
};

// The bytes of an entry (what Put writes) and their decoding (what Get
// checks): nullopt and the reason in *why unless magic, length, tag, stage
// and key text all check out. DecodeEntry never throws on bad bytes.
std::string EncodeEntry(const std::string& stage, const std::string& key_text, const Blob& blob,
                        const dem::CacheAuthenticator& auth);
std::optional<Blob> DecodeEntry(std::string_view file, const std::string& stage, const std::string& key_text,
                                const dem::CacheAuthenticator& auth, std::string* why);

class ContentCache {
 public:
  // An empty dir disables the cache (every Get misses, Put does nothing). An
  // enabled cache reads the key (dem::CacheAuthenticator::Default(); throws
  // dem::CacheKeyError).
  explicit ContentCache(std::string dir);
  // `key` is the full key text (KeyBuilder::Text()).
  std::optional<Blob> Get(const std::string& stage, const std::string& key) const;
  void Put(const std::string& stage, const std::string& key, const Blob& blob) const;
  std::string PathOf(const std::string& stage, const std::string& key) const;
  bool enabled() const { return !dir_.empty(); }
  int corrupt_entries_seen() const { return corrupt_; }
  // Receives one message per rejected entry (default: none).
  void SetWarningCallback(std::function<void(const std::string&)> warn) { warn_ = std::move(warn); }
  // "<stage>/<file name>" of the entries this object stored since the last
  // call (for eviction limited to what a run wrote, pipeline/cache_limit.h).
  std::set<std::string> TakeWritten() const;

 private:
  void Warn(const std::string& message) const;
  bool StageIsSafe(const std::string& stage) const;
  std::string dir_;
  const dem::CacheAuthenticator* auth_ = nullptr;
  mutable int corrupt_ = 0;
  std::function<void(const std::string&)> warn_;
  struct Written;
  std::shared_ptr<Written> written_;
};

}  // namespace seedsim::pipeline
