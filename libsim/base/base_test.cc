#include <gtest/gtest.h>

#include <clocale>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/log.h"
#include "base/number_format.h"
#include "base/splitmix64.h"
#include "base/user_env.h"

namespace seedsim::base {
namespace {

std::string Printf(const char* fmt, int n, double v) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, n, v);
  return buf;
}

std::vector<double> Values() {
  std::vector<double> v = {0.0, -0.0, 1.0, -1.0, 0.1, 0.5, 2.5, 1e-5, 1e-4, 123456789.0, 1e15, 1e16, 1e17, 9.9999999e-5,
                           0.00012345, 3.14159265358979, 1e300, 1e-300, 4.9e-324, 999999.5, 0.95, 1.05, 2.675,
                           std::numeric_limits<double>::max(), std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()};
  std::uint64_t s = 1;
  for (int i = 0; i < 3000; ++i) {  // random magnitudes and random bit patterns
    s = SplitMix64(s);
    const double m = double(s >> 11) * 0x1.0p-53;
    v.push_back((i % 2 ? -1 : 1) * m * std::pow(10.0, int(s % 41) - 20));
    double bits;
    const std::uint64_t b = SplitMix64(s);
    static_assert(sizeof bits == sizeof b);
    std::memcpy(&bits, &b, sizeof b);
    if (std::isfinite(bits)) v.push_back(bits);
  }
  return v;
}

TEST(NumberFormat, SignificantIsPrintfG) {
  for (double x : Values())
    for (int d = 1; d <= 17; ++d) ASSERT_EQ(FormatSignificant(x, d), Printf("%.*g", d, x)) << x << " digits " << d;
}

TEST(NumberFormat, FixedIsPrintfF) {
  for (double x : Values()) {
    if (std::fabs(x) > 1e30) continue;
    for (int d : {0, 1, 2, 3, 4, 6, 9}) ASSERT_EQ(FormatFixed(x, d), Printf("%.*f", d, x)) << x << " decimals " << d;
  }
  EXPECT_EQ(FormatFixed(1e300, 2), Printf("%.*f", 2, 1e300));
}

TEST(NumberFormat, FormatNeverTruncates) {
  const std::string long_text(5000, 'x');
  EXPECT_EQ(Format("%s|%.3f|%d", long_text.c_str(), 2.5, 7), long_text + "|2.500|7");
  EXPECT_EQ(Format("%s", ""), "");
}

TEST(NumberFormat, IgnoresTheLocale) {
  const char* chosen = nullptr;
  for (const char* name : {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "fr_FR.utf8"})
    if ((chosen = std::setlocale(LC_NUMERIC, name))) break;
  if (!chosen) GTEST_SKIP() << "no locale with a comma decimal separator installed";
  const std::string sig = FormatSignificant(0.25, 3), fixed = FormatFixed(0.25, 2);
  std::setlocale(LC_NUMERIC, "C");
  EXPECT_EQ(sig, "0.25");
  EXPECT_EQ(fixed, "0.25");
}

TEST(NumberFormat, RejectsBadPrecision) {
  EXPECT_THROW(FormatSignificant(1.0, 0), std::invalid_argument);
  EXPECT_THROW(FormatSignificant(1.0, 18), std::invalid_argument);
  EXPECT_THROW(FormatFixed(1.0, -1), std::invalid_argument);
}

TEST(SplitMix64, ReferenceOutputs) {
  // The reference generator seeded with 0 (state += increment, then mix) starts
  // 0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4, 0x06c45d188009454f.
  std::uint64_t state = 0;
  const std::uint64_t want[] = {0xe220a8397b1dcdafull, 0x6e789e6aa1b965f4ull, 0x06c45d188009454full};
  for (std::uint64_t w : want) {
    EXPECT_EQ(SplitMix64(state), w);
    state += kSplitMix64Increment;
  }
  EXPECT_EQ(SplitMix64Mix(kSplitMix64Increment), want[0]);
  static_assert(SplitMix64(0) == 0xe220a8397b1dcdafull);
}

TEST(Log, DropsUntilASinkIsSetAndHonoursTheLevel) {
  std::vector<std::string> got;
  log::SetSink(nullptr);
  EXPECT_FALSE(log::Enabled(log::Level::kWarning));
  log::Warning("dropped");
  log::SetSink([&](log::Level l, const std::string& m) { got.push_back((l == log::Level::kDebug ? "D:" : "W:") + m); });
  EXPECT_TRUE(log::Enabled(log::Level::kWarning));
  EXPECT_FALSE(log::Enabled(log::Level::kDebug));
  log::Debug("not enabled");
  log::Warning("one");
  log::SetSink([&](log::Level l, const std::string& m) { got.push_back((l == log::Level::kDebug ? "D:" : "W:") + m); },
               log::Level::kDebug);
  log::Debug("two");
  log::SetSink(nullptr);
  log::Warning("dropped again");
  EXPECT_EQ(got, (std::vector<std::string>{"W:one", "D:two"}));
}

TEST(UserEnv, ReadsOnlyDocumentedSettings) {
  EXPECT_THROW(UserEnv("SEEDSIM_DEBUG_READING"), std::logic_error);
  EXPECT_THROW(UserEnv("PATH"), std::logic_error);
  ::setenv("SEEDSIM_CACHE_DIR", "/somewhere", 1);
  EXPECT_EQ(UserEnv("SEEDSIM_CACHE_DIR"), "/somewhere");
  ::unsetenv("SEEDSIM_CACHE_DIR");
  EXPECT_EQ(UserEnv("SEEDSIM_CACHE_DIR"), "");
}

}  // namespace
}  // namespace seedsim::base
