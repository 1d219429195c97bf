// The circuit cache entry: CircuitResult round-trips through its versioned
// serialisation and the real on-disk cache; an entry of another schema, with
// a field missing or one unknown, is a miss.
#include "pipeline/stage_results.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "testing/private_temp.h"

namespace seedsim::pipeline {
namespace {

// Every member set, none to its default.
CircuitResult Full() {
  CircuitResult r;
  r.reading_v = 1.2345678901234567;
  r.settled = true;
  r.cycles_simulated = 17;
  r.time_points = 123456;
  r.ac_points = 321;
  r.circuit_wall_s = 0.75;
  r.error_estimate_v = 3.5e-6;
  r.recovery_rung = 1;
  r.reading_path = "split";
  r.reading_path_note = "a note";
  r.guard_margin_v = 0.42;
  r.guard_slew_fraction = 0.125;
  r.stage_swing_v = {{"out_diff", {-0.5, 0.5}}, {"out", {1.0, 1.25}}};
  r.node_time_s = {0.0, 1e-3, 2e-3};
  r.node_values = {{"v(out)", {1.0, 1.1, 1.2}}, {"v(out_env)", {0.1, 0.2, 0.3}}};
  CircuitSpectra sp;
  sp.freq_hz = {0.0, 11.0, 22.0};
  sp.amplitude = {{"force_n", {1, 2, 3}}, {"out_v", {4, 5, 6}}};
  sp.psi_deg = -12.5;
  sp.residual_inertia_v = 1e-4;
  sp.seed_signal_v = 0.25;
  r.spectra = sp;
  r.force_in_validated_range = false;
  r.force_range_note = "outside";
  r.weight_n = 9.81;
  r.mean_force_n = 9.8;
  r.seed_count = 777;
  r.averaged_cycles = 96;
  r.scatter_cycles = 125;
  r.cycle_scatter_rel = 0.02;
  r.scatter_lag1 = -0.1;
  r.sensor1_min_v = 2.4;
  r.sensor1_max_v = 2.6;
  r.sensor2_min_v = 2.45;
  r.sensor2_max_v = 2.55;
  r.sensor_clipped_samples = 5;
  return r;
}

TEST(CircuitResultSerialisation, RoundTripsEveryField) {
  const CircuitResult r = Full();
  const std::optional<CircuitResult> back = DecodeCircuitResult(EncodeCircuitResult(r));
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, r);
  EXPECT_EQ(back->node_values.at("v(out)"), r.node_values.at("v(out)"));
  // The default (absent optionals, no spectra, no waveforms) too.
  const CircuitResult plain;
  const std::optional<CircuitResult> plain_back = DecodeCircuitResult(EncodeCircuitResult(plain));
  ASSERT_TRUE(plain_back);
  EXPECT_EQ(*plain_back, plain);
  EXPECT_FALSE(plain_back->spectra);
  EXPECT_FALSE(plain_back->averaged_cycles);
  EXPECT_NE(*plain_back, r);
}

TEST(CircuitResultSerialisation, RoundTripsThroughTheCacheOnDisk) {
  const std::filesystem::path dir = testutil::PrivateTemp() / "circuit_result_cache";
  std::filesystem::remove_all(dir);
  const ContentCache cache(dir.string());
  const CircuitResult r = Full();
  cache.Put("circuit", "key text", EncodeCircuitResult(r));
  const std::optional<Blob> blob = cache.Get("circuit", "key text");
  ASSERT_TRUE(blob);
  const std::optional<CircuitResult> back = DecodeCircuitResult(*blob);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, r);
  std::filesystem::remove_all(dir);
}

TEST(CircuitResultSerialisation, AnotherSchemaOrAMissingOrUnknownFieldIsAMiss) {
  const Blob good = EncodeCircuitResult(Full());
  std::string why;
  Blob other_schema = good;
  other_schema.scalars.at("circuit_result_schema") = kCircuitResultSchema + 1;
  EXPECT_FALSE(DecodeCircuitResult(other_schema, &why));
  EXPECT_NE(why.find("schema"), std::string::npos) << why;
  // An entry of the old string-keyed layout (no schema field).
  Blob old = good;
  old.scalars.erase("circuit_result_schema");
  EXPECT_FALSE(DecodeCircuitResult(old, &why));
  for (const auto& [name, v] : good.scalars) {
    if (name == "guard_margin_v" || name == "guard_slew_fraction" || name == "averaged_cycles") continue;  // optional
    Blob missing = good;
    missing.scalars.erase(name);
    EXPECT_FALSE(DecodeCircuitResult(missing, &why)) << name;
  }
  for (const auto& [name, v] : good.strings) {
    Blob missing = good;
    missing.strings.erase(name);
    EXPECT_FALSE(DecodeCircuitResult(missing, &why)) << name;
    EXPECT_NE(why.find(name), std::string::npos) << why;
  }
  Blob missing_max = good;
  missing_max.scalars.erase("stage_max_v:out");
  EXPECT_FALSE(DecodeCircuitResult(missing_max, &why));
  Blob unknown = good;
  unknown.scalars["reading_vv"] = 1.0;  // a typo'd field
  EXPECT_FALSE(DecodeCircuitResult(unknown, &why));
  EXPECT_NE(why.find("reading_vv"), std::string::npos) << why;
  Blob unknown_text = good;
  unknown_text.strings["note"] = "x";
  EXPECT_FALSE(DecodeCircuitResult(unknown_text, &why));
}

}  // namespace
}  // namespace seedsim::pipeline
