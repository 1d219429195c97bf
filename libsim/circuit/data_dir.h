// Where seedsim finds its data files (netlists/, models/, calibration/, scenes/).
//
// Search order (the first folder that holds a netlists/ subfolder wins):
//   1. $SEEDSIM_DATA_DIR, if set and not empty (used as given, even without
//      netlists/);
//   2. <folder of the running program>/../share/seedsim: an installed `seedsim`,
//      or a consumer program installed under seedsim's prefix;
//   3. the folder a consumer's find_package(seedsim) reported
//      (SetPackageDataDir(), called by the small source the package config adds
//      to every program linked with seedsim::datadir);
//   4. the source tree seedsim was built from, only for a program that lives in
//      seedsim's own build tree (tests, `build/apps/seedsim`);
//   5. <install prefix configured at build time>/share/seedsim.
// An installed program therefore never reads the build machine's source tree.
// If no candidate holds netlists/, DataDir() throws DataDirNotFound, whose
// message lists every folder tried and names $SEEDSIM_DATA_DIR.
//
// Thread-safety: reads the environment and the file system on every call; safe
// to call from several threads as long as nobody changes the environment or
// calls SetPackageDataDir() at the same time.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace seedsim::circuit {

// No data folder found; what() lists the folders tried and $SEEDSIM_DATA_DIR.
class DataDirNotFound : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The data folder (see the search order above). Throws DataDirNotFound.
std::string DataDir();
// DataDir() + "/" + relative, or `relative` itself when it is absolute (then
// DataDir() is not consulted and nothing is thrown).
std::string DataPath(const std::string& relative);
// The candidate folders of steps 2 to 5 that apply to this program, in search
// order (for diagnostics and tests).
std::vector<std::string> DataDirCandidates();
// Step 3: the installed share/seedsim as found by a consumer's package config.
// An empty string clears it.
void SetPackageDataDir(const std::string& dir);

}  // namespace seedsim::circuit
