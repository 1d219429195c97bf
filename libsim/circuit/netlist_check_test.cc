#include "circuit/netlist_check.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "circuit/chain.h"
#include "circuit/data_dir.h"

namespace seedsim::circuit {
namespace {

namespace fs = std::filesystem;

class NetlistCheck : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string t = (fs::path(::testing::TempDir()) / "seedsim-netlist-check-XXXXXX").string();
    ASSERT_NE(::mkdtemp(t.data()), nullptr);  // private: no fixed name to collide with or pre-plant
    root_ = t;
    fs::create_directories(root_ / "sub");
  }
  void TearDown() override { fs::remove_all(root_); }
  void Write(const std::string& rel, const std::string& text) { std::ofstream(root_ / rel) << text; }
  std::string Problem(const std::string& value) {
    try {
      CheckNetlist(value, {(root_ / "sub").string()});
      return "";
    } catch (const NetlistProblem& e) {
      return e.what();
    }
  }
  fs::path root_;
};

TEST_F(NetlistCheck, TheProjectBenchPasses) {
  const CheckedNetlist c = CheckSceneNetlist("netlists/chain_bench.cir", "scenes/x.toml");
  EXPECT_TRUE(fs::path(c.path).is_absolute());
  EXPECT_GE(c.files.size(), 8u);  // bench, chain, five stages, two model libraries
  EXPECT_GT(c.lines.size(), 50u);  // what ngspice gets: the expanded, vetted circuit
}

// A scene's bench reaches ngspice only as the checked lines: a "*#" command
// in it never runs, and the chain built from them works.
TEST_F(NetlistCheck, ASceneBenchReachesNgspiceOnlyAsVettedLines) {
  const std::string marker = (root_ / "MARKER").string();
  Write("sub/b.cir", "bench\n*# shell touch " + marker + "\n.include " + DataPath("netlists/chain.cir") +
                         "\nVsens1 s1 0 external\nVsens2 s2 0 external\nVbias1 s1b s1 dc 2.5\n"
                         "Vbias2 s2b s2 dc 2.5\nRsens1 s1b in1 1k\nRsens2 s2b in2 1k\nVdd vdd 0 dc 5\n"
                         "Xchain in1 in2 vdd out_diff out_lpf out_bias out_env out chain\n");
  const CheckedNetlist c = CheckNetlist("b.cir", {(root_ / "sub").string(), DataDir()});
  Chain::Options o;
  o.bench_netlist = c.path;
  o.bench_lines = c.lines;
  Chain chain(o);
  chain.engine().Command("listing e");
  EXPECT_FALSE(fs::exists(marker));
}

// circuit.params naming an EXTERNAL source: refused (kUsage), not a SIGSEGV.
TEST_F(NetlistCheck, AlteringASensorSourceIsRefused) {
  Chain chain;
  try {
    chain.SetParams({{"vsens1", 1.0}});
    ADD_FAILURE() << "vsens1 altered";
  } catch (const spice::SpiceError& e) {
    EXPECT_EQ(e.kind(), spice::ErrorKind::kUsage) << e.what();
  }
  chain.SetParams({{"rsens1", 1e3}});
}

TEST_F(NetlistCheck, StaysInsideTheAllowedFolders) {
  Write("outside.cir", "t\nr1 a 0 1k\n");
  Write("sub/ok.cir", "t\nr1 a 0 1k\n");
  EXPECT_EQ(Problem("ok.cir"), "");
  EXPECT_NE(Problem("../outside.cir").find("outside the allowed folders"), std::string::npos);
  EXPECT_NE(Problem((root_ / "outside.cir").string()).find("outside the allowed folders"), std::string::npos);
  EXPECT_NE(Problem("/etc/passwd").find("outside"), std::string::npos);
  fs::create_symlink(root_ / "outside.cir", root_ / "sub/link.cir");
  EXPECT_NE(Problem("link.cir").find("outside"), std::string::npos);
  EXPECT_NE(Problem("missing.cir").find("not found"), std::string::npos);
}

TEST_F(NetlistCheck, OnlyRegularFilesWithinTheSizeCap) {
  ASSERT_EQ(::mkfifo((root_ / "sub/fifo.cir").c_str(), 0600), 0);
  EXPECT_NE(Problem("fifo.cir").find("not a regular file"), std::string::npos);
  fs::create_directories(root_ / "sub/dir.cir");
  EXPECT_NE(Problem("dir.cir").find("not a regular file"), std::string::npos);
  Write("sub/big.cir", "t\n" + std::string(kMaxNetlistBytes, '*') + "\n");
  EXPECT_NE(Problem("big.cir").find("limit"), std::string::npos);
}

TEST_F(NetlistCheck, CircuitsOnly) {
  Write("sub/a.cir", "t\nr1 a 0 1k\n.control\nshell id\n.endc\n.end\n");
  EXPECT_NE(Problem("a.cir").find("a.cir:3: '.control'"), std::string::npos) << Problem("a.cir");
  Write("sub/b.cir", "t\n  SOURCE /tmp/x\n");
  EXPECT_NE(Problem("b.cir").find("b.cir:2: 'source'"), std::string::npos);
  Write("sub/c.cir", "*ng_script\nshell id\n");
  EXPECT_NE(Problem("c.cir").find("ng_script"), std::string::npos);
  Write("sub/d.cir", "t\nr1 a 0 {`id`}\n");
  EXPECT_NE(Problem("d.cir").find("backtick"), std::string::npos);
  Write("sub/e.cir", "t\n* a comment may say `alter` or .control\nr1 a 0 1k\n");
  EXPECT_EQ(Problem("e.cir"), "");
}

TEST_F(NetlistCheck, IncludesFollowTheSameRulesAndForeignLinesAreNeverQuoted) {
  Write("outside.lib", "secret-line-xyz\n");
  Write("sub/inc.cir", "t\n.include ../outside.lib\n");
  const std::string p = Problem("inc.cir");
  EXPECT_NE(p.find("inc.cir:2: included file"), std::string::npos) << p;
  EXPECT_EQ(p.find("secret-line-xyz"), std::string::npos) << p;
  Write("sub/inner.lib", ".lib typ\n.control\n.endl\n");
  Write("sub/inc2.cir", "t\n.lib 'inner.lib' typ\n");
  EXPECT_NE(Problem("inc2.cir").find("inner.lib:2: '.control'"), std::string::npos) << Problem("inc2.cir");
  Write("sub/loop.cir", "t\n.include loop.cir\nr1 a 0 1k\n");
  EXPECT_NE(Problem("loop.cir").find("include cycle"), std::string::npos);
  Write("sub/x.lib", "r2 b 0 1k\n");
  Write("sub/diamond.cir", "t\n.include x.lib\n.include x.lib\n");
  EXPECT_EQ(Problem("diamond.cir"), "");
}

}  // namespace
}  // namespace seedsim::circuit
