#include "scene/param_name.h"

#include <gtest/gtest.h>

#include <string>

#include "scene/scene.h"

namespace seedsim::scene {
namespace {

TEST(ParamName, AcceptsInstanceNamesOfTheBench) {
  for (const char* ok : {"rsens1", "Rsens2", "vbias1", "r.xchain.xdiff.r1", "c.xchain.xlpf.c1",
                         "v.xchain.xdiff.xu1.vos", "i.xchain.xdiff.xu1.ibp", "l1", "r_1"})
    EXPECT_EQ(ParamNameProblem(ok), "") << ok;
}

TEST(ParamName, RefusesAnythingThatIsNotAName) {
  for (const std::string bad :
       {std::string(""), std::string("r.xchain.xdiff.r1 = 20e3; shell touch F #"), std::string("r1`id`"),
        std::string("r1\nshell id"), std::string("r1;quit"), std::string("quit"), std::string("source"),
        std::string("shell"), std::string(" r1"), std::string("r1 "), std::string("r.xchain..r1"),
        std::string("r.xchain.xdiff."), std::string(".r1"), std::string("1r"), std::string("r.r1"),
        std::string("r.ychain.r1"), std::string("r.xchain.c1"), std::string("rx.xchain.r1"),
        std::string("d.xchain.xenv.d1"), std::string("r1$x"), std::string("r1'"), std::string("r1\""),
        std::string("r\xc3\xa9"), std::string(201, 'r'), std::string("r1\0x", 4)})
    EXPECT_NE(ParamNameProblem(bad), "") << Printable(bad);
}

TEST(ParamName, ProblemTextIsPrintable) {
  const std::string why = ParamNameProblem(std::string("r1\x1b[2J\n", 7));
  for (char c : why) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << why;
}

TEST(VectorName, PlainVectorNamesOnly) {
  for (const char* ok : {"v(out)", "V(out_diff)", "v(xchain.vref)", "i(vdd)", "out", "v(a,b)", "v(xchain.xdiff.xu1.n0)"})
    EXPECT_EQ(VectorNameProblem(ok), "") << ok;
  for (const char* bad : {"", "v(out); shell id", "v(out)`id`", "v(out) v(x)", "v()", "v(a,)", "i(a,b)", "all;quit",
                          "v(out\n)", "$x"})
    EXPECT_NE(VectorNameProblem(bad), "") << bad;
}

TEST(SceneName, IsANameNotAPath) {
  for (const char* ok : {"reading_11hz", "a.b-c", "x"}) EXPECT_EQ(SceneNameProblem(ok), "") << ok;
  for (const char* bad : {"", ".", "..", "../x", "/tmp/x", "a/b", "a\\b", "a b", "x\n"})
    EXPECT_NE(SceneNameProblem(bad), "") << bad;
}

TEST(SceneParams, BadNamesAndValuesNameFileLineAndKey) {
  try {
    ParseScene("[circuit.params]\n\"r.xchain.xdiff.r1\" = 1e3\n\"r1;shell id\" = 1\n", "s.toml");
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.key(), "circuit.params.r1;shell id");
  }
  try {
    ParseScene("[circuit.params]\n\"r.xchain.xdiff.r1\" = nan\n", "s.toml");
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos);
  }
  const Scene s = ParseScene("[circuit.params]\n\n\"r.xchain.xdiff.r1\" = 1e3\n", "s.toml");
  EXPECT_EQ(s.LineOf("circuit.params.r.xchain.xdiff.r1"), 3);
}

}  // namespace
}  // namespace seedsim::scene
