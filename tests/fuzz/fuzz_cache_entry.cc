// libFuzzer target: the cache entry decoders (pipeline::DecodeEntry for
// circuit results, dem::DecodeForceEntry for force waveforms) on arbitrary
// bytes. Each input is used three ways: (1) as a whole entry file (the tag
// check and the header checks before it); (2) as the payload of a circuit
// entry after its stage and key, wrapped with a valid tag, so the parser
// behind the tag is reached; (3) as the body of a force entry after its
// magic, with a valid tag. A decoded entry must survive re-encoding
// unchanged (a circuit entry bit for bit; a force entry's samples).
// Crashes, sanitizer reports and a failed round trip are findings.
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "dem/cache_auth.h"
#include "dem/force_cache.h"
#include "pipeline/content_cache.h"

namespace {

using seedsim::dem::CacheAuthenticator;

const CacheAuthenticator& Auth() {
  static const CacheAuthenticator a([] {
    CacheAuthenticator::Key k{};
    for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<unsigned char>(0xa5 ^ i);
    return k;
  }());
  return a;
}

void PutU64(std::string& out, std::uint64_t v) { out.append(reinterpret_cast<const char*>(&v), 8); }
void PutStr(std::string& out, std::string_view s) {
  PutU64(out, s.size());
  out += s;
}

bool SameBits(const seedsim::pipeline::Blob& a, const seedsim::pipeline::Blob& b) {
  if (a.arrays.size() != b.arrays.size() || a.scalars.size() != b.scalars.size() || a.strings != b.strings) return false;
  for (auto i = a.arrays.begin(), j = b.arrays.begin(); i != a.arrays.end(); ++i, ++j)
    if (i->first != j->first || i->second.size() != j->second.size() ||
        std::memcmp(i->second.data(), j->second.data(), i->second.size() * sizeof(double)) != 0)
      return false;
  for (auto i = a.scalars.begin(), j = b.scalars.begin(); i != a.scalars.end(); ++i, ++j)
    if (i->first != j->first || std::memcmp(&i->second, &j->second, sizeof(double)) != 0) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const std::string stage = "circuit", key = "k";
  std::string why;
  // (1) The bytes as a file.
  (void)seedsim::pipeline::DecodeEntry(in, stage, key, Auth(), &why);
  (void)seedsim::dem::DecodeForceEntry(in, key, Auth(), &why);
  // (2) A circuit entry with this payload (after its stage and key) and a valid tag.
  std::string payload;
  PutStr(payload, stage);
  PutStr(payload, key);
  payload += in;
  std::string head("SEEDCAC3", 8);
  PutU64(head, payload.size());
  const std::string file = head + Auth().Tag(head, payload) + payload;
  if (auto b = seedsim::pipeline::DecodeEntry(file, stage, key, Auth(), &why)) {
    const std::string again = seedsim::pipeline::EncodeEntry(stage, key, *b, Auth());
    auto b2 = seedsim::pipeline::DecodeEntry(again, stage, key, Auth(), &why);
    if (!b2 || !SameBits(*b, *b2)) __builtin_trap();
  }
  // (3) A force entry with this body (after its magic) and a valid tag.
  std::string body("SEEDSIMWF\x02", 10);
  body += in;
  body += Auth().Tag(body);
  if (auto w = seedsim::dem::DecodeForceEntry(body, key, Auth(), &why)) {
    // Re-encoding must not crash; it may not decode (JSON has no infinities).
    const std::string again = seedsim::dem::EncodeForceEntry(key, *w, Auth());
    auto w2 = seedsim::dem::DecodeForceEntry(again, key, Auth(), &why);
    if (w2 && w2->force_n != w->force_n && w->force_n == w->force_n) __builtin_trap();
  }
  return 0;
}
