// seedsim::circuit — netlists named by untrusted scene files, kept to circuits.
//
// A scene's `circuit.bench_netlist` is a path written by whoever wrote the
// scene. Before ngspice sees the file, CheckSceneNetlist
//  - confines it: a relative path resolves against the data dir, else the
//    scene's own folder; an absolute path must lie inside one of them; after
//    resolving symlinks and "..", the file must still be inside that folder;
//  - accepts only regular files of at most kMaxNetlistBytes (no FIFOs,
//    devices, directories), checked with stat before anything is opened;
//  - reads it as a circuit only: `.control`/`.endc` blocks, a "*ng_script"
//    title, control-language commands (`shell`, `source`, `quit`, ...),
//    backticks and control characters are refused;
//  - follows `.include`/`.inc`/`.lib` lines (resolved against the including
//    file's folder, as the engine does) under the same rules, at most 8 deep
//    and without cycles.
// Problems come back as NetlistProblem; its message quotes at most one line,
// and only of a file that passed the confinement (never of other files).
//
// Thread-safety: pure functions of the file system state.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace seedsim::circuit {

constexpr std::size_t kMaxNetlistBytes = 1 << 20;

class NetlistProblem : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CheckedNetlist {
  std::string path;                 // absolute, canonical path of the bench netlist
  std::vector<std::string> files;   // it and every file it includes, canonical
};

// `value` as written in the scene; `scene_path` the scene file (its folder is
// the second allowed root); the data dir is DataDir(). Throws NetlistProblem.
CheckedNetlist CheckSceneNetlist(const std::string& value, const std::string& scene_path);

// The same with explicit allowed folders (tests, fuzzing).
CheckedNetlist CheckNetlist(const std::string& value, const std::vector<std::string>& roots);

}  // namespace seedsim::circuit
