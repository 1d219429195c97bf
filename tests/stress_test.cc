// Stress tests (ctest label `stress`): extreme but legal scenes end in a
// result checked against a physical expectation; illegal ones in a clear
// error naming the key. Real reduced force model, sensors and libngspice.
//
// Physical expectations used:
//  - the reading rises with κ at every corner of the scene ranges
//    (f 5..20 Hz, A 0.5..10 mm, κ 0.01..3 g/cm²), and the empty tray reads the
//    bias stage's 3.0 V reference (within 1 mV), all below the 5 V supply;
//  - an op-amp driven past its rails clips within the macro-model's headroom
//    (10 mV unloaded, 25 mV at 10 kOhm): the diff-amp output never leaves
//    [0, 5] V and reaches the upper rail to within 25 mV;
//  - sensor source resistance in series with r1/r3: the seed signal scales as
//    r2/(r1 + Rs): Rs = 1 kOhm -> 1 mOhm multiplies it by 2/1.98 = 1.0101;
//  - the reading is the mean of the RC output, independent of its time
//    constant: a 90x stiffer RC (20 s) reads the same, warm start or not (the
//    shooting reading computes the RC's periodic state from its input); the
//    fixed-point method from a cold start cannot settle in 60 cycles and says
//    so (settled = false);
//  - a circuit that cannot have an operating point (two supplies in parallel)
//    goes through the convergence recovery ladder and ends in a convergence
//    error naming each rung tried.
#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "dem/force_model.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"
#include "spice/engine.h"

namespace seedsim {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path d = seedsim::testutil::PrivateTemp() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

pipeline::RunResult RunScene(const std::string& name, const std::string& toml) {
  const fs::path dir = TempDir(name);
  const scene::Scene s = scene::ParseScene(toml, (dir / (name + ".toml")).string());
  pipeline::Pipeline::Options o;
  o.out_dir = (dir / "out").string();
  o.cache_dir = "";  // fresh: every stage computed
  return pipeline::Pipeline(o).Run(s);
}

std::vector<double> Column(const fs::path& csv, const std::string& column) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  const std::size_t col = std::size_t(std::find(header.begin(), header.end(), column) - header.begin());
  EXPECT_LT(col, header.size()) << column << " not in " << csv;
  std::vector<double> out;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string cell;
    for (std::size_t i = 0; i <= col && std::getline(ls, cell, ','); ++i) {
    }
    out.push_back(std::stod(cell));
  }
  return out;
}

std::string circuit_data_dir() {
  const char* d = std::getenv("SEEDSIM_DATA_DIR");
  return d && *d ? d : ".";
}

struct Corner {
  double f_hz, amp_mm;
};

TEST(StressLegal, ReadingRisesWithKappaAtEveryCornerOfTheRanges) {
  for (const Corner c : {Corner{11, 4}, Corner{5, 10}, Corner{5, 0.5}, Corner{20, 0.5}, Corner{20, 10}}) {
    std::ostringstream t;
    t << "[vibration]\nfreq_hz = " << c.f_hz << "\namp_mm = " << c.amp_mm << "\n[bed]\nsma_g_cm2 = [0, 0.01, 3]\n";
    const pipeline::RunResult r = RunScene("corner", t.str());
    ASSERT_EQ(r.points.size(), 3u);
    const double empty = r.points[0].reading_v, low = r.points[1].reading_v, high = r.points[2].reading_v;
    SCOPED_TRACE("f " + std::to_string(c.f_hz) + " Hz, A " + std::to_string(c.amp_mm) + " mm");
    for (const auto& p : r.points) {
      EXPECT_TRUE(std::isfinite(p.reading_v));
      EXPECT_TRUE(p.settled);
      EXPECT_LT(p.reading_v, 5.0);
    }
    std::printf("stress: corner f %g Hz A %g mm: reading(0, 0.01, 3 g/cm2) = %.6f, %.6f, %.6f V\n", c.f_hz, c.amp_mm,
                empty, low, high);
    EXPECT_NEAR(empty, 3.0, 1e-3);
    // κ = 0.01 g/cm² is 1 g on the sensor: at the gentlest corner (5 Hz, 0.5 mm,
    // 0.05 g peak) its signal is ~50 uV before the envelope detector, below
    // the simulator's block-to-block noise, so only "not below" is required.
    EXPECT_GE(low, empty - 2e-5);
    EXPECT_GT(high, low + 0.01);
  }
}

TEST(StressLegal, SaturatingGainClipsAtTheRail) {
  // Diff-amp gain 1000 instead of 2: the seed impulses drive it into the rail.
  const pipeline::RunResult r = RunScene("saturate",
                                    "[scene]\nname = \"sat\"\n[bed]\nsma_g_cm2 = 3\n[circuit.params]\n"
                                    "\"r.xchain.xdiff.r2\" = 100e6\n[outputs]\nnode_waveforms = [\"v(out_diff)\"]\n");
  ASSERT_EQ(r.points.size(), 1u);
  ASSERT_EQ(r.points[0].files.size(), 1u);
  const std::vector<double> v = Column(r.points[0].files[0], "v(out_diff)_v");
  ASSERT_FALSE(v.empty());
  const double hi = *std::max_element(v.begin(), v.end()), lo = *std::min_element(v.begin(), v.end());
  std::printf("stress: diff-amp gain 1000: out_diff in [%.4f, %.4f] V, reading %.6f V\n", lo, hi, r.points[0].reading_v);
  EXPECT_LE(hi, 5.0);
  EXPECT_GE(lo, 0.0);
  EXPECT_GT(hi, 5.0 - 0.025);  // clipped at the upper rail within the model's headroom
  EXPECT_TRUE(std::isfinite(r.points[0].reading_v));
  EXPECT_LT(r.points[0].reading_v, 5.0);
}

TEST(StressLegal, TinySourceResistanceScalesTheSeedSignalByTheGainRatio) {
  const pipeline::RunResult nominal = RunScene("rs_nominal", "[bed]\nsma_g_cm2 = [0, 1]\n");
  const pipeline::RunResult tiny =
      RunScene("rs_tiny", "[bed]\nsma_g_cm2 = [0, 1]\n[circuit.params]\nrsens1 = 1e-3\nrsens2 = 1e-3\n");
  const double s_nominal = nominal.points[1].reading_v - nominal.points[0].reading_v;
  const double s_tiny = tiny.points[1].reading_v - tiny.points[0].reading_v;
  std::printf("stress: Rs 1 mOhm: seed signal ratio %.5f (expected %.5f)\n", s_tiny / s_nominal, 2.0 / 1.98);
  EXPECT_NEAR(s_tiny / s_nominal, 2.0 / 1.98, 0.002);
}

TEST(StressLegal, StiffOutputTimeConstant) {
  const pipeline::RunResult nominal = RunScene("stiff_nominal", "[bed]\nsma_g_cm2 = 1\n");
  // c = 200 uF: tau = 100 kOhm x 200 uF = 20 s (nominal 0.22 s).
  const pipeline::RunResult warm = RunScene("stiff_warm", "[bed]\nsma_g_cm2 = 1\n[circuit.params]\n\"c.xchain.xrc.c1\" = 200e-6\n");
  EXPECT_TRUE(warm.points[0].settled);
  EXPECT_NEAR(warm.points[0].reading_v, nominal.points[0].reading_v, 1e-4);  // settle_tol_v
  const pipeline::RunResult cold = RunScene("stiff_cold",
                                       "[bed]\nsma_g_cm2 = 1\n[circuit]\nwarm_start = false\n[circuit.params]\n"
                                       "\"c.xchain.xrc.c1\" = 200e-6\n");
  EXPECT_TRUE(cold.points[0].settled);
  EXPECT_NEAR(cold.points[0].reading_v, nominal.points[0].reading_v, 1e-4);
  const pipeline::RunResult cold_fp = RunScene("stiff_cold_fixed_point",
                                          "[bed]\nsma_g_cm2 = 1\n[circuit]\nwarm_start = false\n"
                                          "reading_method = \"fixed_point\"\n[circuit.params]\n"
                                          "\"c.xchain.xrc.c1\" = 200e-6\n");
  std::printf("stress: RC tau 20 s: nominal %.6f V, warm %.6f V (settled %d), cold %.6f V (settled %d), "
              "cold fixed point %.6f V (settled %d, %d cycles)\n",
              nominal.points[0].reading_v, warm.points[0].reading_v, int(warm.points[0].settled),
              cold.points[0].reading_v, int(cold.points[0].settled), cold_fp.points[0].reading_v,
              int(cold_fp.points[0].settled), cold_fp.points[0].cycles_simulated);
  EXPECT_FALSE(cold_fp.points[0].settled);          // said, not hidden
  EXPECT_EQ(cold_fp.points[0].cycles_simulated, 60);  // settle_max_cycles
  EXPECT_LT(cold_fp.points[0].reading_v, nominal.points[0].reading_v);  // still charging towards it
}

// A circuit that cannot converge (a 4 V source across the 5 V supply) goes
// through the recovery ladder and ends in a convergence error naming every
// rung tried, not a hang or an internal error. Each retry is announced through
// Options::on_warning (library code does not write to standard error).
TEST(StressConvergence, LadderEndsInAClearErrorNamingWhatWasTried) {
  const fs::path dir = TempDir("ladder");
  const std::string data = circuit_data_dir();
  {
    std::ifstream in(data + "/netlists/chain_bench.cir");
    std::ofstream out(dir / "singular.cir");
    for (std::string line; std::getline(in, line);) {
      if (line == ".end") continue;
      if (line == ".include chain.cir") line = ".include " + data + "/netlists/chain.cir";
      out << line << "\n";
    }
    out << "Vloop vdd 0 dc 4\n.end\n";
  }
  const scene::Scene s = scene::ParseScene("[circuit]\nbench_netlist = \"singular.cir\"\n", (dir / "s.toml").string());
  pipeline::Pipeline::Options o;
  o.out_dir = (dir / "out").string();
  o.cache_dir = "";
  std::vector<std::string> warnings;
  o.on_warning = [&](const std::string& m) { warnings.push_back(m); };
  try {
    pipeline::Pipeline(o).Run(s);
    ADD_FAILURE() << "a singular circuit gave a reading";
  } catch (const spice::SpiceError& e) {
    EXPECT_EQ(e.kind(), spice::ErrorKind::kConvergence);
    const std::string m = e.what();
    std::printf("stress: singular supply: %s\n", m.substr(0, m.find('\n')).c_str());
    EXPECT_NE(m.find("recovery ladder"), std::string::npos) << m;
    EXPECT_NE(m.find("gmin/source stepping"), std::string::npos) << m;
    char tmax[64];  // the last rung: a tenth of the scene's tmax
    std::snprintf(tmax, sizeof tmax, "tmax %g s", s.tmax_s / 10);
    EXPECT_NE(m.find(tmax), std::string::npos) << m;
  }
  ASSERT_EQ(warnings.size(), 2u) << "one warning per retry rung";
  for (const std::string& w : warnings) EXPECT_NE(w.find("ngspice did not converge"), std::string::npos) << w;
  EXPECT_NE(warnings.back().find("tmax"), std::string::npos) << warnings.back();
}

// --- illegal inputs ----------------------------------------------------------

// "table.key" -> TOML text setting it to `value`.
std::string Assign(const std::string& dotted, const std::string& value) {
  const std::size_t dot = dotted.rfind('.');
  return "[" + dotted.substr(0, dot) + "]\n" + dotted.substr(dot + 1) + " = " + value + "\n";
}

TEST(StressIllegal, NanAndInfinityAnywhereAreRefusedNamingTheKey) {
  int checked = 0;
  for (const auto& [key, doc] : scene::SceneKeys()) {
    for (const std::string v : {"nan", "inf", "-inf", "[nan, 1, 1]", "[1, inf, 1]"}) {
      const std::string text = key == "circuit.params" ? "[circuit.params]\nrsens1 = " + v + "\n" : Assign(key, v);
      try {
        scene::ParseScene(text, "stress.toml");
        ADD_FAILURE() << key << " = " << v << " accepted";
      } catch (const scene::SceneError& e) {
        EXPECT_EQ(e.key().rfind(key, 0), 0u) << key << " = " << v << ": " << e.what();
        EXPECT_EQ(e.line(), 2) << e.what();
        ++checked;
      }
    }
  }
  std::printf("stress: %d non-finite assignments refused, each naming its key and line\n", checked);
  EXPECT_GT(checked, 200);
}

TEST(StressIllegal, NegativeMassesAreRefused) {
  for (const auto& [key, v] : std::vector<std::pair<std::string, std::string>>{
           {"sensors.tray_mass_kg", "-0.1"}, {"bed.sma_g_cm2", "-0.5"}, {"bed.sma_g_cm2", "[1, -1]"},
           {"sensors.mismatch.mass_rel", "-0.9"}}) {
    try {
      scene::ParseScene(Assign(key, v), "stress.toml");
      ADD_FAILURE() << key << " = " << v << " accepted";
    } catch (const scene::SceneError& e) {
      EXPECT_EQ(e.key(), key);
      EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
    }
  }
}

TEST(StressIllegal, DemStepAboveTheStableLimitIsRefused) {
  dem::ForceRequest r;
  r.sma_g_cm2 = 0.5;
  r.duration_s = 0.1;
  r.dt_fraction = 1.5;  // of the Rayleigh time: above the stable limit
  try {
    dem::RunFullDem(r);
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stable limit"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace seedsim
