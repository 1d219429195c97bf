// seedsim::scene — the grammar of `circuit.params` names.
//
// A scene's `circuit.params` keys end up in an ngspice `alter` command, so they
// must be plain instance names and nothing else. The grammar is strict:
//
//   name     := letter segment-rest ( "." segment )*
//   segment  := [a-z0-9_]+               (ASCII, case-insensitive)
//
// i.e. a device letter (the element type: r, c, l, v, i, ...), then either the
// rest of a top-level instance name ("rsens1", "vbias2") or ngspice's flattened
// form "<letter>.<subcircuit instance path>.<element>" ("r.xchain.xdiff.r1",
// "v.xchain.xdiff.xu1.vos"). At most 200 characters. Whether the instance
// exists is checked later against the loaded circuit (pipeline); this only
// decides what may be sent to the simulator at all.
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <string_view>

namespace seedsim::scene {

constexpr std::size_t kMaxParamNameLength = 200;

// Empty when `name` follows the grammar; otherwise a short reason
// ("character ';' at position 17 not allowed", ...), safe to print.
std::string ParamNameProblem(std::string_view name);

// The element letters whose main value `alter NAME = VALUE` can set:
// resistors, capacitors, inductors, independent sources.
bool IsAlterableDeviceLetter(char letter);

// Empty when `name` is a plain ngspice vector name: `node`, `v(node)`,
// `v(node,node)` or `i(source)`, where node names hold letters, digits and
// `_ . # :` only (these names reach ngspice's `save` command).
std::string VectorNameProblem(std::string_view name);

// Printable form of arbitrary text for error messages: ASCII printable kept,
// everything else (control characters, bytes >= 0x80) as \xNN; cut to `max`.
std::string Printable(std::string_view text, std::size_t max = 80);

}  // namespace seedsim::scene
