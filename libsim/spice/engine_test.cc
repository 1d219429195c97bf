// Tests of the ngspice engine on the real libngspice: exact expectations from
// circuit theory, and every failure mode raising its typed error while the
// engine stays usable.
#include "spice/engine.h"

#include <gtest/gtest.h>

#include <clocale>
#include <cstdio>
#include <cmath>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

namespace seedsim::spice {
namespace {

const std::vector<std::string> kDivider = {
    "divider", "v1 a 0 dc 1", "r1 a b 1k", "r2 b 0 3k"};

double OpValue(Engine& engine, const std::string& vec) { return engine.Op({vec}).at(vec).real.at(0); }

// Expects `fn` to throw SpiceError of `kind`; returns the error.
template <typename F>
SpiceError ExpectKind(ErrorKind kind, F&& fn) {
  try {
    fn();
  } catch (const SpiceError& e) {
    EXPECT_EQ(ErrorKindName(e.kind()), std::string(ErrorKindName(kind))) << e.what();
    return e;
  }
  ADD_FAILURE() << "no SpiceError thrown, expected " << ErrorKindName(kind);
  return SpiceError(kind, "none", "", {});
}

// The engine must be usable after a failure: a divider gives exactly 3/4.
void ExpectWorking(Engine& engine) {
  engine.LoadCircuit(kDivider);
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.75, 1e-12);
}

TEST(Engine, OperatingPointOfDivider) {
  Engine engine;
  engine.LoadCircuit(kDivider);
  AnalysisResult r = engine.Op();
  EXPECT_NEAR(r.at("v(b)").real[0], 0.75, 1e-12);
  EXPECT_NEAR(r.at("b").real[0], 0.75, 1e-12);         // plain node name
  EXPECT_NEAR(r.at("i(v1)").real[0], -0.25e-3, 1e-15);  // branch current into + terminal
  EXPECT_EQ(r.at("v(b)").unit, "V");
  EXPECT_EQ(r.at("i(v1)").unit, "A");
}

TEST(Engine, OnlyRequestedVectorsAreSaved) {
  Engine engine;
  engine.LoadCircuit(kDivider);
  AnalysisResult r = engine.Op({"v(b)"});
  EXPECT_TRUE(r.has("v(b)"));
  EXPECT_FALSE(r.has("v(a)"));
  // A second analysis with another list must not keep the first list's vectors.
  AnalysisResult r2 = engine.Op({"v(a)"});
  EXPECT_TRUE(r2.has("v(a)"));
  EXPECT_FALSE(r2.has("v(b)"));
  ExpectKind(ErrorKind::kUsage, [&] { r.at("v(nosuch)"); });
  ExpectKind(ErrorKind::kUsage, [&] { engine.Op({"v(nosuch)"}); });
}

TEST(Engine, DcSweepIsLinear) {
  Engine engine;
  engine.LoadCircuit(kDivider);
  AnalysisResult r = engine.Dc({"v1", 0.0, 2.0, 0.5}, {"v(b)"});
  const Vector& sweep = r.vectors.front();
  const Vector& b = r.at("v(b)");
  ASSERT_EQ(sweep.size(), 5u);
  for (std::size_t i = 0; i < sweep.size(); ++i) EXPECT_NEAR(b.real[i], 0.75 * sweep.real[i], 1e-12);
}

TEST(Engine, AcOfRcMatchesFirstOrderPole) {
  Engine engine;
  engine.LoadCircuit({"rc", "v1 in 0 dc 0 ac 1", "r1 in out 1k", "c1 out 0 1u"});
  AnalysisResult r = engine.Ac({"dec", 10, 1.0, 1e5}, {"v(out)"});
  const Vector& f = r.vectors.front();
  const Vector& out = r.at("v(out)");
  ASSERT_TRUE(out.is_complex);
  const double tau = 1e3 * 1e-6;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const std::complex<double> h = 1.0 / std::complex<double>(1.0, 2 * std::numbers::pi * f.real[i] * tau);
    EXPECT_NEAR(std::abs(out.complex[i] - h), 0.0, 1e-9) << "f=" << f.real[i];
  }
}

TEST(Engine, ExternalWaveformReachesCircuitExactly) {
  // A resistive divider driven by an EXTERNAL source: at every time point
  // ngspice stores, v(b) must be exactly half the interpolated input.
  Engine engine;
  engine.LoadCircuit({"ext", "vx a 0 external", "r1 a b 1k", "r2 b 0 1k"});
  Waveform w;
  w.dt_s = 1e-4;
  for (int i = 0; i <= 200; ++i) w.values.push_back(std::sin(2 * std::numbers::pi * 50.0 * i * w.dt_s) + 0.3 * (i % 7 == 0));
  engine.SetExternalSource("vx", w);
  AnalysisResult r = engine.Tran({1e-4, 0.02}, {"v(a)", "v(b)"});
  const auto& t = r.at("time").real;
  const auto& a = r.at("v(a)").real;
  const auto& b = r.at("v(b)").real;
  ASSERT_GT(t.size(), 100u);
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(a[i], w.At(t[i]), 1e-12) << "t=" << t[i];
    EXPECT_NEAR(b[i], 0.5 * w.At(t[i]), 1e-12) << "t=" << t[i];
  }
}

TEST(Engine, StepLimiterTracksImpulsesWithFewSteps) {
  // An RC low-pass (tau = 1 ms) fed narrow pulses: the step limiter must
  // resolve each pulse (the mean of the output equals the mean of the input)
  // while taking far fewer points than one per sample.
  Engine engine;
  engine.LoadCircuit({"rc", "vx in 0 external", "r1 in out 1k", "c1 out 0 1u"});
  Waveform w;
  w.dt_s = 1e-5;
  const int n = 100001;  // 1 s
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double t = i * w.dt_s;
    const double phase = std::fmod(t * 10.0, 1.0) / 10.0;  // time since last pulse start, 10 Hz
    const double v = phase < 5e-4 ? std::sin(std::numbers::pi * phase / 5e-4) : 0.0;
    w.values.push_back(v);
  }
  for (int i = 0; i < n - 1; ++i) sum += 0.5 * (w.values[i] + w.values[i + 1]) * w.dt_s;
  const double mean_in = sum / ((n - 1) * w.dt_s);
  engine.SetExternalSource("vx", w);
  AnalysisResult r = engine.Tran({1e-3, 1.0, 0.0, 0.05}, {"v(out)", "v(in)"});
  const auto& t = r.at("time").real;
  const double mean_out = TimeAverage(t, r.at("v(out)").real, 0.1, 1.0);
  const double mean_in_sim = TimeAverage(t, r.at("v(in)").real, 0.1, 1.0);
  // Exact mean of the pulse train over whole periods: 10 pulses/s * 2/pi * 0.5 ms.
  const double exact = 10.0 * 2.0 / std::numbers::pi * 5e-4;
  // The sampled pulse (25 samples per pulse) is within 1e-3 of the exact
  // half-sine; the circuit sees the sampled, linearly interpolated waveform,
  // so the simulated means are compared with the samples' own mean.
  EXPECT_NEAR(mean_in, exact, 1e-3 * exact);
  // The limiter bounds the deviation of ngspice's straight line across a step
  // by tol = rel_tol * range (2e-4 V here); only steps touching a pulse (duty
  // 0.5 %, widened to 1 % for the steps that straddle a pulse edge) deviate.
  const double tol_v = Engine::Options{}.external_step_rel_tol * 1.0;
  EXPECT_NEAR(mean_in_sim, mean_in, tol_v * 0.01);
  EXPECT_NEAR(mean_out, mean_in, tol_v * 0.01 + 1e-3 * mean_in);
  EXPECT_LT(t.size(), std::size_t(n) / 4) << "the limiter should not force one step per sample";
}

TEST(Engine, SharedLimiterToleranceFollowsTheLargestSource) {
  // Two sources into one RC: a 1 V half-sine pulse train and a 10 mV
  // sinusoid with fine wiggles. Relative to its own 10 mV range the small
  // source would demand steps a hundred times tighter than the circuit needs;
  // with one tolerance for both (rel_tol × the largest range, the default)
  // the run takes fewer points and every node still follows the samples to
  // within that shared tolerance.
  auto run = [](bool shared, std::size_t* points) {
    Engine::Options o;
    o.external_shared_tolerance = shared;
    Engine engine(o);
    engine.LoadCircuit({"rc2", "va a 0 external", "vb b 0 external", "ra a out 1k", "rb b out 1k", "c1 out 0 1u"});
    Waveform a, b;
    a.dt_s = b.dt_s = 1e-5;
    for (int i = 0; i <= 20000; ++i) {  // 0.2 s
      const double t = i * a.dt_s;
      const double phase = std::fmod(t * 10.0, 1.0) / 10.0;
      a.values.push_back(phase < 1e-3 ? std::sin(std::numbers::pi * phase / 1e-3) : 0.0);
      b.values.push_back(0.005 * std::sin(2 * std::numbers::pi * 11 * t) + 0.0005 * std::sin(2 * std::numbers::pi * 900 * t));
    }
    engine.SetExternalSource("va", a);
    engine.SetExternalSource("vb", b);
    AnalysisResult r = engine.Tran({1e-4, 0.2, 0.0, 1e-3}, {"v(out)", "v(b)"});
    *points = r.at("time").real.size();
    // v(b) at every time point equals the sampled waveform there (the source
    // is exact at the points); the chord between points is what the limiter
    // bounds, checked through the RC output's mean against the inputs'.
    const auto& t = r.at("time").real;
    return TimeAverage(t, r.at("v(out)").real, 0.1, 0.2);
  };
  std::size_t shared_points = 0, own_points = 0;
  const double shared = run(true, &shared_points), own = run(false, &own_points);
  std::printf("time points: shared tolerance %zu, per-source tolerance %zu\n", shared_points, own_points);
  EXPECT_LT(double(shared_points), 0.8 * double(own_points));
  const double tol_v = Engine::Options{}.external_step_rel_tol * 1.0;  // the pulse train's range
  EXPECT_NEAR(shared, own, tol_v);
}

TEST(Engine, WriteCommandSavesTheLastRunAsARawFile) {
  Engine engine;
  engine.LoadCircuit({"rc", "v1 in 0 pulse(0 1 0 1u 1u 1 2)", "r1 in out 1k", "c1 out 0 1u"});
  const AnalysisResult r = engine.Tran({1e-5, 5e-3}, {"v(out)"});
  const std::string path = ::testing::TempDir() + "seedsim_engine_write.raw";
  std::remove(path.c_str());
  engine.Command("write " + path);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  ASSERT_NE(f, nullptr) << "write produced no file";
  std::string text(4096, '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  EXPECT_NE(text.find("Plotname: Transient Analysis"), std::string::npos) << text.substr(0, 300);
  EXPECT_NE(text.find("v(out)"), std::string::npos);
  EXPECT_NE(text.find("No. Points: " + std::to_string(r.at("time").real.size())), std::string::npos)
      << text.substr(0, 300);
  // The next analysis still works (the kept plot is destroyed first).
  EXPECT_NEAR(engine.Tran({1e-5, 5e-3}, {"v(out)"}).at("v(out)").real.back(), r.at("v(out)").real.back(), 1e-12);
  std::remove(path.c_str());
}

TEST(Engine, AlterEqualsReparsing) {
  Engine engine;
  const std::vector<std::string> rc = {"rc", "vx in 0 external", "r1 in out 1k", "c1 out 0 1u",
                                       ".model dm d is=1e-14 n=1.5", "d1 out k dm", "r3 k 0 10k"};
  Waveform w;
  w.dt_s = 1e-4;
  for (int i = 0; i <= 100; ++i) w.values.push_back(std::sin(2 * std::numbers::pi * 100.0 * i * w.dt_s));
  engine.SetExternalSource("vx", w);
  engine.LoadCircuit(rc);
  engine.Alter("r1", 2.2e3);
  engine.Alter("c1", "capacitance", 0.47e-6);
  engine.AlterModel("dm", "n", 1.8);
  AnalysisResult altered = engine.Tran({1e-4, 0.01}, {"v(out)"});

  std::vector<std::string> reparsed = rc;
  reparsed[2] = "r1 in out 2.2k";
  reparsed[3] = "c1 out 0 0.47u";
  reparsed[4] = ".model dm d is=1e-14 n=1.8";
  engine.LoadCircuit(reparsed);
  AnalysisResult fresh = engine.Tran({1e-4, 0.01}, {"v(out)"});
  ASSERT_EQ(altered.at("time").real, fresh.at("time").real);
  EXPECT_EQ(altered.at("v(out)").real, fresh.at("v(out)").real);  // bit-identical
}

TEST(Engine, AlterParamRecomputesExpressions) {
  Engine engine;
  engine.LoadCircuit({"p", ".param rval=1k", "v1 a 0 dc 1", "r1 a b {rval}", "r2 b 0 1k"});
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.5, 1e-12);
  engine.AlterParam("rval", 3e3);
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.25, 1e-12);
}

TEST(Engine, ReloadingANetlistReplacesTheCircuit) {
  Engine engine;
  for (int i = 1; i <= 20; ++i) {
    engine.LoadCircuit({"d", "v1 a 0 dc 1", "r1 a b " + std::to_string(i) + "k", "r2 b 0 1k"});
    EXPECT_NEAR(OpValue(engine, "v(b)"), 1.0 / (i + 1.0), 1e-12);
  }
}

TEST(EngineErrors, MalformedNetlistNamesTheLine) {
  Engine engine;
  SpiceError e = ExpectKind(ErrorKind::kParse, [&] {
    engine.LoadCircuit({"bad", "v1 a 0 dc 1", "r1 a b 1k zz qq", "r2 b 0 1k"});
  });
  EXPECT_NE(e.context().find("line 3"), std::string::npos) << e.what();
  EXPECT_NE(e.context().find("r1 a b 1k zz qq"), std::string::npos) << e.what();
  ExpectKind(ErrorKind::kUsage, [&] { engine.Op(); });  // no circuit is left loaded
  ExpectWorking(engine);
}

TEST(EngineErrors, UnknownModelAndSubcircuit) {
  Engine engine;
  SpiceError e = ExpectKind(ErrorKind::kUnknownModel, [&] {
    engine.LoadCircuit({"m", "v1 a 0 dc 1", "r1 a b 1k", "d1 b 0 nosuchdiode"});
  });
  EXPECT_NE(e.context().find("d1 b 0 nosuchdiode"), std::string::npos) << e.what();
  ExpectWorking(engine);
  SpiceError s = ExpectKind(ErrorKind::kUnknownModel, [&] {
    engine.LoadCircuit({"s", "v1 a 0 dc 1", "r1 a b 1k", "x1 b 0 nosuchsub"});
  });
  EXPECT_NE(s.context().find("x1 b 0 nosuchsub"), std::string::npos) << s.what();
  ExpectWorking(engine);
}

TEST(EngineErrors, MissingIncludeFile) {
  Engine engine;
  SpiceError e = ExpectKind(ErrorKind::kParse, [&] {
    engine.LoadCircuit({"i", ".include /nonexistent/seedsim/x.lib", "r1 a 0 1k"});
  });
  EXPECT_NE(std::string(e.what()).find("/nonexistent/seedsim/x.lib"), std::string::npos);
  ExpectWorking(engine);
}

TEST(EngineErrors, NonConvergentCircuit) {
  Engine engine;
  // A current source into a node whose only load switches between two
  // currents that never balance it: no DC solution exists.
  engine.LoadCircuit({"nc", "i1 0 a dc 1", "b1 a 0 i = v(a) > 0.5 ? 2 : 0", "r1 a 0 1g"});
  ExpectKind(ErrorKind::kConvergence, [&] { engine.Op(); });
  ExpectKind(ErrorKind::kConvergence, [&] { engine.Tran({1e-5, 1e-3}); });
  ExpectWorking(engine);
}

TEST(EngineErrors, FatalExitReloadsLibraryAndKeepsCircuit) {
  Engine engine;
  engine.LoadCircuit(kDivider);
  EXPECT_EQ(engine.reload_count(), 0);
  // `quit` makes libngspice call ControlledExit and leaves it wedged: the
  // next call would crash without a reload.
  ExpectKind(ErrorKind::kFatal, [&] { engine.Command("quit"); });
  EXPECT_EQ(engine.reload_count(), 1);
  // The circuit was loaded again by the engine itself.
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.75, 1e-12);
  ExpectWorking(engine);
}

// Real libngspice 39.3 crashes, reached through the trusted raw API (the
// netlist reader and Engine::Alter refuse both for user input): each costs
// one call, a kCrash error naming the command and the netlist, and a fresh
// library copy; the process and the engine go on.
TEST(EngineCrash, RecursiveFunctionCrashIsContained) {
  Engine engine;
  SpiceError e = ExpectKind(ErrorKind::kCrash, [&] {
    engine.LoadCircuit({"recursive func", ".func f(x) {f(x)+1}", "v1 a 0 dc {f(1)}", "r1 a 0 1k"});
    engine.Op();
  });
  EXPECT_NE(std::string(e.what()).find("ngspice crashed (SIG"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("recursive func"), std::string::npos) << e.what();
  EXPECT_EQ(engine.crash_count(), 1);
  EXPECT_EQ(engine.reload_count(), 1);
  ExpectWorking(engine);
}

TEST(EngineCrash, AlterOfExternalSourceCrashIsContainedAndCircuitReloaded) {
  Engine engine;
  engine.LoadCircuit({"ext alter", "vx a 0 external", "r1 a b 1k", "r2 b 0 3k"});
  engine.SetExternalSource("vx", Waveform{0.0, 1e-3, {1.0, 1.0}});
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.75, 1e-12);
  SpiceError e = ExpectKind(ErrorKind::kCrash, [&] {
    engine.Command("alter vx = 2");
    engine.Op();
  });
  EXPECT_NE(std::string(e.what()).find("ext alter"), std::string::npos) << e.what();
  EXPECT_EQ(engine.crash_count(), 1);
  // The engine loaded the circuit into the fresh copy: same answer as before.
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.75, 1e-12);
  ExpectWorking(engine);
}

TEST(EngineCrash, FaultOutsideNgspiceIsNotSwallowed) {
  Engine engine;
  engine.LoadCircuit(kDivider);
  // A fault in the program's own code (not inside a call into ngspice) must
  // still kill the process: the handler passes it on.
  EXPECT_DEATH(
      {
        volatile int* p = nullptr;
        *p = 1;
      },
      "");
}

TEST(EngineErrors, ExternalWithDcValueIsRefusedNotCrashed) {
  Engine engine;
  SpiceError e = ExpectKind(ErrorKind::kParse, [&] {
    engine.LoadCircuit({"x", "vx a 0 dc 1 external", "r1 a 0 1k"});
  });
  EXPECT_NE(e.context().find("line 2"), std::string::npos);
  ExpectKind(ErrorKind::kParse, [&] { engine.LoadCircuit({"x", "vx a 0 1 external", "r1 a 0 1k"}); });
  ExpectKind(ErrorKind::kParse, [&] { engine.LoadCircuit({"x", "ix a 0 {1} external", "r1 a 0 1k"}); });
  EXPECT_EQ(engine.crash_count(), 0);
  ExpectWorking(engine);
}

TEST(EngineErrors, OverLongCommandIsRefused) {
  Engine engine;
  engine.LoadCircuit(kDivider);
  std::string cmd = "echo " + std::string(Engine::kMaxCommandLength, 'x');
  ExpectKind(ErrorKind::kCommandTooLong, [&] { engine.Command(cmd); });
  // Exactly at the limit is accepted.
  engine.Command(("echo " + std::string(Engine::kMaxCommandLength - 5, 'y')));
  ExpectWorking(engine);
}

TEST(EngineErrors, UnknownCommand) {
  Engine engine;
  ExpectKind(ErrorKind::kParse, [&] { engine.Command("frobnicate 3"); });
  ExpectWorking(engine);
}

// Names handed to alter/altermod/alterparam never become command text: a
// `;`, backtick, newline or space in a name is refused before ngspice sees it,
// so `shell` never runs, and the circuit is unchanged.
TEST(EngineErrors, AlterRefusesCommandTextInNames) {
  const std::string marker = ::testing::TempDir() + "/seedsim_alter_injection_marker";
  std::remove(marker.c_str());
  Engine engine;
  engine.LoadCircuit(kDivider);
  for (const std::string& name : {"r1 = 2k; shell touch " + marker, "r1`touch " + marker + "`",
                                  std::string("r1\nshell touch ") + marker, std::string("r1 r2"),
                                  std::string(""), std::string("r1;quit")}) {
    ExpectKind(ErrorKind::kUsage, [&] { engine.Alter(name, 2e3); });
    ExpectKind(ErrorKind::kUsage, [&] { engine.Alter(name, "resistance", 2e3); });
    ExpectKind(ErrorKind::kUsage, [&] { engine.Alter("r1", name, 2e3); });
    ExpectKind(ErrorKind::kUsage, [&] { engine.AlterModel(name, "is", 1e-14); });
    ExpectKind(ErrorKind::kUsage, [&] { engine.AlterParam(name + " x", 1.0); });
  }
  ExpectKind(ErrorKind::kUsage, [&] { engine.Alter("r1", std::nan("")); });
  ExpectKind(ErrorKind::kUsage, [&] { engine.Alter("r1", INFINITY); });
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.75, 1e-12);  // nothing was altered
  std::FILE* f = std::fopen(marker.c_str(), "r");
  EXPECT_EQ(f, nullptr) << "a shell command ran";
  if (f) std::fclose(f);
  engine.Alter("r1", 3e3);  // a plain name still works: 3k / (3k + 3k)
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.5, 1e-12);
}

TEST(EngineErrors, WatchdogStopsARunawayAnalysis) {
  Engine::Options options;
  options.max_wall_s = 0.2;
  Engine engine(options);
  engine.LoadCircuit({"slow", "vx a 0 external", "r1 a b 1k", "c1 b 0 1n"});
  Waveform w;
  w.dt_s = 1e-6;
  w.values.assign(1000, 0.0);
  for (std::size_t i = 0; i < w.values.size(); ++i) w.values[i] = std::sin(double(i));
  engine.SetExternalSource("vx", w);
  // 100 s at a 10 ns maximum step: far beyond the 0.2 s budget.
  ExpectKind(ErrorKind::kTimeout, [&] { engine.Tran({1e-8, 100.0, 0.0, 1e-8}, {"v(b)"}); });
  ExpectWorking(engine);
}

TEST(Engine, CommaDecimalLocaleDoesNotBreakParsing) {
  // If a comma-decimal locale is installed, select it for the whole process;
  // the engine must still parse "1.5k" and report 0.6 exactly.
  const char* chosen = nullptr;
  for (const char* name : {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "C.UTF-8"})
    if ((chosen = std::setlocale(LC_NUMERIC, name))) break;
  Engine engine;
  engine.LoadCircuit({"loc", "v1 a 0 dc 1", "r1 a b 1.0k", "r2 b 0 1.5k"});
  EXPECT_NEAR(OpValue(engine, "v(b)"), 0.6, 1e-12);
  std::setlocale(LC_NUMERIC, "C");
  if (!chosen) GTEST_SKIP() << "no other locale installed";
}

TEST(Engine, PrivateCopiesRunConcurrentlyWithIdenticalResults) {
  // Each private copy of the library is an independent simulator: two
  // threads, each with its own engine, reproduce the serial results bit for bit.
  auto run = [](double r_ohm, std::vector<double>* out) {
    Engine engine;
    engine.LoadCircuit({"rc", "vx in 0 external", "r1 in out " + std::to_string(r_ohm), "c1 out 0 1u",
                        ".model dm d is=1e-14", "d1 out 0 dm"});
    Waveform w;
    w.dt_s = 1e-5;
    for (int i = 0; i <= 2000; ++i) w.values.push_back(std::sin(2 * std::numbers::pi * 200.0 * i * w.dt_s));
    engine.SetExternalSource("vx", w);
    out->clear();
    for (int k = 0; k < 10; ++k) {
      engine.Alter("r1", r_ohm * (1.0 + 0.01 * k));
      const auto v = engine.Tran({1e-5, 0.02}, {"v(out)"}).at("v(out)").real;
      out->insert(out->end(), v.begin(), v.end());
    }
  };
  std::vector<double> serial_a, serial_b, par_a, par_b;
  run(1000.0, &serial_a);
  run(2200.0, &serial_b);
  std::thread ta(run, 1000.0, &par_a), tb(run, 2200.0, &par_b);
  ta.join();
  tb.join();
  EXPECT_EQ(serial_a, par_a);
  EXPECT_EQ(serial_b, par_b);
  EXPECT_NE(serial_a, serial_b);
}

TEST(Engine, SharedLibraryModeAllowsOneEngine) {
  Engine::Options shared;
  shared.private_copy = false;
  Engine a(shared);
  ExpectKind(ErrorKind::kUsage, [&] { Engine b(shared); });
  ExpectWorking(a);
}

}  // namespace
}  // namespace seedsim::spice
