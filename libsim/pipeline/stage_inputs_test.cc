// The stage inputs structs and the keys derived from them: every member is
// serialised, every scene key is read by a stage or said not to affect a
// result, and the check fails for a key that is neither.
#include "pipeline/stage_inputs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "pipeline/stage_results.h"

namespace seedsim::pipeline {
namespace {

// Members of an aggregate, counted by the longest brace initialiser it
// accepts (each initialiser converts to any member type; unevaluated only).
struct AnyMember {
  template <class T>
  operator T() const;
};
template <class T, class... A>
constexpr std::size_t MemberCount() {
  if constexpr (requires { T{A{}..., AnyMember{}}; })
    return MemberCount<T, A..., AnyMember>();
  else
    return sizeof...(A);
}

// Members a Fields() list names at its own level (a nested struct counts once).
struct CountVisitor {
  std::size_t n = 0;
  template <class T>
  void Field(const std::string&, const T&) {
    ++n;
  }
  template <class T>
  void Nested(const T&) {
    ++n;
  }
};
template <class T>
std::size_t FieldsCount() {
  CountVisitor v;
  const T t;
  VisitFields(v, t);
  return v.n;
}

// A struct with a member its Fields() forgot.
struct OneMore {
  double listed = 0.0;
  double forgotten = 0.0;
  template <class V>
  void Fields(V& v) const {
    v.Field("listed", listed);
  }
};

TEST(StageInputs, EveryMemberIsInItsFieldsList) {
  EXPECT_EQ(FieldsCount<ForceSettings>(), MemberCount<ForceSettings>());
  EXPECT_EQ(FieldsCount<ForceInputs>(), MemberCount<ForceInputs>());
  EXPECT_EQ(FieldsCount<sensors::SensorParams>(), MemberCount<sensors::SensorParams>());
  EXPECT_EQ(FieldsCount<SensorInputs>(), MemberCount<SensorInputs>());
  EXPECT_EQ(FieldsCount<ChainSettings>(), MemberCount<ChainSettings>());
  EXPECT_EQ(FieldsCount<CircuitInputs>(), MemberCount<CircuitInputs>());
  // The counter itself counts: a struct with one member more than its list.
  EXPECT_EQ(MemberCount<OneMore>(), 2u);
  EXPECT_NE(FieldsCount<OneMore>(), MemberCount<OneMore>());
}

TEST(StageInputs, CircuitResultSchemaStoresEveryMember) {
  EXPECT_EQ(CircuitResultSchemaMembers(), MemberCount<CircuitResult>());
  EXPECT_EQ(CircuitSpectraSchemaMembers(), MemberCount<CircuitSpectra>());
}

std::vector<std::string> AllSceneKeys() {
  std::vector<std::string> keys;
  for (const auto& [key, doc] : scene::SceneKeys()) keys.push_back(key);
  return keys;
}

TEST(StageInputs, EverySceneKeyIsAStageInputOrMarkedAsNotAffectingResults) {
  const std::vector<std::string> uncovered = UncoveredSceneKeys(AllSceneKeys());
  std::string list;
  for (const auto& k : uncovered) list += " " + k;
  EXPECT_TRUE(uncovered.empty()) << "scene keys in no stage's inputs and not marked as not affecting results:" << list
                                 << " (add each to the inputs struct of the stage that reads it, "
                                    "libsim/pipeline/stage_inputs.h)";
}

TEST(StageInputs, AKeyInNoStageInputsIsReported) {
  // What a scene key added to libsim/scene but not to a stage's inputs looks like.
  std::vector<std::string> keys = AllSceneKeys();
  keys.push_back("circuit.invented_key");
  EXPECT_EQ(UncoveredSceneKeys(keys), std::vector<std::string>{"circuit.invented_key"});
}

TEST(StageInputs, TheMarkedKeysAreSceneKeysAndNotAlsoInputs) {
  const std::vector<std::string> inputs = StageInputNames();
  const std::set<std::string> input_set(inputs.begin(), inputs.end());
  for (const auto& [key, why] : KeysNotAffectingResults()) {
    EXPECT_TRUE(scene::SceneKeys().count(key)) << key << " is not a scene key";
    EXPECT_FALSE(input_set.count(key)) << key << " is marked as not affecting results but a stage reads it";
    EXPECT_FALSE(why.empty()) << key;
  }
  for (const auto& [key, through] : KeysActingThrough()) {
    EXPECT_TRUE(scene::SceneKeys().count(key)) << key << " is not a scene key";
    EXPECT_FALSE(input_set.count(key)) << key;
    // It names the stage inputs it acts through.
    int named = 0;
    for (const auto& in : inputs) named += through.find(in) != std::string::npos;
    EXPECT_GT(named, 0) << key << ": " << through;
  }
}

TEST(StageInputs, CircuitKeyChangesWithEveryKindOfField) {
  const scene::Scene base;
  const CircuitInputs a = CircuitInputsOf(base, "force-key", "files", false);
  EXPECT_EQ(a.KeyText(), CircuitInputsOf(base, "force-key", "files", false).KeyText());
  std::vector<CircuitInputs> changed(9, a);
  changed[0].force_key = "other";
  changed[1].sensors.sensor.delay_s = 1e-3;  // no scene key, but an input: keyed by construction
  changed[2].chain.reltol *= 2;
  changed[3].params["r.xchain.xdiff.r1"] = 10e3;
  changed[4].node_waveforms.push_back("v(out)");
  changed[5].want_spectra = true;
  changed[6].sensors.noise_seed = (std::uint64_t(1) << 60) + 1;  // beyond a double's 53 bits
  changed[7].sensors.direction_z = 0.5;
  changed[8].warm_start = false;
  std::set<std::string> texts = {a.KeyText()};
  for (const auto& c : changed) texts.insert(c.KeyText());
  EXPECT_EQ(texts.size(), changed.size() + 1);
  CircuitInputs seed_a = a, seed_b = a;
  seed_a.sensors.noise_seed = std::uint64_t(1) << 60;
  seed_b.sensors.noise_seed = (std::uint64_t(1) << 60) + 1;
  EXPECT_NE(seed_a.KeyText(), seed_b.KeyText());
}

TEST(StageInputs, SplitAndAutoSettingsAreKeyedOnlyWhereTheyActs) {
  scene::Scene s;
  s.reading_method = "shooting";
  const std::string shooting = CircuitInputsOf(s, "k", "f", false).KeyText();
  s.split_fine_step_s *= 2;
  s.scatter_budget_rel *= 2;
  EXPECT_EQ(CircuitInputsOf(s, "k", "f", false).KeyText(), shooting);
  EXPECT_NE(CircuitInputsOf(s, "k", "f", true).KeyText(), shooting);
  s.reading_method = "split";
  const std::string split = CircuitInputsOf(s, "k", "f", false).KeyText();
  s.split_fine_step_s *= 2;
  EXPECT_NE(CircuitInputsOf(s, "k", "f", false).KeyText(), split);
}

TEST(StageInputs, ForceRequestBuilderConvertsToSiAndKeepsTheModelDefaults) {
  ForceSettings f;
  f.amp_mm = 3.5;
  f.patch_mm = 40;
  f.direction = {0.6, 0.0, 0.8};
  f.dt_fraction = 0.1;
  const dem::ForceRequest r = BuildForceRequest(f);
  EXPECT_DOUBLE_EQ(r.amp_m, 3.5e-3);
  EXPECT_DOUBLE_EQ(r.patch_m, 0.04);
  EXPECT_EQ(r.direction[0], 0.6);
  EXPECT_EQ(r.direction[2], 0.8);
  EXPECT_EQ(r.dt_fraction, 0.1);
  const dem::ForceRequest d;
  EXPECT_EQ(r.width_scatter, d.width_scatter);
  EXPECT_EQ(r.stored_momentum, d.stored_momentum);
  EXPECT_EQ(r.momentum_transfer, d.momentum_transfer);
  // The pipeline's records: the expected force, or with the bed's fluctuation.
  ForceInputs in{f, "reduced", "id", false};
  EXPECT_FALSE(in.Request().width_scatter);
  EXPECT_TRUE(in.Request().momentum_transfer);
  in.fluctuating = true;
  EXPECT_TRUE(in.Request().width_scatter && in.Request().stored_momentum && in.Request().window_in_flight);
  EXPECT_NE(ForceInputs({f, "reduced", "id", false}).Key(), in.Key());
}

}  // namespace
}  // namespace seedsim::pipeline
