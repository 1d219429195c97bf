#include "spice/ngspice_version.h"

#include <gtest/gtest.h>

#include <regex>

#include "seedsim/version.h"

TEST(NgspiceVersion, ReportsTheLoadedLibrarysVersion) {
  const std::string v = seedsim::spice::NgspiceVersion();
  // libngspice answers "ngspice-39" for Debian 12's 39.3 package; the
  // build-time version (pkg-config) must have the same major number.
  EXPECT_TRUE(std::regex_match(v, std::regex(R"([0-9]+(\.[0-9]+)*)"))) << v;
  const std::string build = seedsim::kNgspiceBuildVersion;
  EXPECT_EQ(v.substr(0, v.find('.')), build.substr(0, build.find('.')));
  EXPECT_EQ(seedsim::spice::NgspiceVersion(), v);  // remembered
}

TEST(Version, ComesFromTheProjectVersion) {
  EXPECT_TRUE(std::regex_match(std::string(seedsim::kVersion), std::regex(R"([0-9]+\.[0-9]+\.[0-9]+)")));
  EXPECT_EQ(std::string(SEEDSIM_VERSION), seedsim::kVersion);
}
