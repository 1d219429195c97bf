// seedsim::circuit — netlists named by untrusted scene files, kept to circuits.
//
// A scene's `circuit.bench_netlist` is a path written by whoever wrote the
// scene. CheckSceneNetlist reads it, and every file it includes, with
// spice::ExpandNetlist (spice/netlist_reader.h: confinement, a whitelist of
// circuit lines, comments dropped, includes expanded by seedsim): the allowed
// folders are the data dir and the scene's own folder (a relative path tries
// them in that order). The result's `lines` are what reaches ngspice
// (Engine::LoadCircuit, via Chain::Options::bench_lines): ngspice opens no
// file of the scene's and sees no command.
// Problems come back as NetlistProblem naming file and line; its message
// quotes at most one line, and only of a file that passed the confinement.
//
// Thread-safety: pure functions of the file system state.
#pragma once

#include <string>
#include <vector>

#include "spice/netlist_reader.h"

namespace seedsim::circuit {

using spice::kMaxNetlistBytes;
using spice::NetlistProblem;
// path: the bench, canonical; files: it and every file it includes;
// lines: the vetted, expanded circuit (title first, no ".end").
using CheckedNetlist = spice::ExpandedNetlist;

// `value` as written in the scene; `scene_path` the scene file (its folder is
// the second allowed root); the data dir is DataDir(). Throws NetlistProblem.
CheckedNetlist CheckSceneNetlist(const std::string& value, const std::string& scene_path);

// The same with explicit allowed folders (tests, fuzzing).
CheckedNetlist CheckNetlist(const std::string& value, const std::vector<std::string>& roots);

}  // namespace seedsim::circuit
