// Linked into every gtest executable (seedsim_test in CMakeLists.txt): the
// cache key file (dem/cache_auth.h) lives in a private temporary folder for
// the run, never in the user's ~/.config/seedsim, and is removed at the end.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

class CacheKeyEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    std::string tmpl = (std::filesystem::temp_directory_path() / "seedsim-test-key.XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) FAIL() << "cannot create a private folder for the cache key";
    dir_ = tmpl;
    ::setenv("SEEDSIM_CACHE_KEY", (dir_ + "/cache.key").c_str(), 1);
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
  }

 private:
  std::string dir_;
};

[[maybe_unused]] ::testing::Environment* const kCacheKeyEnvironment =
    ::testing::AddGlobalTestEnvironment(new CacheKeyEnvironment);

}  // namespace
