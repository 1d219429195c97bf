// Exit codes of the `seedsim` program (documented in apps/seedsim/README.md).
#pragma once

#include <stdexcept>
#include <string>

namespace seedsim::app {

enum ExitCode : int {
  kOk = 0,
  kFailure = 1,          // unexpected internal error
  kUsage = 2,            // bad command-line arguments
  kInputError = 3,       // a bad input file (scene, netlist, CSV): message names file/line/field;
                         // or an output/cache location refused or not writable (OutputError)
  kSimulationError = 4,  // ngspice failed (no convergence, timestep too small, fatal) or DEM failed
  kGateFailed = 5,       // a --max-error gate was exceeded (seedsim calibrate)
};

// Thrown by a subcommand for an invalid argument; main prints it and exits kUsage.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Thrown for a bad input file; main prints it and exits kInputError.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Thrown for an output or cache location seedsim refuses or cannot write
// (not a folder, not writable, read-only or full disk, a folder seedsim did
// not write); main prints it and exits kInputError.
struct OutputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Whether `errno_value` says the environment refused a write (full or
// read-only disk, permissions, a file where a folder should be...), i.e. a
// user/environment error rather than a bug.
bool IsEnvironmentErrno(int errno_value);

void SetExitCode(int code);
int ExitCodeSet();

}  // namespace seedsim::app
