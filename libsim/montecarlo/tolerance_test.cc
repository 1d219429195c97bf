#include "montecarlo/tolerance.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "testing/private_temp.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace seedsim::montecarlo {

namespace {
using seedsim::testutil::PrivateTemp;

std::string Write(const std::string& name, const std::string& text) {
  const auto p = PrivateTemp() / ("seedsim-tol-" + name + ".toml");  // the name the messages are checked for
  std::ofstream(p) << text;
  return p.string();
}
const char* kBase = R"(
[montecarlo]
seed_types = [1]
freqs_hz = [11]
amps_mm = [4]
kappas = [1.0]
factory_kappas = [0.2, 1.8]
[montecarlo.lots.r1pct]
dist = "uniform"
tol = 0.005
[montecarlo.groups.sens]
rho = 0.9
[[tolerance]]
target = "r.xchain.xdiff.r1"
nominal = 100e3
tol = 0.01
lot = "r1pct"
[[tolerance]]
target = "v.xchain.xdiff.xu1.vos"
kind = "absolute"
nominal = 0
dist = "truncnormal"
tol = 4.5e-3
sigma = 1.5e-3
[[tolerance]]
target = "sensors.mismatch.sensitivity_rel"
kind = "absolute"
dist = "normal"
sigma = 0.004
[[tolerance]]
target = "sensors.sensitivity_v_per_n"
tol = 0.01
group = "sens"
[[tolerance]]
target = "sensors.tray_mass_kg"
tol = 0.01
group = "sens"
)";
}  // namespace

TEST(Tolerance, LoadsAndDrawsWithinLimits) {
  const MonteCarloPlan p = LoadMonteCarloPlan(Write("ok", kBase));
  ASSERT_EQ(p.tolerances.size(), 5u);
  EXPECT_EQ(p.points.size(), 3u);  // 1 validation + 2 references
  EXPECT_DOUBLE_EQ(p.tolerances[3].nominal, p.base.sensor.sensitivity_v_per_n);
  const int n = 400;
  double corr_num = 0, s1 = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const auto v = DrawSample(p, 11, std::uint64_t(i), n);
    EXPECT_LE(std::fabs(v[0] / 100e3 - 1), 0.015 + 1e-12);           // instance 1 % + lot 0.5 %
    EXPECT_LE(std::fabs(v[1]), 4.5e-3);                             // truncated at the datasheet max
    const double a = v[3] / p.tolerances[3].nominal - 1, b = v[4] / p.tolerances[4].nominal - 1;
    EXPECT_LE(std::fabs(a), 0.01);
    corr_num += a * b;
    s1 += a * a;
    s2 += b * b;
  }
  EXPECT_GT(corr_num / std::sqrt(s1 * s2), 0.7);  // correlation group rho = 0.9
  // Same triple, same draw: sample 17 alone.
  EXPECT_EQ(DrawSample(p, 11, 17, n), DrawSample(p, 11, 17, n));
  EXPECT_NE(DrawSample(p, 11, 17, n), DrawSample(p, 12, 17, n));
}

TEST(Tolerance, StandardUncertainties) {
  Deviation u{Dist::kUniform, 0.03, 0.01};
  EXPECT_NEAR(u.StandardUncertainty(), 0.03 / std::sqrt(3.0), 1e-15);
  Deviation t{Dist::kTruncNormal, 3.0, 1.0};
  EXPECT_NEAR(t.StandardUncertainty(), 0.98658, 1e-4);  // sd of N(0,1) truncated at +-3
  EXPECT_DOUBLE_EQ(t.FromUniform(0.5), 0.0);
  EXPECT_NEAR(Deviation({Dist::kNormal, 0, 2.0}).FromUniform(0.975), 2 * 1.959963984540054, 1e-9);
}

TEST(Tolerance, BadEntriesNameFileLineAndKey) {
  auto fails = [](const std::string& text, const std::string& what) {
    try {
      LoadMonteCarloPlan(Write("bad", text));
    } catch (const scene::SceneError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("seedsim-tol-bad.toml:"), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no error for " << what;
  };
  fails(std::string(kBase) + "[[tolerance]]\ntarget = \"r.xchain.xlpf.r1\"\ntol = 0.01\n", "needs a nominal");
  fails(std::string(kBase) + "[[tolerance]]\ntarget = \"r.x; quit\"\nnominal = 1\ntol = 0.01\n", "tolerance.target");
  fails(std::string(kBase) + "[[tolerance]]\ntarget = \"sensors.bogus\"\ntol = 0.01\n", "unknown target");
  fails(std::string(kBase) + "[[tolerance]]\ntarget = \"c.xchain.xrc.c1\"\nnominal = 2.2e-6\ntol = 0.1\ndist = \"gauss\"\n", "tolerance.dist");
  fails(std::string(kBase) + "[[tolerance]]\ntarget = \"c.xchain.xrc.c1\"\nnominal = 2.2e-6\ntol = 0.1\nlot = \"nope\"\n", "tolerance.lot");
  fails(std::string(kBase) + "[montecarlo.extra]\n", "montecarlo.extra");
}

}  // namespace seedsim::montecarlo

namespace seedsim::montecarlo {

TEST(Tolerance, TheDefaultSceneLoads) {
  const MonteCarloPlan p = LoadMonteCarloPlan(std::string(SEEDSIM_SOURCE_DIR) + "/scenes/montecarlo.toml");
  EXPECT_EQ(p.points.size(), 2u * 3u * (3u + 3u));  // seed types x settings x (validation + reference loads)
  EXPECT_GE(p.tolerances.size(), 30u);
  int vos = 0;
  for (const auto& t : p.tolerances) vos += t.target.find(".vos") != std::string::npos;
  EXPECT_EQ(vos, 5);  // every op-amp instance
  // The supply is toleranced (1 %, relative, on the bench's Vdd).
  const auto vdd = std::find_if(p.tolerances.begin(), p.tolerances.end(), [](const Tolerance& t) { return t.target == "vdd"; });
  ASSERT_NE(vdd, p.tolerances.end());
  EXPECT_EQ(vdd->nominal, 5.0);
  EXPECT_TRUE(vdd->relative);
  EXPECT_EQ(vdd->instance.tol, 0.01);
  EXPECT_TRUE(p.HasMode("nominal") && p.HasMode("factory"));
}

}  // namespace seedsim::montecarlo

namespace seedsim::montecarlo {

// Non-physical draws are named (target, value, why); physical ones pass.
TEST(Tolerance, NonPhysicalDrawsAreNamed) {
  const MonteCarloPlan plan = LoadMonteCarloPlan(std::string(SEEDSIM_SOURCE_DIR) + "/libsim/montecarlo/testdata/small.toml");
  std::vector<double> v;
  for (const auto& t : plan.tolerances) v.push_back(t.nominal);
  EXPECT_EQ(NonPhysicalDraw(plan, v), "");
  v[0] = -7.8e29;  // r.xchain.xdiff.r1
  EXPECT_EQ(NonPhysicalDraw(plan, v), "non-physical draw: r.xchain.xdiff.r1 = -7.8e+29 (a resistance must be > 0 ohm)");
  v[0] = 0.0;
  EXPECT_NE(NonPhysicalDraw(plan, v).find("r.xchain.xdiff.r1 = 0 "), std::string::npos);
  for (const auto& t : plan.tolerances) v[&t - &plan.tolerances[0]] = t.nominal;
  v[2] = -4e-3;  // an op-amp offset (V) may be negative
  EXPECT_EQ(NonPhysicalDraw(plan, v), "");
  v[4] = -1e-9;  // diode.is
  EXPECT_NE(NonPhysicalDraw(plan, v).find("diode.is = -1e-09 (must be > 0)"), std::string::npos);
}

}  // namespace seedsim::montecarlo
