// End-to-end tests of the worst-case corners and of --ci-width on the real
// pipeline (reduced force model, libngspice), scene
// libsim/montecarlo/testdata/small.toml (3 readings per sample):
// the simulated worst-case corner is at least as bad as every sampled
// instrument and is a feasible draw (the reel shared by its parts); the
// --ci-width stop is the same block for 1 and 2 workers, and a resume.
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "montecarlo/tolerance.h"
#include "montecarlo/worst_case.h"
#include "testing/private_temp.h"

namespace {

namespace fs = std::filesystem;
namespace mc = seedsim::montecarlo;

const std::string kBin = SEEDSIM_BIN;
const std::string kScene = std::string(SEEDSIM_SOURCE_DIR) + "/libsim/montecarlo/testdata/small.toml";

using seedsim::testutil::PrivateTemp;

fs::path TempDir(const std::string& name) {
  const fs::path d = PrivateTemp() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs a shell command (arguments are our own paths, no user text); returns the exit status.
int Sh(const std::string& cmd) {
  const int rc = std::system((cmd + " 2>>" + (PrivateTemp() / "commands.log").string()).c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A CSV file as rows of column name -> text.
std::vector<std::map<std::string, std::string>> Csv(const fs::path& p) {
  std::stringstream in(Read(p));
  std::vector<std::string> head;
  std::vector<std::map<std::string, std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    if (head.empty()) {
      head = f;
      continue;
    }
    std::map<std::string, std::string> r;
    for (std::size_t i = 0; i < head.size() && i < f.size(); ++i) r[head[i]] = f[i];
    rows.push_back(r);
  }
  return rows;
}

double Num(const std::map<std::string, std::string>& r, const std::string& k) {
  const auto it = r.find(k);
  return it == r.end() || it->second.empty() ? NAN : std::stod(it->second);
}

}  // namespace

TEST(MonteCarloWorstCase, SimulatedCornerIsAtLeastAsBadAsEverySampleAndFeasible) {
  const fs::path d = TempDir("worst");
  ASSERT_EQ(Sh(kBin + " montecarlo " + kScene + " --samples 16 --seed 5 --jobs 2 --out " + d.string()), 0);
  double sampled_max = 0;
  for (const auto& r : Csv(d / "samples.csv")) {
    ASSERT_EQ(r.at("status"), "ok");
    sampled_max = std::max(sampled_max, Num(r, "worst_nominal_pct"));
  }
  const mc::MonteCarloPlan plan = mc::LoadMonteCarloPlan(kScene);
  const auto rows = Csv(d / "worst_case.csv");
  ASSERT_FALSE(rows.empty());
  double simulated_max = -1;
  int simulated = 0;
  for (const auto& r : rows) {
    // Every candidate is inside the box, the reel one deviation for its parts.
    const double t_lot = Num(r, "t_lot_reel_of_limit"), t_rf = Num(r, "t_r.xchain.xbias.rf_of_limit");
    ASSERT_LE(std::fabs(t_lot), 1.0);
    ASSERT_LE(std::fabs(t_rf), 1.0);
    const double rf = Num(r, "r.xchain.xbias.rf_ohm");
    EXPECT_NEAR(rf, 180e3 * (1 + 0.003 * t_lot + 0.007 * t_rf), 1e-6);
    if (r.at("simulated") != "yes") continue;
    ++simulated;
    ASSERT_EQ(r.at("status"), "ok");
    EXPECT_EQ(r.at("within_spec"), Num(r, "simulated_worst_pct") <= plan.spec_pct ? "yes" : "no");
    if (r.at("mode") != "nominal") continue;
    simulated_max = std::max(simulated_max, Num(r, "simulated_worst_pct"));
    // The surrogate's prediction holds when simulated (within 3 of its leave-one-out errors).
    EXPECT_LE(std::fabs(Num(r, "simulated_err_pct") - Num(r, "predicted_err_pct")), 3 * Num(r, "surrogate_rms_loo_pct"));
  }
  EXPECT_GE(simulated, 1);
  // Through the nominal tables the tolerances set the error: the corner beats every sample.
  EXPECT_GE(simulated_max, sampled_max);
  const std::string md = Read(d / "report.md");
  EXPECT_NE(md.find("## Worst case by optimisation"), std::string::npos);
  EXPECT_NE(md.find("## Yield against spec"), std::string::npos);
  EXPECT_TRUE(fs::exists(d / "yield_vs_spec.csv"));
}

TEST(MonteCarloWorstCase, CiWidthStopsAtTheSameBlockForOneAndTwoWorkers) {
  const fs::path d = TempDir("ciwidth");
  const std::string common = kBin + " montecarlo " + kScene + " --samples 40 --seed 5 --ci-width 30 --ci-block 5";
  ASSERT_EQ(Sh(common + " --jobs 1 --out " + (d / "j1").string()), 0);
  ASSERT_EQ(Sh(common + " --jobs 2 --out " + (d / "j2").string()), 0);
  EXPECT_EQ(Read(d / "j1" / "samples.csv"), Read(d / "j2" / "samples.csv"));
  EXPECT_EQ(Read(d / "j1" / "yield_vs_spec.csv"), Read(d / "j2" / "yield_vs_spec.csv"));
  const auto rows = Csv(d / "j1" / "samples.csv");
  const std::size_t n = rows.size();
  ASSERT_GT(n, 0u);
  EXPECT_LT(n, 40u);      // stopped before the maximum
  EXPECT_EQ(n % 5, 0u);   // at a block boundary
  // The rule: every mode narrow enough at n, some mode not at the block before.
  auto widths_at = [&](std::size_t k) {
    std::vector<double> w;
    for (const char* m : {"worst_nominal_pct", "worst_factory_pct"}) {
      std::uint64_t pass = 0;
      for (std::size_t i = 0; i < k; ++i)
        pass += rows[i].at("status") == "ok" && Num(rows[i], m) <= 3.5 ? 1 : 0;
      w.push_back(mc::WilsonWidthPct(pass, k));
    }
    return w;
  };
  for (double w : widths_at(n)) EXPECT_LE(w, 30.0);
  if (n > 5) {
    const auto before = widths_at(n - 5);
    EXPECT_GT(*std::max_element(before.begin(), before.end()), 30.0);
  }
  // The same command again resumes to the same stop and bytes.
  ASSERT_EQ(Sh(common + " --jobs 2 --out " + (d / "j1").string()), 0);
  EXPECT_EQ(Read(d / "j1" / "samples.csv"), Read(d / "j2" / "samples.csv"));
  // Another width is another run (refused, exit 3); shards do not combine with it (exit 2).
  EXPECT_EQ(Sh(kBin + " montecarlo " + kScene + " --samples 40 --seed 5 --ci-width 20 --ci-block 5 --out " + (d / "j1").string()), 3);
  EXPECT_EQ(Sh(common + " --shard 0/2 --out " + (d / "sh").string()), 2);
  EXPECT_EQ(Sh(kBin + " montecarlo " + kScene + " --samples 40 --seed 5 --ci-width 0.5e3 --out " + (d / "bad").string()), 2);
}
