// seedsim::dem — authentication of cache entries (force waveforms and circuit
// results), so that an entry seedsim did not write is never used.
//
// Every entry carries a tag: keyed BLAKE2b-256 (libsodium crypto_generichash)
// over its full input key text and its payload. The 32-byte key is a file
// outside every cache folder, readable by its owner only:
//   $SEEDSIM_CACHE_KEY if set (the key file's path), else
//   $XDG_CONFIG_HOME/seedsim/cache.key, else ~/.config/seedsim/cache.key.
// It is created on first use (random bytes, mode 0600, O_EXCL, linked into
// place atomically, so concurrent first users agree on one key); an existing
// key file that is not a regular file owned by the user, is readable or
// writable by group or others, or is not 32 bytes long is refused
// (CacheKeyError), never repaired or replaced. Anyone who can write the cache
// folder but not read the key cannot make an entry seedsim accepts.
//
// Thread-safety: CacheAuthenticator is immutable after construction; Default()
// may be called from any thread.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>

namespace seedsim::dem {

// The key file cannot be read, created, or is unsafe; what() names the file.
class CacheKeyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr std::size_t kCacheTagBytes = 32;  // BLAKE2b-256 tag, raw bytes

// The key file's path (see above); throws CacheKeyError if neither
// SEEDSIM_CACHE_KEY, XDG_CONFIG_HOME nor HOME is set.
std::string DefaultCacheKeyPath();

class CacheAuthenticator {
 public:
  using Key = std::array<unsigned char, 32>;
  explicit CacheAuthenticator(const Key& key) : key_(key) {}
  // The key in `path`, created if the file does not exist (its folder is
  // created with mode 0700). Throws CacheKeyError.
  static CacheAuthenticator FromFile(const std::string& path);
  // The key at DefaultCacheKeyPath(), read once per path and process.
  static const CacheAuthenticator& Default();
  // Tag over the concatenation a || b (kCacheTagBytes raw bytes).
  std::string Tag(std::string_view a, std::string_view b = {}) const;
  // Constant-time comparison of `tag` with Tag(a, b).
  bool Verify(std::string_view tag, std::string_view a, std::string_view b = {}) const;

 private:
  Key key_;
};

// File-name hash of an entry's key text: 32 hex digits (unkeyed BLAKE2b-128).
// Names only spread entries over files; the full key text inside the entry is
// what is checked on read.
std::string ContentName(std::string_view text);

}  // namespace seedsim::dem
