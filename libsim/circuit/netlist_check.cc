#include "circuit/netlist_check.h"

#include <filesystem>

#include "circuit/data_dir.h"

namespace seedsim::circuit {

namespace fs = std::filesystem;

CheckedNetlist CheckNetlist(const std::string& value, const std::vector<std::string>& roots) {
  return spice::ExpandNetlist(value, roots);
}

CheckedNetlist CheckSceneNetlist(const std::string& value, const std::string& scene_path) {
  std::vector<std::string> roots = {DataDir()};
  const fs::path scene_dir = fs::absolute(fs::path(scene_path)).parent_path();
  roots.push_back(scene_dir.string());
  return CheckNetlist(value, roots);
}

}  // namespace seedsim::circuit
