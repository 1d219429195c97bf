// Caches that cannot be forged or turned outward (issue 25 item 3): a forged
// entry (valid layout, tag made without the user's key, as the old FNV
// "checksum" could be recomputed), an entry or stage folder that is a
// symbolic link, eviction and clear never reaching outside the cache, a
// scene's cap evicting only what its run wrote, and the key file's checks.
// Every file lives in a private temporary folder (the key too:
// tests/support/cache_key_env.cc).
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dem/cache_auth.h"
#include "dem/force_cache.h"
#include "pipeline/cache_limit.h"
#include "pipeline/content_cache.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"

namespace seedsim::pipeline {
namespace {

namespace fs = std::filesystem;

// A private temporary folder, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "seedsim-cache-security.XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
    path = t;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void Write(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << bytes;
}

Blob Reading(double v) {
  Blob b;
  b.scalars["reading_v"] = v;
  b.arrays["t_s"] = {0.0, 1e-3};
  return b;
}

dem::CacheAuthenticator OtherKey() {
  dem::CacheAuthenticator::Key k;
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<unsigned char>(i * 7 + 1);
  return dem::CacheAuthenticator(k);
}

TEST(CacheSecurity, ForgedCircuitEntryIsAMiss) {
  TempDir t;
  ContentCache c((t.path / "cache").string());
  std::vector<std::string> warnings;
  c.SetWarningCallback([&](const std::string& m) { warnings.push_back(m); });
  KeyBuilder k;
  k.Add("force", "model=reduced;f=11").Add("sensor_area_cm2", 4.0);
  c.Put("circuit", k.Text(), Reading(3.380));
  ASSERT_EQ(c.Get("circuit", k.Text())->scalars.at("reading_v"), 3.380);
  // The attacker writes a well-formed entry for the same input, with every
  // check an outsider can compute (length, stage, key text, a tag under a
  // key of their own): it must not be read.
  const std::string path = c.PathOf("circuit", k.Text());
  Write(path, EncodeEntry("circuit", k.Text(), Reading(1.234), OtherKey()));
  EXPECT_FALSE(c.Get("circuit", k.Text()));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("corrupt or forged"), std::string::npos) << warnings[0];
  EXPECT_FALSE(fs::exists(path));  // removed, recomputed by the caller
  // Flipping one payload byte of a genuine entry: also a miss.
  c.Put("circuit", k.Text(), Reading(3.380));
  std::string bytes = Slurp(path);
  bytes.back() ^= 1;
  Write(path, bytes);
  EXPECT_FALSE(c.Get("circuit", k.Text()));
  // A genuine entry moved to another input's name: a miss (stored key differs).
  KeyBuilder k2;
  k2.Add("force", "model=reduced;f=12").Add("sensor_area_cm2", 4.0);
  c.Put("circuit", k.Text(), Reading(3.380));
  fs::create_directories(fs::path(c.PathOf("circuit", k2.Text())).parent_path());
  fs::copy_file(path, c.PathOf("circuit", k2.Text()));
  EXPECT_FALSE(c.Get("circuit", k2.Text()));
  EXPECT_EQ(c.Get("circuit", k.Text())->scalars.at("reading_v"), 3.380);
}

TEST(CacheSecurity, EntryKeepsItsFullInputKey) {
  TempDir t;
  ContentCache c((t.path / "cache").string());
  KeyBuilder k;
  k.Add("reltol", 1e-7).Add("bench", "netlists/bench.cir").Add("node", std::vector<double>{1.5, 2.5});
  c.Put("circuit", k.Text(), Reading(1.0));
  const std::string bytes = Slurp(c.PathOf("circuit", k.Text()));
  EXPECT_NE(bytes.find(k.Text()), std::string::npos);  // the text itself, not a 64-bit hash of it
  EXPECT_NE(k.Text().find("reltol=9.9999999999999995e-08;"), std::string::npos) << k.Text();
  EXPECT_EQ(k.Hex().size(), 32u);
}

TEST(CacheSecurity, ForgedOrOldForceEntryIsAMiss) {
  TempDir t;
  dem::ForceCache c((t.path / "cache" / "force").string());
  dem::ForceWaveform w;
  w.model = "reduced";
  w.t_s = {0.0, 1.0};
  w.floor_z_m = {0.0, 0.0};
  w.force_n = {3.380, 3.380};
  c.Store("key", w);
  ASSERT_TRUE(c.Load("key"));
  w.force_n = {1.234, 1.234};
  Write(c.PathFor("key"), dem::EncodeForceEntry("key", w, OtherKey()));
  EXPECT_FALSE(c.Load("key"));
  // Format 1 (FNV-1a trailer): a miss, not parsed.
  std::string old = dem::EncodeForceEntry("key", w, dem::CacheAuthenticator::Default());
  old[9] = 1;
  Write(c.PathFor("key"), old);
  std::string why;
  EXPECT_FALSE(dem::DecodeForceEntry(old, "key", dem::CacheAuthenticator::Default(), &why));
  EXPECT_NE(why.find("old format"), std::string::npos) << why;
  EXPECT_FALSE(c.Load("key"));
}

TEST(CacheSecurity, SymlinkedEntryIsNotFollowed) {
  TempDir t;
  ContentCache c((t.path / "cache").string());
  KeyBuilder k;
  k.Add("x", 1.0);
  KeyBuilder other;
  other.Add("x", 2.0);
  // A genuine entry outside the cache, linked in under the asked-for name.
  ContentCache outside((t.path / "outside").string());
  outside.Put("circuit", k.Text(), Reading(1.234));
  const fs::path target = outside.PathOf("circuit", k.Text());
  const fs::path link = c.PathOf("circuit", k.Text());
  fs::create_directories(link.parent_path());
  fs::create_symlink(target, link);
  std::vector<std::string> warnings;
  c.SetWarningCallback([&](const std::string& m) { warnings.push_back(m); });
  EXPECT_FALSE(c.Get("circuit", k.Text()));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("symbolic link"), std::string::npos) << warnings[0];
  EXPECT_TRUE(fs::exists(target));
  // Put replaces the link with a file; the target is untouched.
  const std::string before = Slurp(target);
  c.Put("circuit", k.Text(), Reading(3.380));
  EXPECT_FALSE(fs::is_symlink(link));
  EXPECT_EQ(Slurp(target), before);
  EXPECT_EQ(c.Get("circuit", k.Text())->scalars.at("reading_v"), 3.380);
  // A stage folder that is a link: neither read nor written through.
  ContentCache c2((t.path / "cache2").string());
  fs::create_directories(t.path / "cache2");
  fs::create_directory_symlink(t.path / "outside" / "circuit", t.path / "cache2" / "circuit");
  EXPECT_FALSE(c2.Get("circuit", k.Text()));
  c2.Put("circuit", other.Text(), Reading(9.0));
  EXPECT_FALSE(fs::exists(outside.PathOf("circuit", other.Text())));
}

TEST(CacheSecurity, EvictionAndClearNeverReachOutsideTheCache) {
  TempDir t;
  const fs::path cache = t.path / "cache", outside = t.path / "outside";
  ContentCache c(cache.string());
  KeyBuilder k;
  k.Add("x", 1.0);
  c.Put("circuit", k.Text(), Reading(1.0));
  // Outside: files named and shaped exactly like entries (old 16-digit names
  // and new ones), reached through a linked stage folder and a linked entry.
  ContentCache o(outside.string());
  o.Put("circuit", k.Text(), Reading(2.0));
  Write(outside / "circuit" / "00000000000000a1.bin", std::string("SEEDCAC2") + std::string(100, 'x'));
  fs::create_directory_symlink(outside / "circuit", cache / "linked");
  fs::create_symlink(outside / "circuit" / "00000000000000a1.bin", cache / "circuit" / "00000000000000b2.bin");
  // A file with an entry's name but not an entry's bytes.
  Write(cache / "circuit" / "00000000000000c3.bin", "user notes");
  const CacheUsage u = ScanCache(cache.string());
  EXPECT_EQ(u.entries, 1u);
  EXPECT_EQ(u.stages.count("linked"), 0u);
  EXPECT_EQ(EnforceCacheLimit(cache.string(), 1).entries, 1u);  // only the real entry
  c.Put("circuit", k.Text(), Reading(1.0));
  EXPECT_EQ(ClearCache(cache.string()).entries, 1u);
  EXPECT_TRUE(fs::exists(outside / "circuit" / "00000000000000a1.bin"));
  EXPECT_TRUE(fs::exists(o.PathOf("circuit", k.Text())));
  EXPECT_TRUE(fs::is_symlink(cache / "linked"));  // not ours: left alone
  EXPECT_TRUE(fs::is_symlink(cache / "circuit" / "00000000000000b2.bin"));
  EXPECT_EQ(Slurp(cache / "circuit" / "00000000000000c3.bin"), "user notes");
}

scene::Scene ForceOnlySweep(const fs::path& dir, const std::string& name, const std::string& sma,
                            const std::string& extra = "") {
  const fs::path p = dir / (name + ".toml");
  std::ofstream(p) << "[scene]\nname = \"" << name << "\"\n[bed]\nsma_g_cm2 = [" << sma
                   << "]\n[force]\nmodel = \"reduced\"\nduration_s = 0.5\n[outputs]\nreading = false\n"
                      "force_csv = true\n"
                   << extra;
  return scene::LoadScene(p.string());
}

TEST(CacheSecurity, SceneCapCannotEvictWhatItDidNotWrite) {
  TempDir t;
  Pipeline::Options o;
  o.out_dir = (t.path / "out").string();
  o.cache_dir = (t.path / "cache").string();
  // The user's entries: three force waveforms.
  Pipeline(o).Run(ForceOnlySweep(t.path, "mine", "0.4, 0.8, 1.2"));
  ASSERT_EQ(ScanCache(o.cache_dir).entries, 3u);
  // A scene with a tiny cap evicts its own two entries, none of the user's.
  const scene::Scene hostile = ForceOnlySweep(t.path, "hostile", "0.5, 0.9", "[cache]\nmax_mb = 0.000001\n");
  const RunResult r = Pipeline(o).Run(hostile);
  EXPECT_EQ(r.evicted_entries, 2u);
  EXPECT_EQ(ScanCache(o.cache_dir).entries, 3u);
  // Entries the hostile scene only reused are not its own either.
  const RunResult r2 = Pipeline(o).Run(ForceOnlySweep(t.path, "reuse", "0.4, 0.8", "[cache]\nmax_mb = 0.000001\n"));
  EXPECT_EQ(r2.evicted_entries, 0u);
  EXPECT_EQ(ScanCache(o.cache_dir).entries, 3u);
  // The command line's cap wins over the scene's, and governs the whole folder.
  o.cache_max_mb = 0.000001;
  const RunResult r3 = Pipeline(o).Run(hostile);
  EXPECT_EQ(ScanCache(o.cache_dir).entries, 0u);
  EXPECT_EQ(r3.evicted_entries, 5u);
  const auto cap = ReadCapInForce(o.cache_dir);
  ASSERT_TRUE(cap);
  EXPECT_EQ(cap->max_mb, 0.000001);
  EXPECT_EQ(cap->source, "--cache-max-mb");
}

TEST(CacheSecurity, KeyFileIsPrivateAndUnsafeOnesAreRefused) {
  TempDir t;
  const std::string path = (t.path / "cfg" / "seedsim" / "cache.key").string();
  const dem::CacheAuthenticator a = dem::CacheAuthenticator::FromFile(path);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(st.st_size, 32);
  ASSERT_EQ(::stat((t.path / "cfg" / "seedsim").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  // The same key on a second read: tags agree; another key's do not.
  EXPECT_TRUE(dem::CacheAuthenticator::FromFile(path).Verify(a.Tag("entry"), "entry"));
  EXPECT_FALSE(OtherKey().Verify(a.Tag("entry"), "entry"));
  // Readable by others, a link, the wrong size: refused, left as they are.
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write | fs::perms::others_read);
  EXPECT_THROW(dem::CacheAuthenticator::FromFile(path), dem::CacheKeyError);
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  const std::string link = (t.path / "link.key").string();
  fs::create_symlink(path, link);
  EXPECT_THROW(dem::CacheAuthenticator::FromFile(link), dem::CacheKeyError);
  const std::string short_key = (t.path / "short.key").string();
  Write(short_key, "abc");
  fs::permissions(short_key, fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_THROW(dem::CacheAuthenticator::FromFile(short_key), dem::CacheKeyError);
  EXPECT_EQ(Slurp(short_key), "abc");
  // The location: SEEDSIM_CACHE_KEY first (set for every test run).
  EXPECT_EQ(dem::DefaultCacheKeyPath(), std::getenv("SEEDSIM_CACHE_KEY"));
}

TEST(CacheSecurity, FnvUsesThePublishedOffsetBasis) {
  // FNV-1a 64 test vectors (Fowler, Noll, Vo): "" and "a".
  EXPECT_EQ(dem::Fnv1a64("", 0), 0xcbf29ce484222325ull);
  EXPECT_EQ(dem::Fnv1a64("a", 1), 0xaf63dc4c8601ec8cull);
}

}  // namespace
}  // namespace seedsim::pipeline
