// seedsim::spice — netlists read by seedsim, never by ngspice.
//
// ExpandNetlist reads a netlist and every file it includes itself and returns
// the circuit as lines for Engine::LoadCircuit: ngspice then opens no file of
// the user's and sees no command (issue 25). The rules:
//  - Confinement: a relative path resolves against the allowed folders
//    (`roots`, in order) for the netlist itself and against the including
//    file's folder for an include; after resolving symlinks and "..", the
//    file must lie inside one of the roots, be a regular file (checked again
//    on the opened descriptor, opened with O_NOFOLLOW | O_NONBLOCK) of at most
//    kMaxNetlistBytes. Unlike ngspice, nothing is looked up in the working
//    folder, in `sourcepath` or in a home folder: paths starting with '~'
//    are refused.
//  - Lines: the first line of the netlist is its title (replaced by a
//    sanitised "seedsim: ..." title: printable ASCII, no backtick; a "*ng_script" first line is refused).
//    Comment lines (first non-blank character '*', which includes ngspice's
//    "*#" command lines) are dropped; end-of-line comments (';', "//", and
//    '$' after a blank or ',') are cut as ngspice cuts them; '+' lines
//    continue the previous line. What remains must be ASCII without control
//    characters or backticks, at most kMaxLineLength characters, not ending
//    in "\\" (ngspice's other continuation).
//  - Whitelist: element lines whose first letter is a plain SPICE device
//    (B C D E F G H I J K L M O Q R S T U V W X Y Z); XSPICE code models
//    ('A', e.g. filesource, which reads files), OSDI/numerical devices ('N')
//    and 'P' are refused, and so are lines whose first word is a simulator
//    command (shell, source, ...). Dot cards: .subckt .ends .model (of the
//    device types in kModelTypes) .param .func .global .options/.option/.opt
//    (of the simulator options in kOptionNames) .ic .nodeset .temp .title
//    .end (ends the netlist; in an include it is skipped), .include/.inc FILE
//    and .lib FILE SECTION (the lines between ".lib SECTION" and ".endl" of
//    that library file). Any other card is refused, in particular every other
//    word ngspice reads as an include (".incx", ".libx") and .control blocks.
//  - EXTERNAL sources only as "Vname n+ n- external" (ExternalSourceProblem).
//  - Functions (.func, and .param NAME(ARGS) = ...) may not call themselves,
//    directly or through other functions: libngspice 39.3 crashes on that.
//  - Limits: includes nested at most kMaxIncludeDepth deep, no cycles, at
//    most kMaxFiles distinct files and kMaxExpansions includes in all.
// Every problem is a NetlistProblem naming the file and line; its message
// quotes at most the one offending line of a file that passed the
// confinement (never contents of other files).
//
// Thread-safety: pure functions of the file system state.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace seedsim::spice {

constexpr std::size_t kMaxNetlistBytes = 1 << 20;
constexpr std::size_t kMaxLineLength = 1000;
constexpr int kMaxIncludeDepth = 8;
constexpr std::size_t kMaxFiles = 64;
constexpr std::size_t kMaxExpansions = 256;

// A refused netlist. what() is "FILE:LINE: MESSAGE" (or "FILE: MESSAGE",
// or "MESSAGE" when no file was opened yet).
class NetlistProblem : public std::runtime_error {
 public:
  NetlistProblem(std::string file, int line, const std::string& message);
  explicit NetlistProblem(const std::string& message) : NetlistProblem("", 0, message) {}
  const std::string& file() const { return file_; }  // canonical path, or ""
  int line() const { return line_; }                 // 1-based, 0 if none

 private:
  std::string file_;
  int line_;
};

struct ExpandedNetlist {
  std::string path;                 // canonical path of the netlist
  std::vector<std::string> files;   // it and every file it includes, canonical, each once
  std::vector<std::string> lines;   // the title, then the circuit lines; no ".end"
};

// `value` as written by the user; `roots` the allowed folders (those that do
// not exist are skipped; none left is a NetlistProblem). Throws NetlistProblem.
ExpandedNetlist ExpandNetlist(const std::string& value, const std::vector<std::string>& roots);

// Empty, or why an element line (a logical line: continuations joined) that
// makes a V or I source EXTERNAL is refused: "Vname n+ n- external" is the
// accepted form, anything between the nodes and "external" (a dc value,
// with or without "dc", a {parameter}) crashes libngspice 39.3 on load.
std::string ExternalSourceProblem(const std::string& line);

// Lower-case names of the EXTERNAL sources among `lines` (element lines of
// V/I devices with the word "external"), for refusing `alter` on them.
std::vector<std::string> ExternalSourceNames(const std::vector<std::string>& lines);

}  // namespace seedsim::spice
