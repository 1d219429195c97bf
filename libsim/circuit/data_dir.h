// Where seedsim finds its data files (netlists/, models/, calibration/).
#pragma once

#include <string>

namespace seedsim::circuit {

// $SEEDSIM_DATA_DIR if set, else the source tree seedsim was built from.
std::string DataDir();
// DataDir() + "/" + relative, or `relative` itself when it is absolute.
std::string DataPath(const std::string& relative);

}  // namespace seedsim::circuit
