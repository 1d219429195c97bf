#include "circuit/data_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace fs = std::filesystem;
using seedsim::circuit::DataDir;
using seedsim::circuit::DataDirCandidates;
using seedsim::circuit::DataPath;

namespace {
// Restores $SEEDSIM_DATA_DIR when a test is done.
struct EnvGuard {
  std::string saved;
  bool had;
  EnvGuard() {
    const char* v = std::getenv("SEEDSIM_DATA_DIR");
    had = v != nullptr;
    if (had) saved = v;
  }
  ~EnvGuard() {
    if (had) ::setenv("SEEDSIM_DATA_DIR", saved.c_str(), 1);
    else ::unsetenv("SEEDSIM_DATA_DIR");
  }
};
}  // namespace

TEST(DataDir, EnvironmentWins) {
  EnvGuard g;
  ::setenv("SEEDSIM_DATA_DIR", "/nonexistent/seedsim-data", 1);
  EXPECT_EQ(DataDir(), "/nonexistent/seedsim-data");
  EXPECT_EQ(DataPath("netlists/chain.cir"), "/nonexistent/seedsim-data/netlists/chain.cir");
  EXPECT_EQ(DataPath("/abs/file.cir"), "/abs/file.cir");
}

TEST(DataDir, InstallShareFolderComesBeforeTheSourceTree) {
  const auto c = DataDirCandidates();
  ASSERT_EQ(c.size(), 3u);
  // The first candidate is relative to this test program: <build>/libsim/share/seedsim.
  const fs::path prog = fs::read_symlink("/proc/self/exe").parent_path();
  EXPECT_EQ(fs::path(c[0]), (prog.parent_path() / "share" / "seedsim").lexically_normal());
  EXPECT_TRUE(fs::is_directory(fs::path(c[1]) / "netlists")) << c[1];  // the source tree
}

TEST(DataDir, WithoutEnvironmentFallsBackToTheSourceTree) {
  EnvGuard g;
  ::unsetenv("SEEDSIM_DATA_DIR");
  // The test program lives in the build tree, which has no share/seedsim.
  const std::string d = DataDir();
  EXPECT_EQ(d, DataDirCandidates()[1]);
  EXPECT_TRUE(fs::exists(fs::path(d) / "netlists" / "chain_bench.cir"));
}
