#include "progress/progress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

using namespace seedsim::progress;

TEST(Reporter, FirstAndFinalUpdatesAlwaysArriveAndThrottleHoldsTheRest) {
  std::vector<Update> seen;
  {
    Reporter::Options o;
    o.min_interval_s = 1e9;  // nothing between the first and the final update
    Reporter r([&](const Update& u) { seen.push_back(u); }, "job", 10, "items", o);
    for (int i = 0; i < 10; ++i) r.Advance();
  }  // destructor finishes
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].done, 0);
  EXPECT_FALSE(seen[0].finished);
  EXPECT_EQ(seen[1].done, 10);
  EXPECT_TRUE(seen[1].finished);
  EXPECT_EQ(seen[1].task, "job");
  EXPECT_EQ(seen[1].unit, "items");
}

TEST(Reporter, WithoutThrottleEveryStepIsReportedAndFinishOnce) {
  std::vector<double> done;
  Reporter::Options o;
  o.min_interval_s = 0;
  Reporter r([&](const Update& u) { done.push_back(u.done); }, "job", 3, "", o);
  r.Advance();
  r.Set(2.5);
  r.Finish();
  r.Finish();
  EXPECT_EQ(done, (std::vector<double>{0, 1, 2.5, 2.5}));
}

TEST(Reporter, CountsFromManyThreads) {
  Reporter r([](const Update&) {}, "job", 4000, "items");
  std::vector<std::thread> t;
  for (int k = 0; k < 4; ++k)
    t.emplace_back([&] {
      for (int i = 0; i < 1000; ++i) r.Advance();
    });
  for (auto& x : t) x.join();
  EXPECT_EQ(r.done(), 4000);
}

TEST(Update, RateAndEta) {
  Update u;
  u.done = 30;
  u.total = 120;
  u.elapsed_s = 60;
  EXPECT_DOUBLE_EQ(u.rate_per_s(), 0.5);
  EXPECT_DOUBLE_EQ(u.eta_s(), 180);
  EXPECT_DOUBLE_EQ(u.fraction(), 0.25);
  u.done = 0;
  EXPECT_LT(u.eta_s(), 0);  // unknown before anything is done
}

TEST(FormatDuration, Units) {
  EXPECT_EQ(FormatDuration(42.4), "42s");
  EXPECT_EQ(FormatDuration(185), "3m05s");
  EXPECT_EQ(FormatDuration(3720), "1h02m");
  EXPECT_EQ(FormatDuration(-1), "?");
}

namespace {
std::string Rendered(TextRenderer::Options o, const std::vector<Update>& updates) {
  std::FILE* f = std::tmpfile();
  o.stream = f;
  TextRenderer r(o);
  for (const auto& u : updates) r.Render(u);
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char buf[512];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}
Update At(double done, double elapsed, bool finished = false) {
  Update u;
  u.task = "calibrate";
  u.unit = "readings";
  u.total = 100;
  u.done = done;
  u.elapsed_s = elapsed;
  u.finished = finished;
  return u;
}
int Lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }
}  // namespace

TEST(TextRenderer, LinesModePrintsEveryFewSecondsWithPercentAndEta) {
  TextRenderer::Options o;
  o.terminal = 0;
  o.line_interval_s = 5;
  const std::string s = Rendered(o, {At(0, 0), At(1, 1), At(2, 2), At(10, 5.5), At(11, 6), At(20, 10.6),
                                     At(100, 39), At(100, 40, true)});
  EXPECT_EQ(Lines(s), 4) << s;  // t = 0, 5.5, 10.6 and the end
  EXPECT_NE(s.find("seedsim: calibrate: 10.0% (10/100 readings), 1.82 readings/s, elapsed 6s, ETA 50s"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("100.0% (100/100 readings)"), std::string::npos) << s;
  EXPECT_NE(s.find(", done"), std::string::npos) << s;
  EXPECT_EQ(s.find('\r'), std::string::npos);
}

TEST(TextRenderer, TerminalModeRedrawsOneBarInPlace) {
  TextRenderer::Options o;
  o.terminal = 1;
  o.bar_width = 10;
  const std::string s = Rendered(o, {At(0, 0), At(50, 10), At(100, 20, true)});
  EXPECT_EQ(Lines(s), 1) << s;  // only the final update ends the line
  EXPECT_EQ(std::count(s.begin(), s.end(), '\r'), 3);
  EXPECT_NE(s.find("calibrate [#####-----]  50.0% 50/100 readings  5 readings/s  ETA 10s"), std::string::npos) << s;
  EXPECT_NE(s.find("[##########] 100.0% 100/100 readings  5 readings/s  done in 20s"), std::string::npos) << s;
}

TEST(TextRenderer, LargeTotalsPrintWithoutExponent) {
  Update u = At(157.3, 2);
  u.total = 1663.7;
  u.unit = "ms simulated";
  EXPECT_NE(TextRenderer::LineText(u).find("(157/1664 ms simulated)"), std::string::npos) << TextRenderer::LineText(u);
}

TEST(TextRenderer, SlowItemsShowSecondsPerItem) {
  const std::string s = TextRenderer::LineText(At(2, 60));
  EXPECT_NE(s.find("30 s each"), std::string::npos) << s;
}

TEST(Reporter, ResumedWorkIsShownAtOnceButNotPartOfTheRate) {
  std::vector<Update> seen;
  Reporter::Options o;
  o.min_interval_s = 1e9;  // only the first and the final update pass
  o.done_before = 150;
  {
    Reporter r([&](const Update& u) { seen.push_back(u); }, "montecarlo", 200, "instruments", o);
    ASSERT_EQ(seen.size(), 1u);  // shown at once, with the work found done
    EXPECT_EQ(seen[0].done, 150);
    EXPECT_EQ(seen[0].done_before, 150);
    EXPECT_DOUBLE_EQ(seen[0].rate_per_s(), 0.0);  // nothing done by this run yet
    EXPECT_LT(seen[0].eta_s(), 0);
    r.Advance(10);
    EXPECT_EQ(r.done(), 160);
  }
  ASSERT_EQ(seen.size(), 2u);
  Update u = seen[1];
  EXPECT_EQ(u.done, 160);
  u.elapsed_s = 20;
  EXPECT_DOUBLE_EQ(u.rate_per_s(), 0.5);  // 10 in 20 s, not 160 in 20 s
  EXPECT_DOUBLE_EQ(u.eta_s(), 80);
}

namespace {
std::string WithMessage(int terminal) {
  std::FILE* f = std::tmpfile();
  TextRenderer::Options o;
  o.stream = f;
  o.terminal = terminal;
  o.bar_width = 10;
  TextRenderer r(o);
  r.Render(At(10, 1));
  r.Message("seedsim montecarlo: sample 7: worker lost; retrying");
  r.Render(At(20, 2));
  r.Message("second message");
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char buf[512];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}
}  // namespace

TEST(TextRenderer, MessagesEndTheBarLineFirst) {
  const std::string bar = WithMessage(1);
  // The bar's line is ended before the message, and the next update redraws the bar on a fresh line.
  EXPECT_EQ(bar.rfind("\rcalibrate [#", 0), 0u) << bar;
  const std::size_t msg = bar.find("\nseedsim montecarlo: sample 7: worker lost; retrying\n\rcalibrate [##");
  EXPECT_NE(msg, std::string::npos) << bar;
  EXPECT_NE(bar.find(" \nsecond message\n"), std::string::npos) << bar;
  EXPECT_EQ(Lines(bar), 4) << bar;
  // Plain lines: each update and message on its own line, no blank lines.
  const std::string lines = WithMessage(0);
  EXPECT_EQ(Lines(lines), 3) << lines;  // the first update, the two messages (the second update is throttled)
  EXPECT_EQ(lines.find("\n\n"), std::string::npos) << lines;
  EXPECT_NE(lines.find("\nseedsim montecarlo: sample 7"), std::string::npos) << lines;
}
