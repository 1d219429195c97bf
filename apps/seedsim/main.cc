// seedsim: command-line entry point. Dispatches to one subcommand; maps
// exceptions to the documented exit codes (apps/seedsim/exit_codes.h).
#include <malloc.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <system_error>

#include <CLI/CLI.hpp>

#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"
#include "base/log.h"
#include "circuit/data_dir.h"
#include "seedsim/version.h"
#include "dem/cache_auth.h"
#include "pipeline/manifest.h"
#include "spice/engine.h"
#include "spice/ngspice_version.h"

namespace seedsim::app {
namespace {
int g_exit_code = kOk;
}
void SetExitCode(int code) { g_exit_code = code; }
bool IsEnvironmentErrno(int e) {
  switch (e) {
    case ENOSPC: case EDQUOT: case EROFS: case EACCES: case EPERM: case ENOTDIR: case EISDIR: case EEXIST:
    case ENAMETOOLONG: case ELOOP: case EMLINK: case EFBIG: case ENOENT: case EXDEV:
      return true;
    default:
      return false;
  }
}
int ExitCodeSet() { return g_exit_code; }

// The library never prints: its warnings (and, with SEEDSIM_DEBUG_READING set,
// its debug traces: each reading's blocks, every ngspice line of an engine
// with echo) come here and go to standard error.
static void InstallLogSink() {
  const char* debug = std::getenv("SEEDSIM_DEBUG_READING");
  seedsim::log::SetSink(
      [](seedsim::log::Level level, const std::string& m) {
        if (level == seedsim::log::Level::kWarning) std::fprintf(stderr, "seedsim: warning: %s\n", m.c_str());
        else std::fprintf(stderr, "%s\n", m.c_str());
      },
      debug ? seedsim::log::Level::kDebug : seedsim::log::Level::kWarning);
}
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
  InstallLogSink();
  CLI::App app{"seedsim: design and verification of a seed-mass monitor's analog chain", "seedsim"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] {
    return std::string("seedsim ") + seedsim::kVersion + " (git " + seedsim::GitCommit() + ", ngspice " +
           seedsim::spice::NgspiceVersion() + ")";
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
  AddBudgetCommand(app);
  // After the commands: subcommands would inherit it.
  app.footer("See 'seedsim <command> --help' for the options of a command.");
  // Every error is one line on stderr: "seedsim <command>: error: ...", for
  // usage errors with " (see 'seedsim <command> --help')" (output.h).
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version: on standard output, exit 0
    PrintError(CommandPath(app), ParseErrorMessage(app, e), true);
    return kUsage;
  } catch (const UsageError& e) {
    PrintError(CommandPath(app), e.what(), true);
    return kUsage;
  } catch (const OutputError& e) {
    PrintError(CommandPath(app), std::string("output refused: ") + e.what(), false);
    return kInputError;
  } catch (const seedsim::pipeline::OutputRefused& e) {
    PrintError(CommandPath(app), std::string("output refused: ") + e.what(), false);
    return kInputError;
  } catch (const InputError& e) {
    PrintError(CommandPath(app), e.what(), false);
    return kInputError;
  } catch (const seedsim::circuit::DataDirNotFound& e) {
    PrintError(CommandPath(app), e.what(), false);
    return kInputError;
  } catch (const seedsim::dem::CacheKeyError& e) {  // an unsafe or unreadable cache key file
    PrintError(CommandPath(app), e.what(), false);
    return kInputError;
  } catch (const seedsim::spice::SpiceError& e) {
    PrintError(CommandPath(app), std::string("simulation failed: ") + e.what(), false);
    return kSimulationError;
  } catch (const std::system_error& e) {
    // A full or read-only disk, a file where a folder must be...: the
    // environment's answer, not a bug (exit 3, as for a refused output folder).
    if (e.code().category() == std::generic_category() || e.code().category() == std::system_category())
      if (IsEnvironmentErrno(e.code().value())) {
        PrintError(CommandPath(app), std::string("output refused: ") + e.what(), false);
        return kInputError;
      }
    PrintError(CommandPath(app), std::string("internal error: ") + e.what(), false);
    return kFailure;
  } catch (const std::exception& e) {
    PrintError(CommandPath(app), std::string("internal error: ") + e.what(), false);
    return kFailure;
  }
  return ExitCodeSet();
}
