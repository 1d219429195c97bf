#include "circuit/data_dir.h"

#include <gtest/gtest.h>

#include <stdlib.h>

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

// A private folder holding netlists/, removed at the end.
struct DataFolder {
  fs::path dir;
  DataFolder() {
    std::string t = (fs::temp_directory_path() / "seedsim_data_dir_test.XXXXXX").string();
    dir = ::mkdtemp(t.data());
    fs::create_directory(dir / "netlists");
  }
  ~DataFolder() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

// The source tree this test was built from (the ctest environment names it).
fs::path SourceTree() { return fs::path(SEEDSIM_TEST_SOURCE_DIR); }

TEST(DataDir, InstallShareFolderComesFirstThenTheSourceTreeThenThePrefix) {
  const auto c = DataDirCandidates();
  ASSERT_EQ(c.size(), 3u);
  // The first candidate is relative to this test program: <build>/libsim/share/seedsim.
  const fs::path prog = fs::read_symlink("/proc/self/exe").parent_path();
  EXPECT_EQ(fs::path(c[0]), (prog.parent_path() / "share" / "seedsim").lexically_normal());
  // This program lives in the build tree, so the source tree is a candidate.
  EXPECT_EQ(fs::path(c[1]), SourceTree());
  EXPECT_TRUE(fs::is_directory(fs::path(c[1]) / "netlists")) << c[1];
  // Last, the configured install prefix.
  EXPECT_EQ(fs::path(c[2]).filename(), "seedsim");
}

TEST(DataDir, WithoutEnvironmentFallsBackToTheSourceTree) {
  EnvGuard g;
  ::unsetenv("SEEDSIM_DATA_DIR");
  // The test program lives in the build tree, which has no share/seedsim.
  const std::string d = DataDir();
  EXPECT_EQ(fs::path(d), SourceTree());
  EXPECT_TRUE(fs::exists(fs::path(d) / "netlists" / "chain_bench.cir"));
}

TEST(DataDir, PackageConfigFolderComesBeforeTheSourceTree) {
  EnvGuard g;
  ::unsetenv("SEEDSIM_DATA_DIR");
  DataFolder data;
  seedsim::circuit::SetPackageDataDir(data.dir.string());
  const auto c = DataDirCandidates();
  const std::string found = DataDir();
  seedsim::circuit::SetPackageDataDir("");
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(fs::path(c[1]), data.dir);
  EXPECT_EQ(fs::path(c[2]), SourceTree());
  EXPECT_EQ(fs::path(found), data.dir);
  EXPECT_EQ(fs::path(DataDir()), SourceTree());  // cleared again
}

TEST(DataDir, EmptyEnvironmentIsIgnored) {
  EnvGuard g;
  ::setenv("SEEDSIM_DATA_DIR", "", 1);
  EXPECT_EQ(fs::path(DataDir()), SourceTree());
}
