// Force cache: round trip, key coverage, corrupt / partial entries never used.
#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "dem/force_cache.h"
#include "dem/force_model.h"
#include "dem/force_recorder.h"
#include "dem/reduced_model.h"

namespace seedsim::dem {
namespace {

namespace fs = std::filesystem;

std::string TempDir() {
  const fs::path p = seedsim::testutil::PrivateTemp() / "cache";
  fs::remove_all(p);
  return p.string();
}

ForceWaveform Sample(double scale) {
  ForceRequest r;
  r.duration_s = 0.2;
  ReducedShape s;
  s.width_s = 0.7e-3 * scale;
  return RunReducedShape(r, s);
}

TEST(ForceCache, RoundTripIsExact) {
  const std::string dir = TempDir();
  ForceCache c(dir);
  const ForceWaveform w = Sample(1);
  const std::string key = "k1";
  EXPECT_FALSE(c.Load(key).has_value());
  c.Store(key, w);
  const auto back = c.Load(key);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->force_n, w.force_n);
  EXPECT_EQ(back->floor_z_m, w.floor_z_m);
  EXPECT_EQ(back->t_s, w.t_s);
  EXPECT_EQ(back->seed_count, w.seed_count);
  EXPECT_EQ(back->weight_n, w.weight_n);
  EXPECT_EQ(back->mean_force_n, w.mean_force_n);
  // No temporary files left behind.
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().extension(), ".wf");
  fs::remove_all(dir);
}

TEST(ForceCache, CorruptOrPartialEntriesAreRecomputed) {
  const std::string dir = TempDir();
  ForceCache c(dir);
  const ForceWaveform w = Sample(1);
  const std::string key = "k2";
  const std::string path = c.PathFor(key);
  int computed = 0;
  auto compute = [&] {
    ++computed;
    return w;
  };
  bool hit = true;
  c.GetOrCompute(key, compute, &hit);
  EXPECT_FALSE(hit);
  c.GetOrCompute(key, compute, &hit);
  EXPECT_TRUE(hit);
  EXPECT_EQ(computed, 1);
  const auto size = fs::file_size(path);
  // 1) flip one byte in the middle of the payload
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2));
    char ch;
    f.seekg(static_cast<std::streamoff>(size / 2));
    f.get(ch);
    f.seekp(static_cast<std::streamoff>(size / 2));
    f.put(static_cast<char>(ch ^ 0x10));
  }
  EXPECT_FALSE(c.Load(key).has_value());
  EXPECT_FALSE(fs::exists(path)) << "a corrupt entry is removed";
  const ForceWaveform again = c.GetOrCompute(key, compute, &hit);
  EXPECT_FALSE(hit);
  EXPECT_EQ(computed, 2);
  EXPECT_EQ(again.force_n, w.force_n);
  // 2) truncated (partial) file
  fs::resize_file(path, size - 100);
  EXPECT_FALSE(c.Load(key).has_value());
  // 3) empty file and garbage
  { std::ofstream(path, std::ios::binary) << ""; }
  EXPECT_FALSE(c.Load(key).has_value());
  { std::ofstream(path, std::ios::binary) << "SEEDSIMWF garbage garbage garbage garbage"; }
  EXPECT_FALSE(c.Load(key).has_value());
  c.GetOrCompute(key, compute, &hit);
  EXPECT_EQ(computed, 3);
  EXPECT_TRUE(c.Load(key).has_value());
  fs::remove_all(dir);
}

TEST(ForceCache, KeyCoversEveryInput) {
  std::set<std::string> keys;
  auto add = [&](const ForceRequest& r, const std::string& model = "full", const std::string& id = "full-v1") {
    keys.insert(ForceCache::KeyFor(r, model, id));
  };
  ForceRequest base;
  add(base);
  int n = 1;
  auto vary = [&](auto f) {
    ForceRequest r = base;
    f(r);
    add(r);
    ++n;
    EXPECT_EQ(keys.size(), static_cast<size_t>(n));
  };
  vary([](ForceRequest& r) { r.seed_type = 2; });
  vary([](ForceRequest& r) { r.freq_hz = 11.000001; });
  vary([](ForceRequest& r) { r.amp_m = 0.0040001; });
  vary([](ForceRequest& r) { r.sma_g_cm2 = 1.2; });
  vary([](ForceRequest& r) { r.duration_s = 0.6; });
  vary([](ForceRequest& r) { r.seed = 2; });
  vary([](ForceRequest& r) { r.patch_m = 0.021; });
  vary([](ForceRequest& r) { r.sample_hz = 25000; });
  vary([](ForceRequest& r) { r.spheres_per_seed = 3; });
  vary([](ForceRequest& r) { r.dt_fraction = 0.1; });
  vary([](ForceRequest& r) { r.warmup_cycles = 3; });
  vary([](ForceRequest& r) { r.direction[0] = 0.1; });
  vary([](ForceRequest& r) { r.sensor = true; });
  add(base, "full", "full-v2");
  add(base, "reduced", "reduced-v1.1-abc");
  EXPECT_EQ(keys.size(), static_cast<size_t>(n + 2));
  // Threads do not change the numbers, so they are not part of the key.
  ForceRequest t = base;
  t.threads = 2;
  EXPECT_EQ(ForceCache::KeyFor(t, "full", "full-v1"), ForceCache::KeyFor(base, "full", "full-v1"));
}

TEST(ForceRecorder, IntervalAverageKeepsShortImpacts) {
  // A 10 µs impact of 1 N·(1/10 µs) inside a 50 µs sample, with 1 µs steps
  // straddling sample boundaries (t0 offset by 0.3 µs).
  ForceRecorder rec(20000, 0.3e-6);
  double total = 0;
  for (int k = 0; k < 200; ++k) {
    const double t = k * 1e-6;
    const double f = (k >= 95 && k < 105) ? 1e5 : 2.0;
    rec.Add(t, 1e-6, f);
    if (t + 1e-6 > 0.3e-6) total += f * (std::min(1e-6, t + 1e-6 - 0.3e-6));
  }
  const auto s = rec.Samples(0, 0.3e-6 + 150e-6);
  ASSERT_EQ(s.size(), 3u);
  double sum = 0;
  for (double v : s) sum += v / 20000;
  EXPECT_NEAR(sum, rec.Impulse(0, 0.3e-6, 0.3e-6 + 150e-6), 1e-15);
  // The impact (1 N s in total) lies in samples 1 and 2 (95–105 µs spans the 100.3 µs boundary).
  EXPECT_NEAR((s[1] + s[2]) / 20000, 1.0 + 2.0 * 100e-6 - 2.0 * 10e-6, 1e-9);
}

}  // namespace
}  // namespace seedsim::dem
