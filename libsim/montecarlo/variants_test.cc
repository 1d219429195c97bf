// Design variants: [[variant]] entries in a Monte Carlo scene, each
// variant's plan, and the side-by-side comparison of their summaries.
#include "montecarlo/variants.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "montecarlo/runner.h"
#include "montecarlo/tolerance.h"
#include "testing/private_temp.h"

namespace seedsim::montecarlo {
namespace {

using seedsim::testutil::PrivateTemp;

std::string Write(const std::string& name, const std::string& text) {
  const auto p = PrivateTemp() / ("seedsim-var-" + name + ".toml");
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
[[tolerance]]
target = "r.xchain.xbias.rb2"
nominal = 15e3
tol = 0.007
[[tolerance]]
target = "r.xchain.xbias.xref.rset"
nominal = 3e3
tol = 0.001
[[tolerance]]
target = "vdd"
nominal = 5
tol = 0.01
[[tolerance]]
target = "sensors.sensitivity_v_per_n"
tol = 0.01
)";

const char* kVariants = R"(
[[variant]]
name = "divider"
bench = "netlists/chain_bench.cir"
[[variant]]
name = "shunt-ref"
bench = "netlists/chain_bench_ref.cir"
)";

TEST(Variants, EntriesAreReadInOrder) {
  const MonteCarloPlan p = LoadMonteCarloPlan(Write("ok", std::string(kBase) + kVariants));
  ASSERT_EQ(p.variants.size(), 2u);
  EXPECT_EQ(p.variants[0].name, "divider");
  EXPECT_EQ(p.variants[1].name, "shunt-ref");
  EXPECT_EQ(p.variants[1].bench_netlist, "netlists/chain_bench_ref.cir");
  EXPECT_EQ(p.variants[1].tables_dir, p.tables_dir);  // the scene's tables by default
  EXPECT_EQ(p.variants[1].line, 27);
  EXPECT_TRUE(LoadMonteCarloPlan(Write("none", kBase)).variants.empty());
}

TEST(Variants, BadEntriesNameFileLineAndKey) {
  auto fails = [](const std::string& text, const std::string& key, const std::string& what, bool before = false) {
    try {
      LoadMonteCarloPlan(Write("bad", before ? text + kBase : std::string(kBase) + text));
    } catch (const scene::SceneError& e) {
      EXPECT_EQ(e.key(), key) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("seedsim-var-bad.toml:"), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no error for " << what;
  };
  fails("[[variant]]\nname = \"one\"\nbench = \"netlists/chain_bench.cir\"\n", "variant", "two or more");
  fails(std::string(kVariants) + "[[variant]]\nname = \"divider\"\nbench = \"netlists/chain_bench.cir\"\n",
        "variant.name", "duplicate variant 'divider'");
  fails("[[variant]]\nname = \"../up\"\nbench = \"a.cir\"\n[[variant]]\nname = \"b\"\nbench = \"b.cir\"\n",
        "variant.name", "letters, digits");
  fails("[[variant]]\nname = \"a\"\n[[variant]]\nname = \"b\"\nbench = \"b.cir\"\n", "variant.bench", "needs a bench");
  fails("[[variant]]\nname = \"a\"\nbench = \"a.cir\"\ncolour = 1\n[[variant]]\nname = \"b\"\nbench = \"b.cir\"\n",
        "variant.colour", "unknown key");
  fails("[[variant]]\nname = \"a\"\nbench = \"a.cir\"\ntables = \"nowhere\"\n[[variant]]\nname = \"b\"\nbench = \"b.cir\"\n",
        "variant.tables", "no calibration.csv");
  fails("variant = 3\n", "variant", "expected [[variant]]", true);  // a top-level key, before the tables
}

TEST(Variants, EachVariantKeepsTheTolerancesItsBenchHas) {
  const MonteCarloPlan p = LoadMonteCarloPlan(Write("ok", std::string(kBase) + kVariants));
  std::vector<std::string> skipped;
  // The divider bench has rb2 and no reference; the reference bench the other way round.
  const MonteCarloPlan a = VariantPlan(p, p.variants[0], {"r.xchain.xbias.rb2", "vdd"}, &skipped);
  EXPECT_EQ(a.base.bench_netlist, "netlists/chain_bench.cir");
  EXPECT_TRUE(a.variants.empty());
  ASSERT_EQ(a.tolerances.size(), 3u);
  EXPECT_EQ(a.tolerances[0].target, "r.xchain.xbias.rb2");
  EXPECT_EQ(a.tolerances[2].target, "sensors.sensitivity_v_per_n");  // special targets always stay
  EXPECT_EQ(skipped, (std::vector<std::string>{"r.xchain.xbias.xref.rset"}));
  skipped.clear();
  const MonteCarloPlan b = VariantPlan(p, p.variants[1], {"r.xchain.xbias.xref.rset", "vdd"}, &skipped);
  EXPECT_EQ(b.base.bench_netlist, "netlists/chain_bench_ref.cir");
  EXPECT_EQ(skipped, (std::vector<std::string>{"r.xchain.xbias.rb2"}));
  EXPECT_EQ(b.points.size(), p.points.size());
}

TEST(Variants, ComparisonPutsYieldAndDominantInputsSideBySide) {
  auto summary = [](double y_nom, double y_fac, const char* top) {
    nlohmann::json s = {{"samples", 40}, {"failed", 0}, {"spec_pct", 3.5}};
    s["modes"]["nominal"] = {{"yield_pct", y_nom}, {"yield_ci95_pct", {y_nom - 5, y_nom + 5}}, {"evaluated", 40},
                             {"error_p50_pct", 3.0}, {"error_p95_pct", 6.0}, {"error_max_pct", 7.5},
                             {"contributions", {{{"input", "x.small"}, {"share_of_variance", 0.1}},
                                                {{"input", top}, {"share_of_variance", 0.6}},
                                                {{"input", "x.mid"}, {"share_of_variance", 0.2}},
                                                {{"input", "x.tiny"}, {"share_of_variance", 0.01}}}}};
    s["modes"]["factory"] = {{"yield_pct", y_fac}, {"evaluated", 40}};
    return s;
  };
  const std::vector<VariantResult> r = {
      {"divider", "netlists/chain_bench.cir", "calibration", {"r.xchain.xbias.xref.rset"}, summary(22.5, 100, "vdd")},
      {"shunt-ref", "netlists/chain_bench_ref.cir", "calibration", {"r.xchain.xbias.rb2"}, summary(60, 100, "sensors.sensitivity_v_per_n")}};
  const auto dir = PrivateTemp() / "variants";
  const nlohmann::json j = WriteVariantComparison(r, dir.string());
  ASSERT_EQ(j["variants"].size(), 2u);
  EXPECT_EQ(j["modes"], (nlohmann::json{"factory", "nominal"}));  // as the summaries list them
  EXPECT_EQ(j["variants"][0]["modes"]["nominal"]["yield_pct"], 22.5);
  EXPECT_EQ(j["variants"][1]["modes"]["nominal"]["yield_pct"], 60.0);
  const auto& dom = j["variants"][0]["modes"]["nominal"]["dominant"];
  ASSERT_EQ(dom.size(), 3u);  // the top 3, largest first
  EXPECT_EQ(dom[0]["input"], "vdd");
  EXPECT_EQ(dom[1]["input"], "x.mid");
  EXPECT_EQ(dom[2]["input"], "x.small");
  EXPECT_EQ(j["variants"][1]["skipped_tolerances"][0], "r.xchain.xbias.rb2");
  // A run too small for the contribution analysis names no dominant input.
  std::vector<VariantResult> small = r;
  small[0].summary["modes"]["nominal"]["contribution_supported"] = false;
  EXPECT_TRUE(WriteVariantComparison(small, (PrivateTemp() / "small").string())["variants"][0]["modes"]["nominal"]["dominant"].empty());
  // ... unless the run has a GUM budget: then its largest terms.
  small[0].summary["gum"]["nominal"]["budget"] = {{{"input", "r.a"}, {"u_y_pct", 0.5}}, {{"input", "vdd"}, {"u_y_pct", -11.6}},
                                                  {{"input", "r.b"}, {"u_y_pct", 3.5}}, {{"input", "r.c"}, {"u_y_pct", 0.1}}};
  const nlohmann::json g = WriteVariantComparison(small, (PrivateTemp() / "gum").string());
  const auto& gd = g["variants"][0]["modes"]["nominal"]["dominant"];
  ASSERT_EQ(gd.size(), 3u);
  EXPECT_EQ(gd[0]["input"], "vdd");
  EXPECT_EQ(gd[0]["u_y_pct"], 11.6);
  EXPECT_EQ(gd[1]["input"], "r.b");
  EXPECT_EQ(g["variants"][0]["modes"]["nominal"]["dominant_from"], "gum_u_y_pct");
  std::ifstream gin(PrivateTemp() / "gum" / "variants.md");
  std::stringstream gmd;
  gmd << gin.rdbuf();
  EXPECT_NE(gmd.str().find("vdd (GUM u 12 %), r.b (GUM u 3.5 %), r.a (GUM u 0.5 %)"), std::string::npos) << gmd.str();
  std::ifstream in(dir / "variants.md");
  std::stringstream md;
  md << in.rdbuf();
  EXPECT_NE(md.str().find("| divider | `netlists/chain_bench.cir` | nominal | 40 | 22.5 % | [17.5, 27.5] % |"),
            std::string::npos)
      << md.str();
  EXPECT_NE(md.str().find("| shunt-ref | `netlists/chain_bench_ref.cir` | nominal | 40 | 60.0 % |"), std::string::npos);
  EXPECT_NE(md.str().find("vdd (60 %), x.mid (20 %), x.small (10 %)"), std::string::npos) << md.str();
  EXPECT_NE(md.str().find("- shunt-ref: `r.xchain.xbias.rb2`"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir / "variants.json"));
}


// The shipped variants scene: the default scene's tolerances plus the shunt
// reference's, and each bench lacks only the other design's part.
TEST(Variants, ShippedSceneHasTheDefaultTolerancesAndBothBenches) {
  const MonteCarloPlan d = LoadMonteCarloPlan(std::string(SEEDSIM_SOURCE_DIR) + "/scenes/montecarlo.toml");
  const MonteCarloPlan v = LoadMonteCarloPlan(std::string(SEEDSIM_SOURCE_DIR) + "/scenes/montecarlo_variants.toml");
  ASSERT_EQ(v.tolerances.size(), d.tolerances.size() + 1);
  for (std::size_t i = 0; i < d.tolerances.size(); ++i) {
    EXPECT_EQ(v.tolerances[i].target, d.tolerances[i].target);
    EXPECT_EQ(v.tolerances[i].nominal, d.tolerances[i].nominal) << d.tolerances[i].target;
    EXPECT_EQ(v.tolerances[i].instance.tol, d.tolerances[i].instance.tol) << d.tolerances[i].target;
    EXPECT_EQ(v.tolerances[i].instance.sigma, d.tolerances[i].instance.sigma) << d.tolerances[i].target;
    EXPECT_EQ(v.tolerances[i].lot, d.tolerances[i].lot) << d.tolerances[i].target;
    EXPECT_EQ(v.tolerances[i].group, d.tolerances[i].group) << d.tolerances[i].target;
  }
  EXPECT_EQ(v.tolerances.back().target, "r.xchain.xbias.xref.rset");
  ASSERT_EQ(v.variants.size(), 2u);
  std::set<std::string> any;
  std::vector<std::vector<std::string>> skipped(2);
  for (int i = 0; i < 2; ++i) {
    MonteCarloPlan b = v;
    b.base.bench_netlist = v.variants[std::size_t(i)].bench_netlist;
    const std::set<std::string> inst = BenchInstances(b);  // the real bench, loaded by ngspice
    any.insert(inst.begin(), inst.end());
    VariantPlan(v, v.variants[std::size_t(i)], inst, &skipped[std::size_t(i)]);
  }
  EXPECT_NO_THROW(CheckCircuitTargets(v, any));
  EXPECT_EQ(skipped[0], (std::vector<std::string>{"r.xchain.xbias.xref.rset"}));
  EXPECT_EQ(skipped[1], (std::vector<std::string>{"r.xchain.xbias.rb2"}));
}

}  // namespace
}  // namespace seedsim::montecarlo
