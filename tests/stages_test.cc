// Tests of the analog chain's netlists (netlists/*.cir, models/*.lib) against
// circuit theory, on the real libngspice through seedsim::spice::Engine.
//
// Every expectation is computed here from the design equations of the stage
// (the values are the subcircuit defaults documented in netlists/README.md)
// and never from recorded simulator output. Tolerances are stated next to
// each check together with what limits them (finite op-amp gain, the op-amp's
// CMRR, transient time-step error); they are far tighter than the effect a
// wrong value or a wiring mistake would have.
#include "spice/engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

namespace seedsim::spice {
namespace {

namespace fs = std::filesystem;
using cd = std::complex<double>;
constexpr double kPi = std::numbers::pi;

// ---------------------------------------------------------------------------
// Constants of the design (defaults of the subcircuits; netlists/README.md).
// ---------------------------------------------------------------------------
constexpr double kVdd = 5.0;
// models/opamp.lib defaults (MCP6001 data sheet typicals).
constexpr double kOpCmrr = 6310.0;  // 76 dB
constexpr double kOpAol = 398e3;    // 112 dB
// models/diode.lib: saturation current = reverse leakage of the hold diode.
constexpr double kDiodeIs = 1.0e-8;
// diffamp.cir
constexpr double kR1 = 100e3, kR2 = 200e3, kR3 = 100e3, kR4 = 200e3, kC2 = 20e-9, kC4 = 20e-9;
// lowpass.cir
constexpr double kLpR1 = 100e3, kLpR2 = 100e3, kLpC1 = 150e-9, kLpC2 = 75e-9;
// bias.cir
constexpr double kCc = 10e-6, kRin = 20e3, kRf = 180e3, kRb1 = 10e3, kRb2 = 15e3;
// envelope.cir
constexpr double kRd = 1e6, kCh = 1e-6, kRz = 220.0;
// rclowpass.cir
constexpr double kRcR = 100e3, kRcC = 2.2e-6;
// chain_bench.cir: sensor output impedance.
constexpr double kRsens = 1e3;

fs::path DataDir() {
  if (const char* env = std::getenv("SEEDSIM_DATA_DIR"); env && *env) return fs::path(env);
  return fs::path(__FILE__).parent_path().parent_path();  // tests/.. = the repository
}

std::string Include(const std::string& rel) { return ".include " + (DataDir() / rel).string(); }

// A test netlist: title, the models, one stage file, then `body`.
std::vector<std::string> StageBench(const std::string& title, const std::string& stage,
                                    const std::vector<std::string>& body) {
  std::vector<std::string> lines = {title, Include("models/opamp.lib"), Include("models/diode.lib"),
                                    Include("netlists/" + stage)};
  lines.insert(lines.end(), body.begin(), body.end());
  return lines;
}

double OpValue(Engine& e, const std::string& vec) { return e.Op({vec}).at(vec).real.at(0); }

// Small-signal response at one frequency (a two-point lin sweep: the engine
// wants fstart < fstop).
cd AcAt(Engine& e, double f, const std::string& vec) {
  return e.Ac({"lin", 2, f, f * (1 + 1e-9)}, {vec}).at(vec).complex.at(0);
}

cd Parallel(cd a, cd b) { return a * b / (a + b); }
cd ZRc(double r, double c, double f) { return Parallel(cd(r, 0.0), 1.0 / cd(0.0, 2 * kPi * f * c)); }

// First frequency where |h| crosses `level` going down, interpolated in log f.
double CrossingFrequency(const std::vector<double>& f, const std::vector<double>& y, double level) {
  for (std::size_t i = 1; i < f.size(); ++i)
    if (y[i - 1] >= level && y[i] < level) {
      const double a = (y[i - 1] - level) / (y[i - 1] - y[i]);
      return std::exp(std::log(f[i - 1]) + a * (std::log(f[i]) - std::log(f[i - 1])));
    }
  return std::nan("");
}

// Max/min of y over [t0, t1].
double MaxOver(const std::vector<double>& t, const std::vector<double>& y, double t0, double t1) {
  double m = -1e300;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] >= t0 && t[i] <= t1) m = std::max(m, y[i]);
  return m;
}
double MinOver(const std::vector<double>& t, const std::vector<double>& y, double t0, double t1) {
  double m = 1e300;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] >= t0 && t[i] <= t1) m = std::min(m, y[i]);
  return m;
}
// Linear interpolation of y at time ts.
double ValueAt(const std::vector<double>& t, const std::vector<double>& y, double ts) {
  auto it = std::lower_bound(t.begin(), t.end(), ts);
  if (it == t.begin()) return y.front();
  if (it == t.end()) return y.back();
  const std::size_t i = std::size_t(it - t.begin());
  const double a = (ts - t[i - 1]) / (t[i] - t[i - 1]);
  return y[i - 1] + a * (y[i] - y[i - 1]);
}

// ---------------------------------------------------------------------------
// The op-amp macro-model itself against its data-sheet figures (models/opamp.lib).
// ---------------------------------------------------------------------------
constexpr double kOpGbw = 1e6, kOpSr = 0.6e6, kOpRo = 60.0, kOpIlim = 23e-3, kOpVhr = 0.010;

std::vector<std::string> OpAmpBench(const std::vector<std::string>& body) {
  std::vector<std::string> lines = {"opamp test", Include("models/opamp.lib"), "vdd vdd 0 dc 5"};
  lines.insert(lines.end(), body.begin(), body.end());
  return lines;
}

TEST(OpAmp, OpenLoopGainAndSingleDominantPole) {
  // Open loop, DC-biased at mid-supply by a feedback RC of 1e9 s (open at
  // AC: the loop gain through it is aol/(2 pi f RC) <= 6e-4 at 0.1 Hz).
  Engine e;
  e.LoadCircuit(OpAmpBench({"vp p 0 dc 2.5 ac 1", "x1 p n vdd 0 out opamp", "rf out n 1meg", "cf n 0 1k"}));
  // A(f) = aol / (1 + j f aol/gbw): pole at gbw/aol = 2.5 Hz.
  for (double f : {0.1, 100.0, 10e3, kOpGbw}) {
    const cd expected = kOpAol / cd(1.0, f * kOpAol / kOpGbw);
    const cd h = AcAt(e, f, "v(out)");
    // 5e-3: the feedback path above, ro against the 1 Mohm load (6e-5) and,
    // at 1 MHz, the 10 pF at the output through ro (4e-3 rad).
    EXPECT_LT(std::abs(h - expected), 5e-3 * std::abs(expected)) << "f=" << f << " " << h << " vs " << expected;
  }
}

TEST(OpAmp, SlewRateSwingAndShortCircuitCurrent) {
  Engine e;
  e.LoadCircuit(OpAmpBench({"vin in 0 dc 1 pulse(1 4 10u 1n 1n 50u 100u)", "x1 in out vdd 0 out opamp",
                            "vhi hi 0 dc 5", "x2 hi o2 vdd 0 o2 opamp", "vlo lo 0 dc 0", "x3 lo o3 vdd 0 o3 opamp",
                            "x4 hi o4 vdd 0 o4 opamp", "rl4 o4 m 10k", "vm m 0 dc 2.5",
                            "x5 vdd 0 vdd 0 o5 opamp", "vsc o5 0 dc 0"}));
  // Follower at the rails, unloaded: the output stops vhr from each rail
  // (clamp level +-3 mV with the clamp current, documented in the model).
  EXPECT_NEAR(OpValue(e, "v(o2)"), kVdd - kOpVhr, 3e-3);
  EXPECT_NEAR(OpValue(e, "v(o3)"), kOpVhr, 3e-3);
  // 10 kOhm to VDD/2: ro drops another (swing/10k) * ro; data sheet: within 25 mV.
  const double v4 = OpValue(e, "v(o4)");
  EXPECT_NEAR(v4, kVdd - kOpVhr - kOpRo * (kVdd - kOpVhr - 2.5) / 10e3, 3e-3);
  EXPECT_GT(v4, kVdd - 25e-3);
  // Output shorted to ground with the + input at VDD: the current limit.
  EXPECT_NEAR(e.Op({"i(vsc)"}).at("i(vsc)").real.at(0), kOpIlim, 0.03 * kOpIlim);
  // 1 V -> 4 V step into the follower: the output ramps at the slew rate
  // (+-3 % over the 1.5-3.5 V part, where the overdrive is 5-26 x sr/(2 pi gbw)),
  // then settles to the input (CMRR error (4 - 2.5)/CMRR).
  AnalysisResult r = e.Tran({10e-9, 40e-6, 0.0, 10e-9}, {"v(out)"});
  const auto& t = r.at("time").real;
  const auto& v = r.at("v(out)").real;
  auto crossing = [&](double level) {
    for (std::size_t i = 1; i < t.size(); ++i)
      if (v[i - 1] < level && v[i] >= level) return t[i - 1] + (level - v[i - 1]) / (v[i] - v[i - 1]) * (t[i] - t[i - 1]);
    return std::nan("");
  };
  EXPECT_NEAR(2.0 / (crossing(3.5) - crossing(1.5)), kOpSr, 0.03 * kOpSr);
  EXPECT_NEAR(ValueAt(t, v, 40e-6), 4.0 + 1.5 / (kOpCmrr - 0.5), 20e-6);
}

// ---------------------------------------------------------------------------
// Difference amplifier theory: four impedances, op-amp with finite gain and
// the macro-model's common-mode error (v+ + v- - VDD)/(2 CMRR) added to the
// differential input. R4 is r4a (to VDD) || r4b (to ground).
// ---------------------------------------------------------------------------
struct DiffAmpParts {
  double r1 = kR1, r2 = kR2, r3 = kR3, r4a = 2 * kR4, r4b = 2 * kR4, c2 = kC2, c4 = kC4;
  double rs1 = 0.0, rs2 = 0.0;  // source resistances in series with r3 (s1) and r1 (s2)
};

// DC output for input voltages vp (pin s1) and vn (pin s2).
double DiffAmpDc(const DiffAmpParts& p, double vp, double vn, double aol = kOpAol) {
  const double r3 = p.r3 + p.rs1, r1 = p.r1 + p.rs2;
  const double r4 = p.r4a * p.r4b / (p.r4a + p.r4b);
  const double vref = kVdd * p.r4b / (p.r4a + p.r4b);
  const double vplus = (vp * r4 + vref * r3) / (r3 + r4);
  const double k = r1 / (r1 + p.r2);  // v- = vn (1 - k) + out k
  const double c = 1.0 / (2.0 * kOpCmrr);
  // out - VDD/2 = aol * (v+ (1 + c) - v- (1 - c) - VDD c)   (R1 of the model returns to mid-supply)
  const double num = kVdd / 2 + aol * (vplus * (1 + c) - vn * (1 - k) * (1 - c) - kVdd * c);
  return num / (1.0 + aol * k * (1 - c));
}

// Small-signal (AC) output for phasors vp, vn at frequency f (infinite aol).
cd DiffAmpAc(const DiffAmpParts& p, cd vp, cd vn, double f) {
  const double r3 = p.r3 + p.rs1, r1 = p.r1 + p.rs2;
  const cd z2 = ZRc(p.r2, p.c2, f);
  const cd z4 = ZRc(p.r4a * p.r4b / (p.r4a + p.r4b), p.c4, f);
  const cd vplus = vp * z4 / (r3 + z4);
  const cd e = vplus / (kOpCmrr - 0.5);  // common-mode error of the op-amp
  return (vplus + e) * (1.0 + z2 / r1) - vn * z2 / r1;
}

std::vector<std::string> DiffAmpBench(const std::string& extra_params = "") {
  return StageBench("diffamp test", "diffamp.cir",
                    {"vdd vdd 0 dc 5", "vp p 0 dc 2.5 ac 0.5", "vn n 0 dc 2.5 ac 0.5 180",
                     "x1 p n vdd out diffamp " + extra_params});
}

// Measured CMRR of the loaded diffamp at DC: differential gain from a
// +-50 mV step, common-mode gain from a 2.0 V -> 3.0 V common-mode step.
double MeasuredDcCmrr(Engine& e) {
  auto out_at = [&](double vp, double vn) {
    e.Alter("vp", vp);
    e.Alter("vn", vn);
    return OpValue(e, "v(out)");
  };
  const double ad = (out_at(2.55, 2.45) - out_at(2.45, 2.55)) / 0.2;
  const double acm = (out_at(3.0, 3.0) - out_at(2.0, 2.0)) / 1.0;
  return ad / acm;
}
double PredictedDcCmrr(const DiffAmpParts& p) {
  const double ad = (DiffAmpDc(p, 2.55, 2.45) - DiffAmpDc(p, 2.45, 2.55)) / 0.2;
  const double acm = DiffAmpDc(p, 3.0, 3.0) - DiffAmpDc(p, 2.0, 2.0);
  return ad / acm;
}

TEST(DiffAmp, DifferentialGainAndReferenceMatchDesign) {
  Engine e;
  e.LoadCircuit(DiffAmpBench());
  const double g = kR2 / kR1;  // 2
  // Output reference: VDD/2 set by r4a/r4b with equal inputs at mid-supply.
  EXPECT_NEAR(OpValue(e, "v(out)"), kVdd / 2, 1e-5);
  // DC differential gain from a +-50 mV input. Expected deviations from
  // r2/r1: the finite loop gain, (1+G)/aol = 7.5e-6, and the op-amp's CMRR
  // (the + input moves with v(s1): G/(2 CMRR) = 1.6e-4 at most); the exact
  // theory with both is checked to 2e-6.
  e.Alter("vp", 2.55);
  e.Alter("vn", 2.45);
  const double hi = OpValue(e, "v(out)");
  e.Alter("vp", 2.45);
  e.Alter("vn", 2.55);
  const double lo = OpValue(e, "v(out)");
  EXPECT_NEAR((hi - lo) / 0.2, g, g * 2e-4);
  EXPECT_NEAR((hi - lo) / 0.2, (DiffAmpDc({}, 2.55, 2.45) - DiffAmpDc({}, 2.45, 2.55)) / 0.2, g * 2e-6);
  // AC at 11 Hz (the vibration band): G / (1 + j w r2 c2), differential input 1 V.
  const cd h = AcAt(e, 11.0, "v(out)");
  const cd expected = g / cd(1.0, 2 * kPi * 11.0 * kR2 * kC2);
  EXPECT_LT(std::abs(h - expected), 3e-4 * std::abs(expected)) << h << " vs " << expected;
  // The anti-spike pole: -3 dB at 1/(2 pi r2 c2) = 39.8 Hz.
  const double fp = 1.0 / (2 * kPi * kR2 * kC2);
  const cd hp = AcAt(e, fp, "v(out)");
  EXPECT_NEAR(std::abs(hp), g / std::sqrt(2.0), g * 3e-4);
  EXPECT_NEAR(std::arg(hp), -kPi / 4, 1e-3);
}

TEST(DiffAmp, CommonModeRejectionOfMatchedResistorsIsTheOpAmps) {
  // With matched resistors the resistor CMRR is infinite and only the op-amp's
  // own CMRR (76 dB) remains: referred to the output it is G/CMRR_op against
  // the differential gain G, so the stage's CMRR equals CMRR_op.
  Engine e;
  e.LoadCircuit(DiffAmpBench());
  const double cmrr = MeasuredDcCmrr(e);
  EXPECT_NEAR(20 * std::log10(cmrr), 20 * std::log10(kOpCmrr), 0.1);
  EXPECT_NEAR(cmrr, PredictedDcCmrr({}), 0.01 * cmrr);
  // AC at 11 Hz: both inputs driven in phase with 1 V.
  e.LoadCircuit(StageBench("diffamp cm", "diffamp.cir",
                           {"vdd vdd 0 dc 5", "vp p 0 dc 2.5 ac 1", "vn n 0 dc 2.5 ac 1", "x1 p n vdd out diffamp"}));
  const cd acm = AcAt(e, 11.0, "v(out)");
  const cd acm_expected = DiffAmpAc({}, 1.0, 1.0, 11.0);
  EXPECT_LT(std::abs(acm - acm_expected), 0.02 * std::abs(acm_expected)) << acm << " vs " << acm_expected;
  const double ad = std::abs(DiffAmpAc({}, 0.5, -0.5, 11.0));
  EXPECT_NEAR(20 * std::log10(ad / std::abs(acm)), 76.0, 0.2);
}

TEST(DiffAmp, ResistorMismatchGivesThePredictedCmrr) {
  const double g = kR2 / kR1;
  Engine e;
  e.LoadCircuit(DiffAmpBench());
  // One resistor off by eps: CMRR_R = (1 + G)/eps (first order); the op-amp's
  // CMRR adds in series: 1/CMRR = eps/(1+G) + 1/CMRR_op (both raise the
  // output with the common mode for r1 high).
  for (double eps : {0.005, 0.01, 0.02}) {
    e.Alter("r.x1.r1", kR1 * (1 + eps));
    const double measured = MeasuredDcCmrr(e);
    DiffAmpParts p;
    p.r1 = kR1 * (1 + eps);
    EXPECT_NEAR(measured, PredictedDcCmrr(p), 0.005 * measured) << "eps=" << eps;
    const double first_order = 1.0 / (eps / (1 + g) + 1.0 / kOpCmrr);
    EXPECT_NEAR(measured, first_order, 0.03 * first_order) << "eps=" << eps;
    e.Alter("r.x1.r1", kR1);
  }
  // Worst case of four resistors at +-eps (the tolerance-band formula):
  // CMRR_R = (1 + G)/(4 eps). r4 is r4a || r4b: both move together.
  const double eps = 0.001;  // 0.1 % resistors
  e.Alter("r.x1.r1", kR1 * (1 + eps));
  e.Alter("r.x1.r2", kR2 * (1 - eps));
  e.Alter("r.x1.r3", kR3 * (1 - eps));
  e.Alter("r.x1.r4a", 2 * kR4 * (1 + eps));
  e.Alter("r.x1.r4b", 2 * kR4 * (1 + eps));
  const double measured = MeasuredDcCmrr(e);
  DiffAmpParts p;
  p.r1 = kR1 * (1 + eps);
  p.r2 = kR2 * (1 - eps);
  p.r3 = kR3 * (1 - eps);
  p.r4a = p.r4b = 2 * kR4 * (1 + eps);
  EXPECT_NEAR(measured, PredictedDcCmrr(p), 0.005 * measured);
  const double first_order = 1.0 / (4 * eps / (1 + g) + 1.0 / kOpCmrr);  // 670 = 56.5 dB
  EXPECT_NEAR(measured, first_order, 0.03 * first_order);
}

// ---------------------------------------------------------------------------
// Active low-pass: unity-gain Sallen-Key.
// ---------------------------------------------------------------------------
struct Sk {
  double r1, r2, c1, c2;
  double f0() const { return 1.0 / (2 * kPi * std::sqrt(r1 * r2 * c1 * c2)); }
  double q() const { return std::sqrt(r1 * r2 * c1 * c2) / (c2 * (r1 + r2)); }
  cd h(double f) const {
    const cd s(0.0, 2 * kPi * f);
    return 1.0 / (1.0 + s * c2 * (r1 + r2) + s * s * r1 * r2 * c1 * c2);
  }
  // -3 dB frequency of a 2nd-order low-pass with Q.
  double f3db() const {
    const double a = 1.0 - 1.0 / (2 * q() * q());
    return f0() * std::sqrt(a + std::sqrt(a * a + 1.0));
  }
};

TEST(LowPass, CutoffQAndRollOffMatchSallenKeyEquations) {
  const Sk nominal{kLpR1, kLpR2, kLpC1, kLpC2};
  const Sk other{100e3, 100e3, 330e-9, 47e-9};  // per-instance parameters: Q = 1.32
  ASSERT_NEAR(nominal.f0(), 15.0, 0.01);
  ASSERT_NEAR(nominal.q(), 1 / std::sqrt(2.0), 1e-4);
  Engine e;
  e.LoadCircuit(StageBench("lowpass test", "lowpass.cir",
                           {"vdd vdd 0 dc 5", "vin in 0 dc 2.5 ac 1", "x1 in out vdd lowpass",
                            "x2 in out2 vdd lowpass r1=100k r2=100k c1=330n c2=47n"}));
  // Passes DC exactly (unity gain) at the input's level.
  EXPECT_NEAR(OpValue(e, "v(out)"), 2.5, 1e-5);
  AnalysisResult r = e.Ac({"dec", 100, 0.1, 3000.0}, {"v(out)", "v(out2)"});
  const auto& f = r.vectors.front().real;
  for (const auto& [name, sk] : {std::pair{"v(out)", nominal}, std::pair{"v(out2)", other}}) {
    const auto& v = r.at(name).complex;
    std::vector<double> mag;
    for (std::size_t i = 0; i < f.size(); ++i) {
      mag.push_back(std::abs(v[i]));
      // Whole response against the transfer function up to 1 kHz: relative
      // 1e-3 (op-amp gain f/GBW) plus 1e-6 absolute, the feed-through of the
      // current in c1 into the op-amp's closed-loop output impedance
      // (ro f/GBW = 0.06 Ohm at 1 kHz).
      if (f[i] <= 1000.0) {
        EXPECT_LT(std::abs(v[i] - sk.h(f[i])), 1e-3 * std::abs(sk.h(f[i])) + 1e-6) << name << " f=" << f[i];
      }
    }
    // Cut-off: the -3 dB point.
    EXPECT_NEAR(CrossingFrequency(f, mag, 1 / std::sqrt(2.0)), sk.f3db(), 0.002 * sk.f3db()) << name;
    // Roll-off over 100 Hz .. 1 kHz: -40 dB/decade (the exact transfer
    // function gives -39.9 to -40.0 there).
    auto mag_at = [&](double fx) {
      std::size_t i = std::size_t(std::lower_bound(f.begin(), f.end(), fx * 0.9999) - f.begin());
      return 20 * std::log10(mag[i]);
    };
    EXPECT_NEAR(mag_at(1000.0) - mag_at(100.0), -40.0, 0.3) << name;
  }
  // Q and phase at f0: |H(j w0)| = Q, arg = -90 deg.
  for (const auto& [name, sk] : {std::pair{"v(out)", nominal}, std::pair{"v(out2)", other}}) {
    const cd h0 = AcAt(e, sk.f0(), name);
    EXPECT_NEAR(std::abs(h0), sk.q(), 0.002 * sk.q()) << name;
    EXPECT_NEAR(std::arg(h0) * 180 / kPi, -90.0, 0.2) << name;
  }
}

// ---------------------------------------------------------------------------
// Bias circuit: AC-coupled inverting amplifier on a divider reference.
// ---------------------------------------------------------------------------
TEST(Bias, DcLevelIsTheDividerAndAcGainIsMinusRfOverRin) {
  Engine e;
  e.LoadCircuit(StageBench("bias test", "bias.cir",
                           {"vdd vdd 0 dc 5", "vin in 0 dc 2.5 ac 1", "x1 in out vdd vref bias"}));
  // Reference: VDD rb2/(rb1+rb2) = 3.000 V (the op-amp input draws 1 pA).
  const double vref = kVdd * kRb2 / (kRb1 + kRb2);
  EXPECT_NEAR(OpValue(e, "v(vref)"), vref, 1e-6);
  // Output at DC: the coupling capacitor makes the stage a follower of vref,
  // plus the op-amp's input errors: vos and the common-mode error
  // (vref - VDD/2)/(CMRR - 1/2) = 79 uV. Finite gain, bias current: < 2 uV.
  auto out_dc = [&](double vos) { return vref + vos + (vref - kVdd / 2) / (kOpCmrr - 0.5); };
  EXPECT_NEAR(OpValue(e, "v(out)"), out_dc(0.0), 3e-6);
  e.Alter("v.x1.xu1.vos", -3e-3);
  EXPECT_NEAR(OpValue(e, "v(out)"), out_dc(-3e-3), 3e-6);
  // The DC input level does not matter (blocked by cc).
  e.Alter("vin", 1.0);
  EXPECT_NEAR(OpValue(e, "v(out)"), out_dc(-3e-3), 3e-6);
  // Another supply: the divider scales with VDD.
  e.Alter("vdd", 4.5);
  EXPECT_NEAR(OpValue(e, "v(vref)"), 4.5 * kRb2 / (kRb1 + kRb2), 1e-6);
  e.Alter("vdd", 5.0);
  // AC: -(rf/rin) s rin cc/(1 + s rin cc): gain -9, high-pass corner 0.80 Hz.
  const double fhp = 1.0 / (2 * kPi * kRin * kCc);
  for (double f : {fhp, 11.0}) {
    const cd s(0.0, 2 * kPi * f);
    const cd expected = -(kRf / kRin) * s * kRin * kCc / (1.0 + s * kRin * kCc);
    const cd h = AcAt(e, f, "v(out)");
    EXPECT_LT(std::abs(h - expected), 1e-3 * std::abs(expected)) << "f=" << f << " " << h << " vs " << expected;
  }
}

// ---------------------------------------------------------------------------
// Bias circuit, design variant (bias_ref.cir): the reference from a shunt
// reference (models/shuntref.lib): vz behind rz, vz drifting by tcz.
// ---------------------------------------------------------------------------
constexpr double kVz = 3.0, kRzRef = 0.6, kTcz = 100e-6, kTcrThick = 100e-6;

TEST(BiasRef, ReferenceIsTheShuntNotTheSupplyAndAcGainIsMinusRfOverRin) {
  for (double t_c : {27.0, 77.0}) {
    Engine e;
    std::vector<std::string> body = {Include("models/shuntref.lib"), "vdd vdd 0 dc 5", "vin in 0 dc 2.5 ac 1",
                                     "x1 in out vdd vref bias_ref"};
    if (t_c != 27.0) body.push_back(".temp 77");
    e.LoadCircuit(StageBench("bias_ref test", "bias_ref.cir", body));
    const double dt = t_c - 27.0;
    const double vz = kVz * (1.0 + kTcz * dt), rb1 = kRb1 * (1.0 + kTcrThick * dt);
    // vref = vz + rz i, i = (VDD - vref)/rb1 (the op-amp input draws 1 pA).
    auto vref_at = [&](double vdd) { return (vz * rb1 + vdd * kRzRef) / (rb1 + kRzRef); };
    EXPECT_NEAR(OpValue(e, "v(vref)"), vref_at(kVdd), 1e-7) << t_c;
    // The shunt's current stays above the LM4040's ~60 uA minimum from 4.5 V up.
    EXPECT_GT((4.5 - vref_at(4.5)) / rb1, 60e-6);
    // DC output: a follower of vref plus the op-amp's common-mode error.
    auto out_dc = [&](double vref, double vos) { return vref + vos + (vref - kVdd / 2) / (kOpCmrr - 0.5); };
    EXPECT_NEAR(OpValue(e, "v(out)"), out_dc(vref_at(kVdd), 0.0), 3e-6) << t_c;
    // 10 % on the supply moves the reference by rz/(rb1 + rz) of it only
    // (the divider of bias.cir: rb2/(rb1 + rb2) = 0.6 of it).
    e.Alter("vdd", 5.5);
    EXPECT_NEAR(OpValue(e, "v(vref)"), vref_at(5.5), 1e-7) << t_c;
    EXPECT_LT(std::fabs(OpValue(e, "v(vref)") - vref_at(kVdd)), 1e-4);
    e.Alter("vdd", 5.0);
    // The 0.1 % initial accuracy as the Monte Carlo varies it: Rset = vz/1 mA, keeping its tempco.
    e.Alter("r.x1.xref.rset", 1.001 * kVz / 1e-3);
    EXPECT_NEAR(OpValue(e, "v(vref)"), (1.001 * vz * rb1 + kVdd * kRzRef) / (rb1 + kRzRef), 1e-7) << t_c;
    e.Alter("r.x1.xref.rset", kVz / 1e-3);
    // AC: as bias.cir, -(rf/rin) s rin cc/(1 + s rin cc), with the resistors at temperature.
    const double rin = kRin * (1.0 + kTcrThick * dt), rf = kRf * (1.0 + kTcrThick * dt);
    for (double f : {1.0 / (2 * kPi * rin * kCc), 11.0}) {
      const cd s(0.0, 2 * kPi * f);
      const cd expected = -(rf / rin) * s * rin * kCc / (1.0 + s * rin * kCc);
      const cd h = AcAt(e, f, "v(out)");
      EXPECT_LT(std::abs(h - expected), 1e-3 * std::abs(expected)) << "f=" << f << " T=" << t_c;
    }
  }
}

// ---------------------------------------------------------------------------
// Envelope detector: peak hold with RC discharge towards ref.
// ---------------------------------------------------------------------------
// Ideal precision peak detector (voltages relative to ref) fed a sin(2 pi f t).
// While the input is above the hold, the op-amp holds the diode's cathode at
// the input and ch charges through rz: ch dh/dt = (vin - h)/rz - h/rd (a lag
// of rz ch = 0.22 ms); otherwise the diode is off and ch dh/dt = -h/rd - Is
// (discharge resistor and diode leakage). After the crest the hold keeps
// following the sine until the sine falls faster than the RC decay,
// tan(w dt) = 1/(w rd ch). Integrated with exponential steps of T/n; the
// samples of the last of `periods` periods are kept (t = 0 at a zero
// crossing of the sine).
struct IdealHold {
  std::vector<double> t, h;
  IdealHold(double a, double f, double rd, double ch, int periods = 5, int n = 20000) {
    const double dt = 1.0 / (f * n), decay = std::exp(-dt / (rd * ch)), vinf = -kDiodeIs * rd;
    const double rp = kRz * rd / (kRz + rd), charge = std::exp(-dt / (rp * ch));
    double hv = 0.0;
    for (int p = 0; p < periods; ++p)
      for (int i = 0; i < n; ++i) {
        const double tt = (i + 0.5) * dt;
        const double vin = a * std::sin(2 * kPi * f * tt);
        if (vin > hv) {
          const double target = vin * rd / (kRz + rd);  // rz-rd divider
          hv = target + (hv - target) * charge;
        } else {
          hv = vinf + (hv - vinf) * decay;
        }
        if (p == periods - 1) {
          t.push_back(tt + 0.5 * dt);
          h.push_back(hv);
        }
      }
  }
  double Max() const { return *std::max_element(h.begin(), h.end()); }
  double Min() const { return *std::min_element(h.begin(), h.end()); }
  double Mean() const {
    double sum = 0.0;
    for (double v : h) sum += v;
    return sum / double(h.size());
  }
};

TEST(Envelope, PeakRippleAndDroopFollowRcTheory) {
  const double a = 0.5, f = 10.0, vref = 3.0;
  Engine e;
  e.LoadCircuit(StageBench("envelope test", "envelope.cir",
                           {"vdd vdd 0 dc 5", "vr ref 0 dc 3", "vin in 0 dc 3 sin(3 0.5 10)",
                            "x1 in out vdd ref envelope", "x2 in out2 vdd ref envelope rd=470k"}));
  AnalysisResult r = e.Tran({1e-4, 1.1, 0.0, 1e-4}, {"v(out)", "v(out2)"});
  const auto& t = r.at("time").real;
  for (const auto& [name, rd] : {std::pair{"v(out)", kRd}, std::pair{"v(out2)", 470e3}}) {
    const auto& v = r.at(name).real;
    const IdealHold th(a, f, rd, kCh);
    // The two op-amps' common-mode errors, (v - VDD/2)/CMRR each: U1 shifts
    // the captured crest (then decays with it), U2 the buffered output.
    auto op_errors = [&](double h) { return ((vref + a - kVdd / 2) * h / a + (vref + h - kVdd / 2)) / kOpCmrr; };
    // Last full cycle 1.0-1.1 s; the sine peaks at 1.025 s.
    const double t0 = 1.0, tp = 1.025;
    // Peak: the precision detector has no diode drop (the theory includes the
    // rz ch lag, ~0.1 mV at the crest).
    EXPECT_NEAR(MaxOver(t, v, t0, t0 + 0.1), vref + th.Max() + op_errors(th.Max()), 0.1e-3) << name;
    EXPECT_NEAR(th.Max(), a, 0.5e-3);
    // Droop: half a period after the crest the hold is on the RC decay.
    const double h_mid = ValueAt(th.t, th.h, tp + 0.05 - t0);
    EXPECT_NEAR(ValueAt(t, v, tp + 0.05), vref + h_mid + op_errors(h_mid), 0.1e-3) << name;
    // Ripple (peak-to-peak of the held waveform): a - held value at the
    // recapture, about a (1 - exp(-T/(rd ch))) for rd ch >> T.
    const double ripple = MaxOver(t, v, t0, t0 + 0.1) - MinOver(t, v, t0, t0 + 0.1);
    EXPECT_NEAR(ripple, th.Max() - th.Min(), 0.02 * (th.Max() - th.Min())) << name;
    EXPECT_NEAR(th.Max() - th.Min(), a * (1 - std::exp(-0.1 / (rd * kCh))), 0.1 * a * 0.1 / (rd * kCh));
    // Mean of the held waveform.
    EXPECT_NEAR(TimeAverage(t, v, t0, t0 + 0.1), vref + th.Mean() + op_errors(th.Mean()), 0.1e-3) << name;
  }
}

// ---------------------------------------------------------------------------
// Passive RC low-pass.
// ---------------------------------------------------------------------------
TEST(RcLowPass, CornerIsOneOverTwoPiRc) {
  Engine e;
  e.LoadCircuit(StageBench("rc test", "rclowpass.cir",
                           {"vin in 0 dc 3 ac 1", "x1 in out rclowpass", "x2 in out2 rclowpass r=47k c=1u"}));
  AnalysisResult r = e.Ac({"dec", 200, 0.01, 100.0}, {"v(out)", "v(out2)"});
  const auto& f = r.vectors.front().real;
  for (const auto& [name, rc] : {std::pair{"v(out)", kRcR * kRcC}, std::pair{"v(out2)", 47e3 * 1e-6}}) {
    const double fc = 1.0 / (2 * kPi * rc);
    const auto& v = r.at(name).complex;
    std::vector<double> mag, neg_phase;
    for (std::size_t i = 0; i < f.size(); ++i) {
      mag.push_back(std::abs(v[i]));
      neg_phase.push_back(std::arg(v[i]) * 180 / kPi + 90.0);  // decreasing: crosses 45 at fc
      EXPECT_LT(std::abs(v[i] - 1.0 / cd(1.0, 2 * kPi * f[i] * rc)), 1e-9) << name << " f=" << f[i];
    }
    EXPECT_NEAR(CrossingFrequency(f, mag, 1 / std::sqrt(2.0)), fc, 1e-3 * fc) << name;
    EXPECT_NEAR(CrossingFrequency(f, neg_phase, 45.0), fc, 1e-3 * fc) << name;
  }
}

// ---------------------------------------------------------------------------
// The whole chain through the real test bench (EXTERNAL sensor sources).
// ---------------------------------------------------------------------------
// Simulated at reltol = 1e-4, the setting of the production runs
// (circuit::Chain::Options): at ngspice's default 1e-3 the step sequences of
// two runs with slightly different inputs decorrelate and the held crest
// differs by up to ~50 uV between them (time-step error, not the circuit:
// at reltol 1e-3 the CMRR shift below converges to the prediction within
// 1 uV for tmax <= 0.2 ms).
class ChainBench {
 public:
  ChainBench() { e_.LoadCircuitFile((DataDir() / "netlists/chain_bench.cir").string(), {".options reltol=1e-4"}); }
  Engine& engine() { return e_; }

  struct Result {
    double out_mean, bias_amplitude, env_max, vref;
  };
  // Sensor signals (the part above the 2.5 V bias): s1 = cm + d/2, s2 = cm - d/2,
  // both sines at f. Mean output over 5 whole periods after settling.
  Result Run(double diff_amp, double cm_amp, double f) {
    Waveform w1, w2;
    w1.dt_s = w2.dt_s = 1e-4;
    const double tstop = 1.8;
    for (int i = 0; i * w1.dt_s <= tstop + 1e-9; ++i) {
      const double s = std::sin(2 * kPi * f * i * w1.dt_s);
      w1.values.push_back((cm_amp + diff_amp / 2) * s);
      w2.values.push_back((cm_amp - diff_amp / 2) * s);
    }
    e_.SetExternalSource("vsens1", w1);
    e_.SetExternalSource("vsens2", w2);
    AnalysisResult r = e_.Tran({1e-4, tstop, 0.0, 5e-4}, {"v(out)", "v(out_bias)", "v(out_env)", "v(xchain.vref)"});
    const auto& t = r.at("time").real;
    const double t1 = tstop, t0 = t1 - 5.0 / f;
    Result res;
    res.out_mean = TimeAverage(t, r.at("v(out)").real, t0, t1);
    res.bias_amplitude = 0.5 * (MaxOver(t, r.at("v(out_bias)").real, t0, t1) - MinOver(t, r.at("v(out_bias)").real, t0, t1));
    res.env_max = MaxOver(t, r.at("v(out_env)").real, t0, t1);
    res.vref = TimeAverage(t, r.at("v(xchain.vref)").real, t0, t1);
    return res;
  }

 private:
  Engine e_;
};

// Linear part of the chain, sensor differential voltage -> out_bias amplitude.
double LinearGain(double f, const DiffAmpParts& p = {}) {
  const cd hd = DiffAmpAc(p, 0.5, -0.5, f);
  const Sk sk{kLpR1, kLpR2, kLpC1, kLpC2};
  const cd s(0.0, 2 * kPi * f);
  const cd hb = -(kRf / kRin) * s * kRin * kCc / (1.0 + s * kRin * kCc);
  return std::abs(hd * sk.h(f) * hb);
}

// Mean of the ideal held waveform (relative to ref) for a sine of amplitude
// a: the RC low-pass passes this mean unchanged.
double HoldMean(double a, double f) { return IdealHold(a, f, kRd, kCh).Mean(); }

TEST(Chain, OutputRisesMonotonicallyAndLinearlyWithDifferentialAmplitude) {
  ChainBench bench;
  const double f = 11.0;
  DiffAmpParts p;
  p.rs1 = p.rs2 = kRsens;
  const double gain = LinearGain(f, p);  // ~13.0 V/V
  double previous = -1e300;
  for (double amp : {0.0, 5e-3, 10e-3, 20e-3, 40e-3}) {  // 0 .. 2 N of differential force at 20 mV/N
    const auto r = bench.Run(amp, 0.0, f);
    SCOPED_TRACE("differential amplitude " + std::to_string(amp));
    // Stage by stage against the linear theory (amplitude within 0.5 %) ...
    EXPECT_NEAR(r.bias_amplitude, gain * amp, 0.005 * gain * amp + 0.2e-3);
    EXPECT_NEAR(r.env_max, r.vref + gain * amp, 0.005 * gain * amp + 1e-3);
    // ... and the DC output against the held-waveform mean (droop included,
    // leakage and op-amp errors within 1 mV).
    EXPECT_NEAR(r.out_mean - r.vref, HoldMean(gain * amp, f), 0.01 * gain * amp + 1e-3);
    // Monotonic, by at least half the predicted step.
    if (amp > 0.0) {
      EXPECT_GT(r.out_mean, previous + 0.5 * HoldMean(gain * amp / 2, f));
    }
    previous = r.out_mean;
  }
}

TEST(Chain, CommonModeSineMovesOutputOnlyByTheCmrrResidue) {
  // 1 N differential plus 3 N common mode (the tray's inertia force) at
  // 13 Hz, in phase: the common mode reaches the output only through the
  // difference amplifier's common-mode gain, adding acm*vcm to ad*vd.
  ChainBench bench;
  const double f = 13.0, vd = 20e-3, vcm = 60e-3;  // 20 mV/N
  auto predicted_ratio = [&](const DiffAmpParts& p) {
    // out_bias amplitude with / without the common mode.
    const cd ad = DiffAmpAc(p, 0.5 * vd, -0.5 * vd, f);
    const cd both = DiffAmpAc(p, vcm + 0.5 * vd, vcm - 0.5 * vd, f);
    return std::abs(both) / std::abs(ad);
  };
  for (double eps : {0.0, 0.01}) {
    SCOPED_TRACE("r1 mismatch " + std::to_string(eps));
    bench.engine().Alter("r.xchain.xdiff.r1", kR1 * (1 + eps));
    DiffAmpParts p;
    p.rs1 = p.rs2 = kRsens;
    p.r1 = kR1 * (1 + eps);
    const auto without = bench.Run(vd, 0.0, f);
    const auto with_cm = bench.Run(vd, vcm, f);
    const double ratio = predicted_ratio(p);  // 1 + 3/CMRR
    // The held mean is proportional to the amplitude (HoldMean is linear in a
    // up to the 10 nA diode leakage, a 0.05 mV effect here).
    const double expected_shift = (without.out_mean - without.vref) * (ratio - 1.0);
    const double shift = (with_cm.out_mean - with_cm.vref) - (without.out_mean - without.vref);
    // Allowance: 3 % plus 20 uV for the time-step error between two runs
    // (a few uV at tmax = 0.5 ms and reltol 1e-4; 1 uV at 0.2 ms).
    EXPECT_NEAR(shift, expected_shift, 0.03 * std::abs(expected_shift) + 20e-6)
        << "shift " << shift << " V, expected " << expected_shift << " V";
    // And it is small: below 1.2 % of the signal even with a 1 % resistor error.
    EXPECT_LT(std::abs(shift), 0.012 * (without.out_mean - without.vref));
  }
}

}  // namespace
}  // namespace seedsim::spice
