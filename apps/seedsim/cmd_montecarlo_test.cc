// End-to-end tests of `seedsim montecarlo` / `seedsim merge` on the real
// pipeline (reduced force model, libngspice): determinism for any --jobs,
// sharding + merge, MPI, replay, resume after SIGKILL, worker crashes.
// The scene is libsim/montecarlo/testdata/small.toml (3 readings per sample).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "montecarlo/store.h"

namespace {

namespace fs = std::filesystem;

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

std::string Mc(const std::string& scene, int samples, const fs::path& out, const std::string& extra = "") {
  return kBin + " montecarlo " + scene + " --samples " + std::to_string(samples) + " --seed 5 --out " + out.string() + " " + extra;
}

int Rows(const fs::path& dir) {
  const std::string csv = Read(dir / "samples.csv");
  return int(std::count(csv.begin(), csv.end(), '\n')) - 1;
}

}  // namespace

TEST(MonteCarloCli, SameResultsForOneAndTwoWorkersAndForShardsMerged) {
  const fs::path d = TempDir("jobs");
  ASSERT_EQ(Sh(Mc(kScene, 4, d / "j1", "--jobs 1")), 0);
  ASSERT_EQ(Sh(Mc(kScene, 4, d / "j2", "--jobs 2")), 0);
  const std::string ref = Read(d / "j1" / "samples.csv");
  EXPECT_EQ(Rows(d / "j1"), 4);
  EXPECT_EQ(ref.find(",failed,"), std::string::npos);
  EXPECT_EQ(ref, Read(d / "j2" / "samples.csv"));
  // Different seed, different instruments.
  ASSERT_EQ(Sh(kBin + " montecarlo " + kScene + " --samples 1 --seed 6 --out " + (d / "s6").string()), 0);
  EXPECT_NE(Read(d / "s6" / "samples.csv").substr(ref.find('\n')), ref.substr(ref.find('\n')).substr(0, 40));

  // Shards 0/2 and 1/2, merged in either order, equal the whole run.
  ASSERT_EQ(Sh(Mc(kScene, 4, d / "sh0", "--shard 0/2")), 0);
  ASSERT_EQ(Sh(Mc(kScene, 4, d / "sh1", "--shard 1/2")), 0);
  EXPECT_EQ(Rows(d / "sh0"), 2);
  ASSERT_EQ(Sh(kBin + " merge --scene " + kScene + " " + (d / "sh0").string() + " " + (d / "sh1").string() + " --out " + (d / "m01").string()), 0);
  ASSERT_EQ(Sh(kBin + " merge --scene " + kScene + " " + (d / "sh1").string() + " " + (d / "sh0").string() + " --out " + (d / "m10").string()), 0);
  EXPECT_EQ(ref, Read(d / "m01" / "samples.csv"));
  EXPECT_EQ(ref, Read(d / "m10" / "samples.csv"));
  // Merging again adds nothing twice.
  ASSERT_EQ(Sh(kBin + " merge --scene " + kScene + " " + (d / "sh0").string() + " --out " + (d / "m01").string()), 0);
  EXPECT_EQ(ref, Read(d / "m01" / "samples.csv"));
  // Another seed in the same directory is refused (not mixed in): a bad store, exit 3.
  EXPECT_EQ(Sh(kBin + " montecarlo " + kScene + " --samples 4 --seed 7 --out " + (d / "j1").string()), 3);
  EXPECT_EQ(ref, Read(d / "j1" / "samples.csv"));
  // A run of another seed does not merge.
  EXPECT_EQ(Sh(kBin + " merge --scene " + kScene + " " + (d / "sh0").string() + " " + (d / "s6").string() + " --out " + (d / "bad").string()), 3);

  // Replay: sample 2 alone reproduces its stored row bit for bit.
  ASSERT_EQ(Sh(Mc(kScene, 4, d / "j2", "--replay 2 --json > " + (d / "replay.json").string())), 0);
  const std::string rep = Read(d / "replay.json");
  EXPECT_NE(rep.find("\"identical\":true"), std::string::npos) << rep;
  std::istringstream lines(ref);
  std::string line;
  for (int i = 0; i < 4; ++i) std::getline(lines, line);  // header, 0, 1, 2
  EXPECT_NE(rep.find(line), std::string::npos) << line;
  fs::remove_all(d);
}

// sampling = "lhs_ic": the strata come from one table over the whole run
// (Iman–Conover), computed by every worker and shard alike.
TEST(MonteCarloCli, DecorrelatedLhsSameForOneAndTwoWorkersAndForShardsMerged) {
  const fs::path d = TempDir("lhsic");
  std::string scene = Read(kScene);
  scene.replace(scene.find("sampling = \"lhs\""), 16, "sampling = \"lhs_ic\"");
  std::ofstream(d / "ic.toml") << scene;
  const std::string ic = (d / "ic.toml").string();
  ASSERT_EQ(Sh(Mc(ic, 4, d / "j1", "--jobs 1")), 0);
  ASSERT_EQ(Sh(Mc(ic, 4, d / "j2", "--jobs 2")), 0);
  ASSERT_EQ(Sh(Mc(ic, 4, d / "sh0", "--shard 0/2")), 0);
  ASSERT_EQ(Sh(Mc(ic, 4, d / "sh1", "--shard 1/2")), 0);
  ASSERT_EQ(Sh(kBin + " merge --scene " + ic + " " + (d / "sh1").string() + " " + (d / "sh0").string() + " --out " + (d / "m").string()), 0);
  const std::string ref = Read(d / "j1" / "samples.csv");
  EXPECT_EQ(Rows(d / "j1"), 4);
  EXPECT_EQ(ref, Read(d / "j2" / "samples.csv"));
  EXPECT_EQ(ref, Read(d / "m" / "samples.csv"));
  EXPECT_NE(Read(d / "j1" / "summary.json").find("\"sampling\": \"lhs_ic\""), std::string::npos);
  fs::remove_all(d);
}

TEST(MonteCarloCli, MpiTwoRanksEqualSerial) {
#ifndef SEEDSIM_MPIRUN
  GTEST_SKIP() << "built without MPI";
#else
  const fs::path d = TempDir("mpi");
  ASSERT_EQ(Sh(Mc(kScene, 4, d / "serial", "--jobs 2")), 0);
  ASSERT_EQ(Sh(std::string(SEEDSIM_MPIRUN) + " --oversubscribe --allow-run-as-root -np 2 " + Mc(kScene, 4, d / "mpi", "--mpi")), 0);
  EXPECT_EQ(Read(d / "serial" / "samples.csv"), Read(d / "mpi" / "samples.csv"));
  EXPECT_EQ(Rows(d / "mpi"), 4);
  fs::remove_all(d);
#endif
}

TEST(MonteCarloCli, ResumeAfterSigkillLosesAndDuplicatesNothing) {
  const fs::path d = TempDir("kill");
  const int n = 8;
  ASSERT_EQ(Sh(Mc(kScene, n, d / "whole", "--jobs 2")), 0);
  const fs::path out = d / "killed";
  int kills = 0;
  std::size_t last = 0;
  for (int round = 0; round < 3; ++round) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string samples = std::to_string(n);
      ::execl(kBin.c_str(), kBin.c_str(), "montecarlo", kScene.c_str(), "--samples", samples.c_str(), "--seed", "5",
              "--jobs", "2", "--out", out.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    // Kill it as soon as it has committed one more sample than before.
    bool killed = false;
    for (int wait = 0; wait < 1800; ++wait) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      int status = 0;
      if (::waitpid(pid, &status, WNOHANG) == pid) break;  // finished before we could kill it
      if (!fs::exists(out / "results.sqlite")) continue;
      seedsim::montecarlo::Store st((out / "results.sqlite").string());
      const std::size_t now = st.Indices("mc").size();
      if (now > last) {
        last = now;
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        killed = true;
        break;
      }
    }
    kills += killed ? 1 : 0;
    if (!killed || last >= std::size_t(n)) break;
  }
  EXPECT_GE(kills, 2);
  // The same command finishes the run.
  ASSERT_EQ(Sh(Mc(kScene, n, out, "--jobs 2")), 0);
  seedsim::montecarlo::Store st((out / "results.sqlite").string());
  const auto rows = st.Load("mc");
  std::set<std::int64_t> idx;
  for (const auto& r : rows) idx.insert(r.index);
  EXPECT_EQ(rows.size(), std::size_t(n));  // none duplicated
  EXPECT_EQ(idx.size(), std::size_t(n));   // none lost
  EXPECT_EQ(Read(d / "whole" / "samples.csv"), Read(out / "samples.csv"));
  fs::remove_all(d);
}

TEST(MonteCarloCli, ACrashingWorkerCostsOnlyItsSample) {
  const fs::path d = TempDir("crash");
  ASSERT_EQ(Sh(Mc(kScene, 3, d / "ref", "--jobs 2")), 0);
  // Sample 1 always crashes its worker: retried once, then recorded failed.
  ASSERT_EQ(Sh("SEEDSIM_TEST_CRASH_SAMPLES=1 " + Mc(kScene, 3, d / "always", "--jobs 2")), 0);
  seedsim::montecarlo::Store st((d / "always" / "results.sqlite").string());
  const auto rows = st.Load("mc");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1].status, "failed");
  EXPECT_EQ(rows[1].attempts, 2);
  EXPECT_NE(rows[1].reason.find("worker crashed (signal 6"), std::string::npos) << rows[1].reason;
  EXPECT_EQ(rows[0].status, "ok");
  EXPECT_EQ(rows[2].status, "ok");
  const std::string ref = Read(d / "ref" / "samples.csv"), got = Read(d / "always" / "samples.csv");
  auto line = [](const std::string& csv, int k) {
    std::istringstream in(csv);
    std::string l;
    for (int i = 0; i <= k + 1; ++i) std::getline(in, l);
    return l;
  };
  EXPECT_EQ(line(ref, 0), line(got, 0));
  EXPECT_EQ(line(ref, 2), line(got, 2));
  EXPECT_NE(Read(d / "always" / "summary.json").find("\"failed\": 1"), std::string::npos);
  // Crashing once: the retry on a fresh worker gives the same row as without a crash.
  fs::create_directories(d / "markers");
  ASSERT_EQ(Sh("SEEDSIM_TEST_CRASH_SAMPLES=1 SEEDSIM_TEST_CRASH_ONCE_DIR=" + (d / "markers").string() + " " +
                Mc(kScene, 3, d / "once", "--jobs 2")),
            0);
  EXPECT_TRUE(fs::exists(d / "markers" / "crashed-1"));
  EXPECT_EQ(ref, Read(d / "once" / "samples.csv"));
  // A wedged worker is killed after sample_timeout_s and its sample retried, then failed.
  {
    std::string scene = Read(kScene);
    scene = std::regex_replace(scene, std::regex("recycle_every = 3"), "recycle_every = 3\nsample_timeout_s = 3");
    std::ofstream(d / "timeout.toml") << scene;
  }
  // (Only the hung sample: a normal one may legitimately take seconds on a loaded machine.)
  ASSERT_EQ(Sh("SEEDSIM_TEST_HANG_SAMPLES=0 " + Mc((d / "timeout.toml").string(), 1, d / "hang", "--jobs 1")), 0);
  seedsim::montecarlo::Store sh((d / "hang" / "results.sqlite").string());
  const auto hr = sh.Load("mc");
  ASSERT_EQ(hr.size(), 1u);
  EXPECT_EQ(hr[0].status, "failed");
  EXPECT_EQ(hr[0].attempts, 2);
  EXPECT_NE(hr[0].reason.find("wedged"), std::string::npos) << hr[0].reason;
  fs::remove_all(d);
}

TEST(MonteCarloCli, BadArgumentsAndScenes) {
  const fs::path d = TempDir("bad");
  EXPECT_EQ(Sh(Mc(kScene, 4, d / "x", "--shard 2/2")), 2);
  EXPECT_EQ(Sh(Mc(kScene, 4, d / "x", "--shard nope")), 2);
  EXPECT_EQ(Sh(Mc(kScene, 4, d / "x", "--replay 9")), 2);
  std::ofstream(d / "bad.toml") << Read(kScene) << "\n[[tolerance]]\ntarget = \"c.xchain.xrc.c1\"\ntol = 0.1\n";
  EXPECT_EQ(Sh(Mc((d / "bad.toml").string(), 4, d / "x")), 3);
  fs::remove_all(d);
}

// --method surrogate on the small scene (spec tightened to 1 % so that some
// instruments fail): the design is the direct run itself (its samples.csv and
// direct figures unchanged), the surrogate yield lies inside the direct
// samples' interval, its check draws are simulated and predicted within 3×
// its stated error, the JCGM 101 procedure on it concludes against the GUM
// budget, and nothing depends on the number of workers.
TEST(MonteCarloCli, SurrogateMethodAgreesWithDirectSamples) {
  const fs::path d = TempDir("surrogate");
  std::string scene = Read(kScene);
  scene = std::regex_replace(scene, std::regex("spec_pct = 3.5"), "spec_pct = 1.0");
  scene = std::regex_replace(scene, std::regex("gum = false"), "gum = true");
  std::ofstream(d / "s.toml") << scene;
  const std::string s = (d / "s.toml").string();
  ASSERT_EQ(Sh(Mc(s, 20, d / "a", "--jobs 2")), 0);
  fs::copy(d / "a", d / "b", fs::copy_options::recursive);  // the design alone, for the tampered store below
  const std::string csv = Read(d / "a" / "samples.csv");
  const nlohmann::json direct = nlohmann::json::parse(Read(d / "a" / "summary.json"));
  const std::string sur = "--method surrogate --surrogate-draws 20000 --surrogate-checks 6";
  ASSERT_EQ(Sh(Mc(s, 20, d / "a", "--jobs 2 " + sur)), 0);
  EXPECT_EQ(csv, Read(d / "a" / "samples.csv"));
  const nlohmann::json j = nlohmann::json::parse(Read(d / "a" / "summary.json"));
  EXPECT_NE(Read(d / "a" / "report.md").find("## Surrogate method"), std::string::npos);
  for (const std::string m : {"nominal", "factory"}) {
    SCOPED_TRACE(m);
    EXPECT_EQ(j["modes"][m]["yield_pct"], direct["modes"][m]["yield_pct"]);
    const nlohmann::json& sm = j["modes"][m]["surrogate_method"];
    ASSERT_TRUE(sm["available"].get<bool>()) << sm;
    EXPECT_EQ(sm["training_samples"], 18);
    EXPECT_EQ(sm["holdout_samples"], 2);
    EXPECT_EQ(sm["draws"], 20000);
    const double e = sm["surrogate_error_pct"].get<double>();
    EXPECT_GT(e, 0.0);
    // The direct samples' 95 % interval holds the surrogate's yield.
    EXPECT_GE(sm["yield_pct"].get<double>(), direct["modes"][m]["yield_ci95_pct"][0].get<double>());
    EXPECT_LE(sm["yield_pct"].get<double>(), direct["modes"][m]["yield_ci95_pct"][1].get<double>() + 1e-9);
    EXPECT_LE(sm["yield_spec_shifted_pct"][0].get<double>(), sm["yield_pct"].get<double>());
    EXPECT_GE(sm["yield_spec_shifted_pct"][1].get<double>(), sm["yield_pct"].get<double>());
    const nlohmann::json& c = sm["checks"];
    EXPECT_GT(c["selected"].get<int>(), 0);
    EXPECT_EQ(c["simulated"], c["selected"]);
    EXPECT_EQ(c["evaluated"], c["selected"]);
    EXPECT_LE(c["worst_rms_diff_pct"].get<double>(), 3 * e) << c;
    const nlohmann::json& k = sm["jcgm101"];
    EXPECT_TRUE(k["converged"].get<bool>()) << k;
    EXPECT_TRUE(k["verdict"] == "validated" || k["verdict"] == "not validated") << k;
  }
  // The same result for one worker (everything is stored: only the surrogates are recomputed).
  ASSERT_EQ(Sh(Mc(s, 20, d / "a", "--jobs 1 " + sur)), 0);
  nlohmann::json again = nlohmann::json::parse(Read(d / "a" / "summary.json"));
  nlohmann::json first = j;
  for (auto* x : {&again, &first})
    for (const std::string m : {"nominal", "factory"}) (*x)["modes"][m]["surrogate_method"].erase("draw_wall_s");
  EXPECT_EQ(first["modes"], again["modes"]);
  // A check record that is not its draw's instrument is refused (exit 3), not reported.
  {
    seedsim::montecarlo::Store st((d / "b" / "results.sqlite").string());
    seedsim::montecarlo::SampleRecord bogus;
    bogus.index = j["modes"]["nominal"]["surrogate_method"]["checks"]["rows"][0]["draw"].get<std::int64_t>();
    bogus.values.assign(6, 1.0);
    bogus.readings_v.assign(3, 1.0);
    bogus.err_nominal_pct = bogus.err_factory_pct = {0.0};
    bogus.worst_nominal_pct = bogus.worst_factory_pct = 0.0;
    st.Insert("check", bogus);
  }
  EXPECT_EQ(Sh(Mc(s, 20, d / "b", "--jobs 2 " + sur)), 3);
  // Bad arguments are usage errors.
  EXPECT_EQ(Sh(Mc(s, 20, d / "x", "--method fast")), 2);
  EXPECT_EQ(Sh(Mc(s, 20, d / "x", "--method surrogate --shard 0/2")), 2);
  EXPECT_EQ(Sh(Mc(s, 20, d / "x", "--method surrogate --surrogate-draws 10")), 2);
  EXPECT_EQ(Sh(Mc(s, 20, d / "x", "--method surrogate --surrogate-checks -1")), 2);
  EXPECT_EQ(Sh(Mc(s, 20, d / "x", "--surrogate-draws 100000")), 2);  // without --method surrogate
  fs::remove_all(d);
}
