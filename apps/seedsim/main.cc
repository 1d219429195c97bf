// seedsim: command-line entry point. Dispatches to one subcommand; maps
// exceptions to the documented exit codes (apps/seedsim/exit_codes.h).
#include <malloc.h>

#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"
#include "seedsim/version.h"
#include "dem/cache_auth.h"
#include "spice/engine.h"
#include "spice/ngspice_version.h"

namespace seedsim::app {
namespace {
int g_exit_code = kOk;
}
void SetExitCode(int code) { g_exit_code = code; }
int ExitCodeSet() { return g_exit_code; }
}  // namespace seedsim::app

int main(int argc, char** argv) {
  using namespace seedsim::app;
  // Keep freed memory in the heap. A reading allocates and frees many
  // record-length arrays (force records, sensor signals: 0.3-1 MB each).
  // With glibc's defaults such blocks are mmap-ed, or the heap's free top is
  // trimmed back to the kernel once it exceeds the (dynamic) trim threshold,
  // so every reading faults the same pages in again; on the hosts we run on
  // a page fault costs ~9 us, more than the force and sensor models compute
  // (bench/micro_bench: 2-3x their time). A fixed mmap threshold of 32 MB
  // (glibc's largest; fixing it also stops its dynamic adjustment) and a
  // trim threshold of 64 MB keep those pages mapped between readings; the
  // process's resident size grows by at most the latter per arena.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 64 * 1024 * 1024);
  CLI::App app{"seedsim: design and verification of a seed-mass monitor's analog chain"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] {
    return std::string("seedsim ") + seedsim::kVersion + " (ngspice " + seedsim::spice::NgspiceVersion() + ")";
  });
  // Global flags, accepted before or after the subcommand.
  bool quiet = false;
  app.add_flag("--quiet,-q", quiet, "no progress output on standard error")->each([](const std::string&) { SetQuiet(true); });
  app.fallthrough();
  AddChainCommand(app);
  AddForceCommand(app);
  AddRunCommand(app);
  AddCalibrateCommand(app);
  AddBenchCommand(app);
  AddCacheCommand(app);
  AddMonteCarloCommand(app);
  AddMergeCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help or the parse error to the right stream
    return rc == 0 ? kOk : kUsage;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "seedsim: error: %s\n", e.what());
    return kUsage;
  } catch (const InputError& e) {
    std::fprintf(stderr, "seedsim: input error: %s\n", e.what());
    return kInputError;
  } catch (const seedsim::dem::CacheKeyError& e) {  // an unsafe or unreadable cache key file
    std::fprintf(stderr, "seedsim: input error: %s\n", e.what());
    return kInputError;
  } catch (const seedsim::spice::SpiceError& e) {
    std::fprintf(stderr, "seedsim: simulation error: %s\n", e.what());
    return kSimulationError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "seedsim: internal error: %s\n", e.what());
    return kFailure;
  }
  return ExitCodeSet();
}
