// Where seedsim finds its data files (netlists/, models/, calibration/, scenes/).
//
// Search order (the first folder that holds a netlists/ subfolder wins):
//   1. $SEEDSIM_DATA_DIR, if set (used as given, even without netlists/);
//   2. the install's share folder, <dir of the running program>/../share/seedsim
//      (an installed `seedsim`, or a consumer program installed under the same
//      prefix);
//   3. the source tree seedsim was built from;
//   4. <install prefix configured at build time>/share/seedsim (a consumer
//      program installed elsewhere). It comes after the source tree so that a
//      program run from the build tree never picks up an older install.
// If none holds netlists/, the source tree is returned (so error messages name
// a real place to look).
//
// Thread-safety: reads the environment and the file system on every call; safe
// to call from several threads as long as nobody changes the environment.
#pragma once

#include <string>
#include <vector>

namespace seedsim::circuit {

std::string DataDir();
// DataDir() + "/" + relative, or `relative` itself when it is absolute.
std::string DataPath(const std::string& relative);
// The candidate folders of steps 2 to 4, in search order (for diagnostics and tests).
std::vector<std::string> DataDirCandidates();

}  // namespace seedsim::circuit
