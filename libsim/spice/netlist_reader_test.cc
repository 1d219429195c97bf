// ctest label `security`: ngspice reads only what seedsim vetted (issue 25,
// items 1 and 5). One test per hole found on 92b31b1, plus the rules the
// reader follows (comments, continuations, .lib sections) and the shipped
// netlists loading unchanged.
#include "spice/netlist_reader.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "spice/engine.h"

namespace seedsim::spice {
namespace {

namespace fs = std::filesystem;

// A private temporary folder (mkdtemp), removed with everything in it.
class TempFolder {
 public:
  TempFolder() {
    std::string t = (fs::path(::testing::TempDir()) / "seedsim-netlist-reader-XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed");
    path_ = t;
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

fs::path DataDir() {
  const char* d = std::getenv("SEEDSIM_DATA_DIR");
  return d && *d ? fs::path(d) : fs::path(SEEDSIM_TEST_DATA_DIR);
}

class NetlistReader : public ::testing::Test {
 protected:
  void SetUp() override { fs::create_directories(dir() / "sub"); }
  fs::path dir() const { return tmp_.path(); }
  std::string Marker() const { return (dir() / "MARKER").string(); }
  void Write(const std::string& rel, const std::string& text) { std::ofstream(dir() / rel) << text; }
  ExpandedNetlist Expand(const std::string& value) { return ExpandNetlist(value, {(dir() / "sub").string()}); }
  std::string Problem(const std::string& value) {
    try {
      Expand(value);
      return "";
    } catch (const NetlistProblem& e) {
      return e.what();
    }
  }
  static bool AnyLineContains(const std::vector<std::string>& lines, const std::string& text) {
    for (const auto& l : lines)
      if (l.find(text) != std::string::npos) return true;
    return false;
  }
  TempFolder tmp_;
};

// --- the holes of issue 25 ----------------------------------------------------

TEST_F(NetlistReader, StarHashCommandInTheBenchNeverRuns) {
  Write("sub/b.cir", "bench\n*# shell touch " + Marker() + "\nv1 a 0 dc 1\nr1 a 0 1k\n.end\n");
  const ExpandedNetlist n = Expand("b.cir");
  EXPECT_EQ(n.lines, (std::vector<std::string>{"seedsim: bench", "v1 a 0 dc 1", "r1 a 0 1k"}));
  Engine engine;
  engine.LoadCircuitFile((dir() / "sub/b.cir").string());
  engine.Op();
  EXPECT_FALSE(fs::exists(Marker()));
}

TEST_F(NetlistReader, StarHashCommandInAnIncludeNeverRuns) {
  Write("sub/inc.lib", "* a library\n  *# shell touch " + Marker() + "\nr2 a 0 1k\n");
  Write("sub/b.cir", "bench\nv1 a 0 dc 1\n.include inc.lib\n");
  const ExpandedNetlist n = Expand("b.cir");
  EXPECT_FALSE(AnyLineContains(n.lines, "shell"));
  EXPECT_EQ(n.files.size(), 2u);
  Engine engine;
  engine.LoadCircuitFile((dir() / "sub/b.cir").string());
  engine.Op();
  EXPECT_FALSE(fs::exists(Marker()));
}

TEST_F(NetlistReader, IncPrefixedWordsAreRefused) {
  Write("sub/evil.inc", ".control\nshell touch " + Marker() + "\n.endc\n");
  Write("sub/b.cir", "bench\nr1 a 0 1k\n.incx evil.inc\n");
  EXPECT_NE(Problem("b.cir").find("b.cir:3: '.incx' is read by ngspice as an include"), std::string::npos)
      << Problem("b.cir");
  Write("sub/c.cir", "bench\n.incfoo /etc/passwd\n");
  const std::string p = Problem("c.cir");
  EXPECT_NE(p.find("c.cir:2: '.incfoo'"), std::string::npos) << p;
  EXPECT_EQ(p.find("root:"), std::string::npos) << p;
  EXPECT_FALSE(fs::exists(Marker()));
}

TEST_F(NetlistReader, LibPrefixedWordsAreRefused) {
  Write("sub/evil.lib", ".control\nshell touch " + Marker() + "\n.endc\n");
  Write("sub/b.cir", "bench\n.libx evil.lib\n");
  EXPECT_NE(Problem("b.cir").find("b.cir:2: '.libx' is read by ngspice as an include"), std::string::npos)
      << Problem("b.cir");
  Write("sub/c.cir", "bench\n.library evil.lib typ\n");
  EXPECT_NE(Problem("c.cir").find("'.library'"), std::string::npos);
}

TEST_F(NetlistReader, HomeFolderIncludeIsRefused) {
  Write("sub/inner.cir", ".include ~/.seedsim-netlist-reader-test.lib\n");
  Write("sub/b.cir", "bench\n.include inner.cir\n");
  const std::string p = Problem("b.cir");
  EXPECT_NE(p.find("inner.cir:1: included file '~/.seedsim-netlist-reader-test.lib': paths starting with '~'"),
            std::string::npos)
      << p;
  EXPECT_NE(Problem("~/x.cir").find("'~'"), std::string::npos);
}

TEST_F(NetlistReader, SpiceinitInTheWorkingFolderNeverRuns) {
  Write(".spiceinit", "shell touch " + Marker() + "\necho PLANTED\n");
  const fs::path before = fs::current_path();
  fs::current_path(dir());
  bool planted_echo = false;
  try {
    Engine engine;
    for (const auto& l : engine.last_log()) planted_echo = planted_echo || l.find("PLANTED") != std::string::npos;
    engine.LoadCircuit({"t", "v1 a 0 dc 1", "r1 a 0 1k"});
    engine.Op();
    Engine::Options shared;
    shared.private_copy = false;
    Engine system_library(shared);
  } catch (...) {
    fs::current_path(before);
    throw;
  }
  fs::current_path(before);
  EXPECT_FALSE(planted_echo);
  EXPECT_FALSE(fs::exists(Marker()));
}

TEST_F(NetlistReader, LibraryCopiesDoNotFollowPlantedPaths) {
  // 92b31b1 copied the library to $TMPDIR/seedsim-ngspice-<pid>-<n>: a symlink
  // planted there made seedsim write into (and dlopen from) the victim folder.
  fs::create_directories(dir() / "victim");
  for (int n = 0; n < 16; ++n)
    fs::create_directory_symlink(dir() / "victim",
                                 dir() / ("seedsim-ngspice-" + std::to_string(::getpid()) + "-" + std::to_string(n)));
  const char* old = std::getenv("TMPDIR");
  const std::string saved = old ? old : "";
  ::setenv("TMPDIR", dir().c_str(), 1);
  {
    Engine a, b;
    a.LoadCircuit({"t", "v1 a 0 dc 1", "r1 a 0 1k"});
    a.Op();
  }
  if (old) ::setenv("TMPDIR", saved.c_str(), 1);
  else ::unsetenv("TMPDIR");
  EXPECT_TRUE(fs::is_empty(dir() / "victim"));
  // Nothing of the engines' private folders is left behind.
  for (const auto& e : fs::directory_iterator(dir()))
    EXPECT_TRUE(e.is_symlink() || e.path().filename() == "victim" || e.path().filename() == "sub") << e.path();
}

TEST_F(NetlistReader, XspiceFilesourceIsRefused) {
  Write("sub/b.cir", "bench\na1 %v([out]) src\n.model src filesource (file=\"/etc/passwd\")\nr1 out 0 1k\n");
  EXPECT_NE(Problem("b.cir").find("b.cir:2: XSPICE code-model devices"), std::string::npos) << Problem("b.cir");
  Write("sub/m.cir", "bench\n.model src filesource (file=\"/etc/passwd\")\n");
  EXPECT_NE(Problem("m.cir").find("m.cir:2: model type 'filesource' is not accepted"), std::string::npos)
      << Problem("m.cir");
}

TEST_F(NetlistReader, AlteringAnExternalSourceIsRefusedNotACrash) {
  Engine engine;
  engine.LoadCircuit({"t", "Vsens1 a 0 external", "r1 a 0 1k"});
  for (int form = 0; form < 2; ++form) {
    try {
      if (form == 0) engine.Alter("vsens1", 1.0);
      else engine.Alter("VSENS1", "dc", 1.0);
      ADD_FAILURE() << "alter of an EXTERNAL source accepted";
    } catch (const SpiceError& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kUsage);
      EXPECT_NE(std::string(e.what()).find("EXTERNAL source"), std::string::npos) << e.what();
    }
  }
  engine.Alter("r1", 2e3);  // other devices stay alterable
  EXPECT_EQ(ExternalSourceNames({"t", "vsens1 a 0 external", "vx a b", "+ external", "r1 a b 1k"}),
            (std::vector<std::string>{"vsens1", "vx"}));
}

TEST_F(NetlistReader, RecursiveFunctionsAreRefused) {
  Write("sub/a.cir", "bench\n.func f(x) {f(x)+1}\nr1 a 0 {f(2)}\n");
  EXPECT_NE(Problem("a.cir").find("a.cir:2: function 'f' calls itself (f -> f)"), std::string::npos)
      << Problem("a.cir");
  Write("sub/g.lib", ".func g(x) = {h(x)*2}\n");
  Write("sub/b.cir", "bench\n.include g.lib\n.param h(y) = {1 + g (y)}\nr1 a 0 1k\n");
  EXPECT_NE(Problem("b.cir").find("calls itself"), std::string::npos) << Problem("b.cir");
  Write("sub/c.cir", "bench\n.func sq(x) {x*x}\n.func q(x) {sq(x)+sq(2)}\n.param p=3\nr1 a 0 {q(p)}\n");
  EXPECT_EQ(Problem("c.cir"), "");
}

// Found by tests/fuzz (fuzz_netlist_reader's engine, the storm): a value
// between the nodes and "external" crashes libngspice 39.3 on load (exit
// 139), with or without "dc", as a number or a {parameter}, for V and I.
TEST_F(NetlistReader, ExternalSourceWithAValueIsRefusedNotACrash) {
  for (const std::string line : {"vx a 0 1 external", "vx a 0 dc 1 external", "vx a 0 {1} external",
                                 "ix a 0 1 external", "VX a 0 dc=1 EXTERNAL", "vx a 0 1,external"}) {
    Write("sub/a.cir", "bench\n" + line + "\nr1 a 0 1k\n");
    EXPECT_NE(Problem("a.cir").find("a.cir:2: an EXTERNAL source is written 'Vname n+ n- external'"),
              std::string::npos)
        << line << ": " << Problem("a.cir");
    EXPECT_NE(ExternalSourceProblem(line), "") << line;
  }
  Write("sub/c.cir", "bench\nvx a 0 1\n+ external\nr1 a 0 1k\n");  // one logical line
  EXPECT_NE(Problem("c.cir").find("a value before 'external'"), std::string::npos) << Problem("c.cir");
  for (const std::string line : {"vx a 0 external", "Vsens1 s1 0 EXTERNAL", "vx a 0 external ac 1", "r1 a external 1k",
                                 "vexternal a 0 1"})
    EXPECT_EQ(ExternalSourceProblem(line), "") << line;
  // Engine::Alter's refusal also covers the "@vx[dc]" form.
  Engine engine;
  engine.LoadCircuit({"t", "vx a 0 external", "r1 a 0 1k"});
  try {
    engine.Alter("@vx[dc]", 1.0);
    ADD_FAILURE() << "alter @vx[dc] accepted";
  } catch (const SpiceError& e) {
    EXPECT_NE(std::string(e.what()).find("EXTERNAL source"), std::string::npos) << e.what();
  }
}

// --- the reader's rules ---------------------------------------------------------

TEST_F(NetlistReader, CommentsAndContinuationsAsNgspiceReadsThem) {
  Write("sub/b.cir",
        "my bench\n"
        "r1 a 0 1k ; a resistor\n"
        "  * indented comment\n"
        "r2 a 0 2k $ comment\n"
        "r3 a 0 3k // comment\n"
        "; only a comment\n"
        ".subckt s a b params: r=1k\n"
        "* between the line and its continuation\n"
        "+ c=1n ; here too\n"
        "r1 a b {r}\n"
        ".ends s\n"
        "v1 a 0 dc 1\n"
        ".end\n"
        ".control\nshell id\n.endc\n");
  const ExpandedNetlist n = Expand("b.cir");
  EXPECT_EQ(n.lines, (std::vector<std::string>{"seedsim: my bench", "r1 a 0 1k", "r2 a 0 2k", "r3 a 0 3k",
                                               ".subckt s a b params: r=1k", "+ c=1n", "r1 a b {r}", ".ends s",
                                               "v1 a 0 dc 1"}));
}

TEST_F(NetlistReader, OnlyWhitelistedCards) {
  const std::vector<std::pair<std::string, std::string>> refused = {
      {".control", "'.control' blocks"},       {"shell id", "'shell' is a simulator command"},
      {".measure tran x avg v(a)", "'.measure'"}, {".tran 1u 1m", "'.tran'"},
      {".options savecurrents", "option 'savecurrents'"}, {".options reltol=`id`", "backtick"},
      {"n1 a b m", "'N' devices"},             {"@x", "not a circuit line"},
      {"+ r=1", "continuation line"},          {".lib typ", "section definition"},
      {"r1 a b 1k \\\\", "'\\\\'"},            {".model q1 numos", "model type 'numos'"},
      {"r1 a b \xc2\xb5", "non-ASCII"},
      // Names ngspice reads differently from us (fuzz finding: 't*"' listed as 't*').
      {"t*\" h(s d+../models/s", "element name"}, {"r'1 a b 1k", "element name"},
      {"r1,r2 a b 1k", "element name"}};
  for (const auto& [line, message] : refused) {
    Write("sub/x.cir", "bench\n" + line + "\n");
    EXPECT_NE(Problem("x.cir").find("x.cir:2: "), std::string::npos) << line << ": " << Problem("x.cir");
    EXPECT_NE(Problem("x.cir").find(message), std::string::npos) << line << ": " << Problem("x.cir");
  }
  Write("sub/ok.cir", "bench\n.options reltol = 1e-4 method=gear\n.global vdd\n.ic v(a)=1\n.temp 27\n"
                      ".title new title\n.param k=2\nv1 a 0 dc 1\n");
  EXPECT_EQ(Expand("ok.cir").lines.front(), "seedsim: new title");
}

TEST_F(NetlistReader, LibrarySectionsAreExpanded) {
  Write("sub/m.lib", "* models\n.lib fast\nr1 a 0 1k\n.endl\n.lib typ\nr2 a 0 2k\n.lib m.lib fast\n.endl typ\n");
  Write("sub/b.cir", "bench\n.lib 'm.lib' typ\n");
  EXPECT_EQ(Expand("b.cir").lines, (std::vector<std::string>{"seedsim: bench", "r2 a 0 2k", "r1 a 0 1k"}));
  Write("sub/c.cir", "bench\n.lib m.lib slow\n");
  EXPECT_NE(Problem("c.cir").find("has no section 'slow'"), std::string::npos) << Problem("c.cir");
  Write("sub/d.lib", ".lib typ\n.control\n.endl\n");
  Write("sub/d.cir", "bench\n.lib d.lib typ\n");
  EXPECT_NE(Problem("d.cir").find("d.lib:2: '.control'"), std::string::npos) << Problem("d.cir");
}

// --- the shipped netlists -------------------------------------------------------

TEST_F(NetlistReader, ShippedNetlistsPassAndLoadTheSameCircuit) {
  const fs::path data = DataDir();
  const ExpandedNetlist n = ExpandNetlist("netlists/chain_bench.cir", {data.string()});
  EXPECT_EQ(n.files.size(), 9u);  // bench, chain, five stages, two model libraries
  for (const auto& l : n.lines) EXPECT_TRUE(l[0] != '*' && l[0] != '@') << l;
  // Every shipped file passes on its own (included from a one-line bench).
  for (const char* folder : {"netlists", "models"})
    for (const auto& e : fs::directory_iterator(data / folder)) {
      if (e.path().extension() != ".cir" && e.path().extension() != ".lib") continue;
      Write("sub/one.cir", "bench\n.include " + e.path().string() + "\n");
      EXPECT_NO_THROW(ExpandNetlist("one.cir", {(dir() / "sub").string(), data.string()})) << e.path();
    }
  // The expanded circuit and the one ngspice reads from the files itself
  // (trusted, as 92b31b1 did) give the same operating point.
  auto op = [&](const std::vector<std::string>& lines) {
    Engine engine;
    engine.LoadCircuit(lines);
    engine.SetExternalSource("vsens1", Waveform{0.0, 1.0, {0.0, 0.0}});
    engine.SetExternalSource("vsens2", Waveform{0.0, 1.0, {0.0, 0.0}});
    return engine.Op().at("v(out)").real.at(0);
  };
  std::vector<std::string> by_ngspice;
  std::ifstream bench(data / "netlists/chain_bench.cir");
  for (std::string l; std::getline(bench, l);)
    by_ngspice.push_back(l == ".include chain.cir" ? ".include " + (data / "netlists/chain.cir").string() : l);
  EXPECT_EQ(op(n.lines), op(by_ngspice));
}

}  // namespace
}  // namespace seedsim::spice
