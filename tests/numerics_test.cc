// Numerics of a reading against an independent path: the ngspice
// command-line program (`ngspice -b`) on the same bench netlist, with the
// same sensor samples as PWL sources (every sample a breakpoint, so ngspice
// lands on each one), at tight settings. Our path feeds the samples through
// EXTERNAL sources and the engine's step limiter.
//
// Checks: agreement at the default settings; the error falling as the
// tolerances tighten, with no floor above 5 µV; and finite differences of the
// full reading (periodic steady state) under ±0.1 % part steps agreeing.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include "circuit/chain.h"
#include "circuit/data_dir.h"
#include "circuit/reading.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"

namespace seedsim {
namespace {

namespace fs = std::filesystem;

// The calibration scene's reading at 11 Hz / 4 mm / κ 1.0 (seed #1).
scene::Scene BaseScene() {
  scene::Scene s = scene::LoadScene(circuit::DataPath("calibration/default.toml"));
  s.name = "numerics";
  s.seed_type = 1;
  s.freq_hz = 11.0;
  s.amp_mm = 4.0;
  s.sma_g_cm2 = {1.0};
  s.force_seed = 1;
  s.noise_seed = 1;
  return s;
}

fs::path TempDir(const std::string& name) {
  fs::path d = seedsim::testutil::PrivateTemp() / name;
  fs::create_directories(d);
  return d;
}

struct Inputs {
  spice::Waveform s1, s2;
};

const Inputs& ShortInputs() {
  static const Inputs in = [] {
    const fs::path dir = TempDir("inputs");
    pipeline::Pipeline pipe({(dir / "out").string(), (dir / "cache").string(), false});
    pipeline::Pipeline::ChainInputs ci = pipe.ChainInputsFor(BaseScene(), 1.0);
    fs::remove_all(dir);
    return Inputs{ci.sensor1_v, ci.sensor2_v};
  }();
  return in;
}

constexpr double kF = 11.0;
constexpr double kCycles = 2.0;  // a short input: two vibration cycles from the operating point
const char* const kProbes[] = {"v(out_diff)", "v(out_lpf)", "v(out_bias)", "v(out_env)"};

// Means of the probes over the last cycle.
std::vector<double> Means(const std::vector<double>& t, const std::vector<std::vector<double>>& y) {
  std::vector<double> m;
  for (const auto& v : y) m.push_back(spice::TimeAverage(t, v, (kCycles - 1) / kF, kCycles / kF));
  return m;
}

std::vector<double> OurMeans(double step_rel_tol, double reltol, double tmax_s) {
  circuit::Chain::Options o;
  o.external_step_rel_tol = step_rel_tol;
  o.reltol = reltol;
  o.max_step_s = tmax_s;
  circuit::Chain chain(o);
  const auto& in = ShortInputs();
  circuit::Chain::Result r =
      chain.Run(in.s1, in.s2, kCycles / kF, 1.0 / kF, {std::begin(kProbes), std::end(kProbes)});
  const auto& t = r.tran.at("time").real;
  std::vector<std::vector<double>> y;
  for (const char* p : kProbes) y.push_back(r.tran.at(p).real);
  return Means(t, y);
}

// The same run by the ngspice program, PWL inputs, reltol 1e-9, tmax 0.5 µs
// (halving tmax from 1 µs moves no probe's mean by more than about 0.5 µV).
std::vector<double> ReferenceMeans() {
  static const std::vector<double> ref = [] {
    const fs::path dir = TempDir("cli");
    const auto& in = ShortInputs();
    std::ifstream bench(circuit::DataPath("netlists/chain_bench.cir"));
    std::ostringstream net;
    std::string line;
    auto pwl = [&](const std::string& name, const std::string& node, const spice::Waveform& w) {
      std::string s = name + " " + node + " 0 PWL(";
      char buf[64];
      for (std::size_t i = 0; i < w.values.size(); ++i) {
        const double t = w.t0_s + double(i) * w.dt_s;
        if (t > kCycles / kF + 2 * w.dt_s) break;
        std::snprintf(buf, sizeof buf, "%s%.12g %.12g", i % 6 == 0 ? "\n+ " : " ", t, w.values[i]);
        s += buf;
      }
      return s + ")";
    };
    while (std::getline(bench, line)) {
      std::string l = line;
      for (char& c : l) c = char(std::tolower((unsigned char)c));
      if (l.rfind("vsens1 ", 0) == 0) {
        net << pwl("Vsens1", "s1", in.s1) << "\n";
      } else if (l.rfind("vsens2 ", 0) == 0) {
        net << pwl("Vsens2", "s2", in.s2) << "\n";
      } else if (l.rfind(".include ", 0) == 0) {
        net << ".include " << circuit::DataPath("netlists/" + line.substr(9)) << "\n";
      } else if (l.rfind(".end", 0) == 0 && l.size() <= 5) {
        break;
      } else {
        net << line << "\n";
      }
    }
    const fs::path cir = dir / "reference.cir", log = dir / "reference.log", data = dir / "reference.dat";
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  ".options reltol=1e-9\n.control\nset numdgt=12\nset wr_singlescale\n"
                  "tran 1e-5 %.12g 0 0.5e-6\nwrdata %s v(out_diff) v(out_lpf) v(out_bias) v(out_env)\n.endc\n.end\n",
                  kCycles / kF, data.c_str());
    net << "* reference run: PWL inputs, every sample a breakpoint\n" << buf;
    std::ofstream(cir) << net.str();
    const std::string cmd = std::string(SEEDSIM_NGSPICE_PROGRAM) + " -b " + cir.string() + " > " + log.string() + " 2>&1";
    // The program exits 1 after a .control block in batch mode even when the
    // run succeeded; the data file is what counts.
    const int rc = std::system(cmd.c_str());
    std::ifstream df(data);
    std::vector<double> t;
    std::vector<std::vector<double>> y(4);
    double row[5];
    while (df >> row[0] >> row[1] >> row[2] >> row[3] >> row[4]) {
      t.push_back(row[0]);
      for (int k = 0; k < 4; ++k) y[std::size_t(k)].push_back(row[k + 1]);
    }
    std::vector<double> m(4, NAN);
    if (t.size() > 1000 && t.back() >= kCycles / kF * (1 - 1e-9)) {
      m = Means(t, y);
    } else {
      ADD_FAILURE() << "the reference run wrote no complete data (exit " << rc << "): " << cmd;
    }
    if (!std::getenv("SEEDSIM_KEEP_REFERENCE")) fs::remove_all(dir);
    return m;
  }();
  return ref;
}

// One test: the reference run takes most of a minute.
TEST(Numerics, ChainAgreesWithTheNgspiceProgramAndConvergesBelowFiveMicrovolts) {
  const std::vector<double> ref = ReferenceMeans();
  for (double m : ref) ASSERT_TRUE(std::isfinite(m)) << "reference run failed";
  // At the default settings: 20 µV on every probe (the reading follows the
  // envelope).
  const circuit::Chain::Options d;
  const std::vector<double> ours = OurMeans(d.external_step_rel_tol, d.reltol, d.max_step_s);
  for (int k = 0; k < 4; ++k) {
    std::fprintf(stderr, "%-12s reference %.7f ours %.7f (%+.2e V)\n", kProbes[k], ref[std::size_t(k)],
                 ours[std::size_t(k)], ours[std::size_t(k)] - ref[std::size_t(k)]);
    EXPECT_NEAR(ours[std::size_t(k)], ref[std::size_t(k)], 20e-6) << kProbes[k];
  }
  // Tightening: the error falls, with no floor above 5 µV.
  struct Step {
    double step_rel_tol, reltol, tmax_s;
  };
  const Step ladder[] = {{1e-3, 1e-3, 0.5e-3}, {1e-4, 1e-4, 0.5e-3}, {1e-5, 1e-5, 0.2e-3}, {1e-6, 1e-7, 0.1e-3}};
  double previous = 1e9;
  for (const Step& st : ladder) {
    const std::vector<double> m = OurMeans(st.step_rel_tol, st.reltol, st.tmax_s);
    double worst = 0.0;
    std::fprintf(stderr, "step_rel_tol %g reltol %g tmax %g:", st.step_rel_tol, st.reltol, st.tmax_s);
    for (int k = 0; k < 4; ++k) {
      worst = std::max(worst, std::fabs(m[std::size_t(k)] - ref[std::size_t(k)]));
      std::fprintf(stderr, " %+.2e", m[std::size_t(k)] - ref[std::size_t(k)]);
    }
    std::fprintf(stderr, " V; worst %.2e V\n", worst);
    // Falling, until the 1 µV level where the reference's own error (about
    // 0.5 µV) takes over.
    if (previous > 2e-6) {
      EXPECT_LT(worst, previous);
    }
    previous = worst;
  }
  EXPECT_LT(previous, 5e-6);
}

// Finite differences of the reading (periodic steady state, default
// settings) under ±0.1 % steps of a part: the two one-sided differences agree
// within 3 % when the reading is a smooth function of the part.
TEST(Numerics, FiniteDifferencesOfTheReadingAreSymmetric) {
  const fs::path dir = TempDir("fd");
  pipeline::Pipeline pipe({(dir / "out").string(), "", false});
  for (const char* part : {"r.xchain.xbias.rf", "r.xchain.xdiff.r1", "r.xchain.xbias.rin"}) {
    circuit::Chain probe;
    const double nominal = probe.engine().DeviceParameter(part, "resistance");
    double r[3];
    int i = 0;
    for (double k : {1 - 1e-3, 1.0, 1 + 1e-3}) {
      scene::Scene s = BaseScene();
      s.params[part] = nominal * k;
      r[i++] = pipe.Run(s).points.at(0).reading_v;
    }
    const double down = r[1] - r[0], up = r[2] - r[1];
    std::fprintf(stderr, "%s: %.7f %.7f %.7f V, differences %+.3e %+.3e V (%.2f %% apart)\n", part, r[0], r[1], r[2],
                 down, up, 100 * std::fabs(up - down) / std::fabs(0.5 * (up + down)));
    EXPECT_GT(std::fabs(up + down), 1e-5) << part << ": the reading should depend on it";
    EXPECT_LE(std::fabs(up - down), 0.03 * std::fabs(0.5 * (up + down))) << part;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace seedsim
