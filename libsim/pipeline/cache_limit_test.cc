// The cache folder stays bounded: LRU eviction, clearing, the scene key, and
// no cache at all leaving nothing behind.
#include "pipeline/cache_limit.h"

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dem/force_cache.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"

namespace seedsim::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path Fresh(const std::string& name) {
  const fs::path d = seedsim::testutil::PrivateTemp() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A file of `bytes` bytes last used `age_s` seconds ago, starting like a
// cache entry of its kind (the caches' magic bytes; eviction and clear remove
// nothing else).
void Make(const fs::path& p, std::size_t bytes, int age_s) {
  fs::create_directories(p.parent_path());
  const std::string name = p.filename().string();
  std::string content(bytes, 'x');
  const std::string magic = name.find(".wf") != std::string::npos    ? "SEEDSIMWF\x02"
                            : name.find(".bin") != std::string::npos ? "SEEDCAC3"
                                                                     : "";
  content.replace(0, std::min(magic.size(), bytes), magic.substr(0, bytes));
  std::ofstream(p, std::ios::binary) << content;
  fs::last_write_time(p, fs::file_time_type::clock::now() - std::chrono::seconds(age_s));
}

TEST(CacheLimit, EvictsLeastRecentlyUsedEntriesUntilUnderTheCap) {
  const fs::path d = Fresh("lru");
  Make(d / "force" / "00000000000000a1.wf", 1000, 400);   // oldest
  Make(d / "circuit" / "00000000000000b2.bin", 1000, 300);
  Make(d / "force" / "00000000000000c3.wf", 1000, 200);
  Make(d / "circuit" / "00000000000000d4.bin", 1000, 100);  // newest
  Make(d / "force" / "notes.txt", 5000, 1000);               // not ours: never counted or removed
  Make(d / "00000000000000e5.bin", 5000, 1000);              // not in a stage folder: not ours
  CacheUsage u = ScanCache(d.string());
  EXPECT_EQ(u.entries, 4u);
  EXPECT_EQ(u.bytes, 4000u);
  EXPECT_EQ(u.stages["force"].entries, 2u);
  const Eviction e = EnforceCacheLimit(d.string(), 2500);
  EXPECT_EQ(e.entries, 2u);
  EXPECT_EQ(e.bytes, 2000u);
  EXPECT_FALSE(fs::exists(d / "force" / "00000000000000a1.wf"));
  EXPECT_FALSE(fs::exists(d / "circuit" / "00000000000000b2.bin"));
  EXPECT_TRUE(fs::exists(d / "force" / "00000000000000c3.wf"));
  EXPECT_TRUE(fs::exists(d / "circuit" / "00000000000000d4.bin"));
  EXPECT_TRUE(fs::exists(d / "force" / "notes.txt"));
  EXPECT_TRUE(fs::exists(d / "00000000000000e5.bin"));
  EXPECT_EQ(EnforceCacheLimit(d.string(), 0).entries, 0u);  // 0 = no cap
}

TEST(CacheLimit, StaleTemporaryFilesGoFreshOnesStay) {
  const fs::path d = Fresh("tmp");
  Make(d / "force" / "00000000000000a1.wf.tmp.123.0", 10, 7200);
  Make(d / "force" / "00000000000000a2.wf.tmp.124.0", 10, 5);  // maybe being written right now
  EXPECT_EQ(ScanCache(d.string()).temporary_files, 2u);
  EnforceCacheLimit(d.string(), 1000000);
  EXPECT_FALSE(fs::exists(d / "force" / "00000000000000a1.wf.tmp.123.0"));
  EXPECT_TRUE(fs::exists(d / "force" / "00000000000000a2.wf.tmp.124.0"));
}

TEST(CacheLimit, ClearRemovesOnlyTheCachesFiles) {
  const fs::path d = Fresh("clear");
  Make(d / "force" / "00000000000000a1.wf", 100, 1);
  Make(d / "circuit" / "00000000000000b2.bin", 100, 1);
  Make(d / "keep" / "mine.txt", 100, 1);
  const Eviction e = ClearCache(d.string());
  EXPECT_EQ(e.entries, 2u);
  EXPECT_FALSE(fs::exists(d / "force"));
  EXPECT_FALSE(fs::exists(d / "circuit"));
  EXPECT_TRUE(fs::exists(d / "keep" / "mine.txt"));  // so d stays too
  fs::remove_all(d / "keep");
  ClearCache(d.string());
  EXPECT_FALSE(fs::exists(d));  // empty: removed
}

TEST(CacheLimit, AHitMarksTheEntryAsRecentlyUsed) {
  const fs::path d = Fresh("touch");
  dem::ForceCache cache((d / "force").string());
  dem::ForceWaveform w;
  w.model = "reduced";
  w.t_s = {0.0};
  w.floor_z_m = {0.0};
  w.force_n = {1.0};
  cache.Store("k", w);
  const fs::path p = cache.PathFor("k");
  const auto old = fs::file_time_type::clock::now() - std::chrono::hours(5);
  fs::last_write_time(p, old);
  ASSERT_TRUE(cache.Load("k"));
  EXPECT_GT(fs::last_write_time(p), old + std::chrono::hours(4));
}

scene::Scene ForceOnlySweep(const fs::path& dir, const std::string& extra = "") {
  const fs::path p = dir / "sweep.toml";
  std::ofstream(p) << "[scene]\nname = \"sweep\"\n[bed]\nsma_g_cm2 = [0.4, 0.8, 1.2]\n"
                      "[force]\nmodel = \"reduced\"\nduration_s = 0.5\n[outputs]\nreading = false\nforce_csv = true\n"
                   << extra;
  return scene::LoadScene(p.string());
}

TEST(CacheLimit, PipelineKeepsTheFolderUnderTheScenesCap) {
  const fs::path d = Fresh("scene_cap");
  // Each 0.5 s reduced-model waveform at 50 kHz is ~0.6 MB: a 1 MB cap holds one.
  const scene::Scene s = ForceOnlySweep(d, "[cache]\nmax_mb = 1\n");
  EXPECT_EQ(s.cache_max_mb, 1.0);
  Pipeline::Options o;
  o.out_dir = (d / "out").string();
  o.cache_dir = (d / "cache").string();
  const RunResult r = Pipeline(o).Run(s);
  EXPECT_GE(r.evicted_entries, 2u);
  const CacheUsage u = ScanCache(o.cache_dir);
  EXPECT_LE(u.bytes, 1000000u);
  EXPECT_EQ(u.entries, 1u);
  // The option wins over the scene key.
  o.cache_max_mb = 0.0;
  const RunResult r2 = Pipeline(o).Run(s);
  EXPECT_EQ(r2.evicted_entries, 0u);
  EXPECT_EQ(ScanCache(o.cache_dir).entries, 3u);
}

TEST(CacheLimit, NoCacheLeavesNothingInTheTemporaryFolder) {
  const fs::path d = Fresh("nocache");
  const fs::path tmp = d / "tmp";
  fs::create_directories(tmp);
  const char* old = std::getenv("TMPDIR");
  const std::string saved = old ? old : "";
  ::setenv("TMPDIR", tmp.c_str(), 1);
  const scene::Scene s = ForceOnlySweep(d);
  Pipeline::Options o;
  o.out_dir = (d / "out").string();
  o.cache_dir = "";
  const RunResult r = Pipeline(o).Run(s);
  if (old) ::setenv("TMPDIR", saved.c_str(), 1);
  else ::unsetenv("TMPDIR");
  EXPECT_EQ(r.points.size(), 3u);
  EXPECT_TRUE(fs::is_empty(tmp)) << fs::directory_iterator(tmp)->path();
  for (const auto& p : r.points) EXPECT_EQ(p.stages.at(0).status, StageStatus::kComputed);
}

}  // namespace
}  // namespace seedsim::pipeline
