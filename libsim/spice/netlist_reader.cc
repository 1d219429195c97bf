// seedsim::spice::ExpandNetlist (netlist_reader.h). The rules follow
// ngspice 39.3's deck reader (frontend/inpcom.c: inp_read,
// inp_stripcomments_line, inp_pathresolve_at, expand_section_ref), read for
// what it treats as an include, a comment or a command, and are stricter
// wherever it would open a file or run something.
#include "spice/netlist_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <sstream>

namespace seedsim::spice {

namespace fs = std::filesystem;

namespace {
std::string Prefix(const std::string& file, int line) {
  if (file.empty()) return "";
  return line > 0 ? file + ":" + std::to_string(line) + ": " : file + ": ";
}
}  // namespace

NetlistProblem::NetlistProblem(std::string file, int line, const std::string& message)
    : std::runtime_error(Prefix(file, line) + message), file_(std::move(file)), line_(line) {}

namespace {

// Control-language words that have no place in a circuit description.
const std::set<std::string> kCommandWords = {"shell", "source", "quit", "exit", "cd", "exec", "load", "write",
                                             "wrdata", "wrs2p", "set", "setcs", "unset", "alias", "run",
                                             "control", "listing", "echo", "print", "plot", "edit", "rusage",
                                             "codemodel", "osdi", "pre_osdi", "use", "bg", "reset", "remcirc",
                                             "destroy", "let", "save", "option", "alter", "altermod"};
const char kDeviceLetters[] = "bcdefghijklmoqrstuvwxyz";
// What an element name may hold (lower-cased by Card::word).
const char kNameCharacters[] = "abcdefghijklmnopqrstuvwxyz0123456789_.#:-[]<>";
const std::set<std::string> kPlainCards = {".subckt", ".ends", ".param", ".func", ".global",
                                           ".ic", ".nodeset", ".temp"};
// .model device types: plain SPICE devices only (no XSPICE, CIDER or OSDI models).
const std::set<std::string> kModelTypes = {"r", "res", "c", "cap", "l", "ind", "d", "npn", "pnp", "lpnp",
                                           "nmos", "pmos", "vdmos", "njf", "pjf", "nmf", "pmf", "sw",
                                           "csw", "ltra", "urc", "txl"};
// Simulator options a netlist may set (numbers, or a word such as method=gear).
const std::set<std::string> kOptionNames = {"abstol", "chgtol", "reltol", "vntol", "trtol", "gmin",
                                            "gminsteps", "srcsteps", "itl1", "itl2", "itl3", "itl4",
                                            "itl5", "itl6", "method", "maxord", "temp", "tnom", "pivtol",
                                            "pivrel", "noopiter", "rshunt", "cshunt", "xmu", "defad",
                                            "defas", "defl", "defw", "gmax", "trytocompact"};

std::string Lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool Blank(char c) { return c == ' ' || c == '\t'; }

std::string Trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && Blank(s[a])) ++a;
  while (b > a && Blank(s[b - 1])) --b;
  return s.substr(a, b - a);
}

// A user's line for an error message: printable ASCII only, cut.
std::string Quote(const std::string& line) {
  std::string out;
  for (char ch : line) {
    const unsigned char c = static_cast<unsigned char>(ch);
    out += (c >= 0x20 && c < 0x7f) ? char(c) : '?';
    if (out.size() >= 120) {
      out += "...";
      break;
    }
  }
  return out;
}

bool Inside(const fs::path& file, const fs::path& root) {
  auto r = root.begin(), f = file.begin();
  for (; r != root.end(); ++r, ++f)
    if (f == file.end() || *r != *f) return false;
  return true;
}

// Canonical form of a root folder (empty if it does not exist).
fs::path CanonicalRoot(const std::string& root) {
  std::error_code ec;
  fs::path p = fs::canonical(fs::absolute(root), ec);
  return ec ? fs::path() : p;
}

// Where a path was named: the including file and line ("" for the netlist itself).
struct Site {
  std::string file;
  int line = 0;
};

[[noreturn]] void Refuse(const Site& at, const std::string& message) { throw NetlistProblem(at.file, at.line, message); }

// Resolves `value` against `bases` in order; the result must exist, lie
// inside one of `roots` and be a regular file within the size cap.
fs::path Confine(const std::string& value, const std::vector<fs::path>& bases, const std::vector<fs::path>& roots,
                 const Site& at, const std::string& what) {
  if (value.empty()) Refuse(at, what + ": empty path");
  if (value.find('\0') != std::string::npos) Refuse(at, what + ": path contains a NUL byte");
  if (value[0] == '~') Refuse(at, what + " '" + Quote(value) + "': paths starting with '~' (a home folder) are refused");
  const fs::path v(value);
  std::vector<fs::path> candidates;
  if (v.is_absolute()) candidates.push_back(v);
  else
    for (const auto& b : bases) candidates.push_back(b / v);
  std::string allowed;
  for (const auto& r : roots) allowed += (allowed.empty() ? "" : ", ") + r.string();
  for (const auto& c : candidates) {
    std::error_code ec;
    const fs::path canon = fs::canonical(c, ec);
    if (ec) continue;  // does not exist here
    bool inside = false;
    for (const auto& r : roots) inside = inside || (!r.empty() && Inside(canon, r));
    if (!inside)
      Refuse(at, what + " '" + Quote(value) + "' resolves outside the allowed folders (" + allowed + "): refused");
    struct stat st;
    if (::stat(canon.c_str(), &st) != 0) continue;
    if (!S_ISREG(st.st_mode)) Refuse(at, what + " '" + Quote(value) + "' is not a regular file: refused");
    if (std::size_t(st.st_size) > kMaxNetlistBytes)
      Refuse(at, what + " '" + Quote(value) + "' is " + std::to_string(st.st_size) +
                     " bytes, more than the limit of " + std::to_string(kMaxNetlistBytes));
    return canon;
  }
  Refuse(at, what + " '" + Quote(value) + "' not found (looked in " + allowed + ")");
}

// The bytes of a confined file, checked again on the opened descriptor (a
// file swapped for a symlink, FIFO or device since Confine is refused).
std::string ReadFile(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw NetlistProblem(p.string(), 0, std::string("cannot open: ") + std::strerror(errno));
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw NetlistProblem(p.string(), 0, "not a regular file: refused");
  }
  std::string bytes;
  char buf[65536];
  for (;;) {
    const ssize_t r = ::read(fd, buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    bytes.append(buf, std::size_t(r));
    if (bytes.size() > kMaxNetlistBytes) break;
  }
  ::close(fd);
  if (bytes.size() > kMaxNetlistBytes)
    throw NetlistProblem(p.string(), 0, "more than the limit of " + std::to_string(kMaxNetlistBytes) + " bytes");
  return bytes;
}

// One logical line: a line and its '+' continuations, comments cut.
struct Card {
  int line = 0;                     // first physical line, 1-based
  std::vector<std::string> pieces;  // pieces[0] the line, then the continuations (without '+')
  std::string text() const {
    std::string t;
    for (const auto& p : pieces) t += (t.empty() ? "" : " ") + p;
    return t;
  }
  std::string word() const {
    const std::string& s = pieces[0];
    std::size_t e = 0;
    while (e < s.size() && !Blank(s[e]) && s[e] != '(' && s[e] != '=') ++e;
    return Lower(s.substr(0, e));
  }
  std::string rest() const { return Trim(text().substr(std::min(text().size(), word().size()))); }
};

// Cuts an end-of-line comment as ngspice does outside .control: ';', "//",
// or '$' at the start or after a blank or ','.
std::string CutComment(const std::string& s) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == ';') return s.substr(0, i);
    if (c == '/' && i + 1 < s.size() && s[i + 1] == '/') return s.substr(0, i);
    if (c == '$' && (i == 0 || Blank(s[i - 1]) || s[i - 1] == ',')) return s.substr(0, i);
  }
  return s;
}

// Characters and length of a line that reaches ngspice.
void VetText(const std::string& file, int n, const std::string& s, const std::string& raw) {
  const Site at{file, n};
  auto refuse = [&](const std::string& why) { Refuse(at, why + ": " + Quote(raw)); };
  for (char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if ((c < 0x20 && c != '\t') || c == 0x7f) refuse("control character in a netlist line");
    if (c >= 0x80) refuse("non-ASCII character in a netlist line (only comments may hold them)");
    if (c == '`') refuse("backtick (command substitution) not allowed in a netlist");
  }
  if (s.size() > kMaxLineLength)
    refuse("line of " + std::to_string(s.size()) + " characters, more than " + std::to_string(kMaxLineLength));
  if (s.size() >= 2 && s.compare(s.size() - 2, 2, "\\\\") == 0)
    refuse("a line ending in '\\\\' (ngspice's other continuation) is not accepted; continue with a '+' line");
}

// "seedsim: " and the printable part of the user's title.
// Backticks become '?' like other characters no netlist line may hold
// (found by tests/fuzz/fuzz_netlist_reader: the title kept them).
std::string SafeTitle(const std::string& raw) {
  std::string t = Quote(Trim(raw));
  std::replace(t.begin(), t.end(), '`', '?');
  return "seedsim: " + t;
}

// The logical lines of a file. For the netlist itself (`bench`), line 1 is
// the title and ".end" ends the netlist.
std::vector<Card> Split(const std::string& file, const std::string& bytes, bool bench, std::string* title) {
  std::vector<Card> cards;
  std::istringstream in(bytes);
  std::string raw;
  int n = 0;
  while (std::getline(in, raw)) {
    ++n;
    if (!raw.empty() && raw.back() == '\r') raw.pop_back();
    if (bench && n == 1) {
      if (Lower(Trim(raw)).rfind("*ng_script", 0) == 0)
        Refuse({file, 1}, "a '*ng_script' file is a command script, not a circuit");
      *title = SafeTitle(raw);
      continue;
    }
    const std::string lead = Trim(raw);
    if (lead.empty() || lead[0] == '*') continue;  // comment, "*#" command lines included: dropped
    const std::string s = Trim(CutComment(lead));
    if (s.empty()) continue;
    VetText(file, n, s, raw);
    if (s[0] == '+') {
      if (cards.empty()) Refuse({file, n}, "a continuation line ('+') with no line before it: " + Quote(raw));
      const std::string piece = Trim(s.substr(1));
      if (!piece.empty()) cards.back().pieces.push_back(piece);
      continue;
    }
    Card c;
    c.line = n;
    c.pieces.push_back(s);
    if (bench && c.word() == ".end") break;  // the rest of the file is not part of the circuit
    cards.push_back(std::move(c));
  }
  return cards;
}

// The file name after .include/.lib (quoted with " or ', or up to a blank)
// and the text after it.
void SplitTarget(const std::string& rest, std::string* target, std::string* tail) {
  if (!rest.empty() && (rest[0] == '"' || rest[0] == '\'')) {
    const std::size_t close = rest.find(rest[0], 1);
    *target = rest.substr(1, close == std::string::npos ? std::string::npos : close - 1);
    *tail = close == std::string::npos ? "" : Trim(rest.substr(close + 1));
    return;
  }
  std::size_t e = 0;
  while (e < rest.size() && !Blank(rest[e])) ++e;
  *target = rest.substr(0, e);
  *tail = Trim(rest.substr(e));
}

bool IdentStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool IdentChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// "NAME(ARGS) BODY": the name (lower case) and the body after the ')'.
bool FunctionForm(const std::string& rest, std::string* name, std::string* body) {
  std::size_t i = 0;
  if (i >= rest.size() || !IdentStart(rest[i])) return false;
  while (i < rest.size() && IdentChar(rest[i])) ++i;
  *name = Lower(rest.substr(0, i));
  while (i < rest.size() && Blank(rest[i])) ++i;
  if (i >= rest.size() || rest[i] != '(') return false;
  const std::size_t close = rest.find(')', i);
  if (close == std::string::npos) return false;
  *body = rest.substr(close + 1);
  return true;
}

// Names of functions called in `body`: identifiers followed by '('.
std::set<std::string> Calls(const std::string& body) {
  std::set<std::string> out;
  for (std::size_t i = 0; i < body.size();) {
    if (!IdentStart(body[i]) || (i > 0 && IdentChar(body[i - 1]))) {
      ++i;
      continue;
    }
    std::size_t e = i;
    while (e < body.size() && IdentChar(body[e])) ++e;
    std::size_t k = e;
    while (k < body.size() && Blank(body[k])) ++k;
    if (k < body.size() && body[k] == '(') out.insert(Lower(body.substr(i, e - i)));
    i = e;
  }
  return out;
}

}  // namespace

namespace {

// Reads one netlist and its includes into ExpandedNetlist (see the header).
class Reader {
 public:
  explicit Reader(std::vector<fs::path> roots) : roots_(std::move(roots)) {}
  ExpandedNetlist Read(const std::string& value);

 private:
  struct Emitted {
    std::string file;
    int line;
    std::string word, text;
  };
  [[noreturn]] void Fail(const fs::path& file, const Card& c, const std::string& why) const {
    throw NetlistProblem(file.string(), c.line, why + ": " + Quote(c.text()));
  }
  void Expand(const fs::path& file, const std::vector<Card>& cards, int depth);
  void Element(const fs::path& file, const Card& c);
  void DotCard(const fs::path& file, const Card& c, int depth);
  void Include(const fs::path& file, const Card& c, int depth);
  void Library(const fs::path& file, const Card& c, int depth);
  std::vector<Card> Section(const fs::path& lib, const std::vector<Card>& cards, const std::string& name,
                            const fs::path& file, const Card& ref) const;
  fs::path Enter(const fs::path& file, const Card& c, const std::string& target, const std::string& section,
                 int depth);
  void CheckModel(const fs::path& file, const Card& c) const;
  void CheckOptions(const fs::path& file, const Card& c) const;
  void CheckFunctions() const;
  void Emit(const fs::path& file, const Card& c);

  std::vector<fs::path> roots_;
  std::vector<std::string> stack_;  // the include chain (cycle check)
  std::size_t expansions_ = 0, bytes_ = 0;
  std::string title_;
  ExpandedNetlist out_;
  std::vector<Emitted> emitted_;  // every card handed on, for the function check
};

ExpandedNetlist Reader::Read(const std::string& value) {
  const fs::path p = Confine(value, roots_, roots_, Site{}, "netlist");
  out_.path = p.string();
  out_.files.push_back(p.string());
  stack_.push_back(p.string());
  const std::vector<Card> cards = Split(p.string(), ReadFile(p), true, &title_);
  Expand(p, cards, 0);
  CheckFunctions();
  out_.lines.insert(out_.lines.begin(), title_.empty() ? SafeTitle("") : title_);
  return std::move(out_);
}

void Reader::Expand(const fs::path& file, const std::vector<Card>& cards, int depth) {
  for (const Card& c : cards) {
    if (c.pieces[0][0] == '.') DotCard(file, c, depth);
    else Element(file, c);
  }
}

void Reader::Element(const fs::path& file, const Card& c) {
  const std::string w = c.word();
  if (kCommandWords.count(w)) Fail(file, c, "'" + w + "' is a simulator command, not a circuit element");
  const char k = w.empty() ? '\0' : w[0];
  if (k == 'a')
    Fail(file, c, "XSPICE code-model devices ('A' lines, e.g. filesource, which reads files) are not allowed");
  if (k == 'n') Fail(file, c, "'N' devices (OSDI/Verilog-A and numerical device models) are not allowed");
  if (k == '\0' || std::strchr(kDeviceLetters, k) == nullptr)
    Fail(file, c, "not a circuit line (an element line starts with a device letter: B C D E F G H I J K L M O Q R "
                  "S T U V W X Y Z)");
  // ngspice drops quotes and reads '*', ',' and the like in a name its own
  // way, so the element it lists would not be the one vetted here (found by
  // tests/fuzz/fuzz_netlist_reader: 't*"' listed as 't*').
  if (w.find_first_not_of(kNameCharacters) != std::string::npos)
    Fail(file, c, "element name '" + Quote(w) + "' may hold only letters, digits and _ . # : - [ ] < >");
  if (const std::string why = ExternalSourceProblem(c.text()); !why.empty()) Fail(file, c, why);
  Emit(file, c);
}

void Reader::DotCard(const fs::path& file, const Card& c, int depth) {
  const std::string w = c.word();
  if (w == ".include" || w == ".inc") return Include(file, c, depth);
  if (w == ".lib") return Library(file, c, depth);
  if (w.rfind(".inc", 0) == 0 || w.rfind(".lib", 0) == 0)
    Fail(file, c, "'" + w + "' is read by ngspice as an include; write '.include FILE' or '.lib FILE SECTION'");
  if (w.rfind(".control", 0) == 0 || w == ".endc")
    Fail(file, c, "'.control' blocks run simulator commands and are not allowed in a circuit netlist");
  if (w == ".end") return;  // in an included file: skipped, as ngspice does
  if (w == ".title") {
    title_ = SafeTitle(c.rest());
    return;
  }
  if (w == ".model") CheckModel(file, c);
  else if (w == ".options" || w == ".option" || w == ".opt") CheckOptions(file, c);
  else if (!kPlainCards.count(w))
    Fail(file, c, "'" + w + "' is not a card seedsim accepts in a circuit netlist (accepted: .subckt .ends .model "
                  ".param .func .global .options .ic .nodeset .temp .title .include .lib .end)");
  Emit(file, c);
}

// Confines an included file and puts it on the include chain: a file (or a
// library section, `section` non-empty) may not include itself.
fs::path Reader::Enter(const fs::path& file, const Card& c, const std::string& target, const std::string& section,
                       int depth) {
  if (depth + 1 > kMaxIncludeDepth) Fail(file, c, "includes nested more than 8 deep");
  if (++expansions_ > kMaxExpansions) Fail(file, c, "more than 256 includes in all");
  const fs::path inc = Confine(target, {file.parent_path()}, roots_, Site{file.string(), c.line}, "included file");
  const std::string key = inc.string() + (section.empty() ? "" : " section " + Lower(section));
  if (std::find(stack_.begin(), stack_.end(), key) != stack_.end())
    throw NetlistProblem(file.string(), c.line, "includes " + key + ", which includes it again (include cycle)");
  if (std::find(out_.files.begin(), out_.files.end(), inc.string()) == out_.files.end()) {
    if (out_.files.size() >= kMaxFiles) Fail(file, c, "more than 64 included files");
    out_.files.push_back(inc.string());
  }
  stack_.push_back(key);
  return inc;
}

void Reader::Include(const fs::path& file, const Card& c, int depth) {
  std::string target, tail;
  SplitTarget(c.rest(), &target, &tail);
  if (target.empty()) Fail(file, c, "'" + c.word() + "' without a file");
  if (!tail.empty()) Fail(file, c, "text after the included file's name");
  const fs::path inc = Enter(file, c, target, "", depth);
  std::string unused;
  Expand(inc, Split(inc.string(), ReadFile(inc), false, &unused), depth + 1);
  stack_.pop_back();
}

void Reader::Library(const fs::path& file, const Card& c, int depth) {
  std::string target, section;
  SplitTarget(c.rest(), &target, &section);
  if (target.empty()) Fail(file, c, "'.lib' without a file");
  if (section.empty())
    Fail(file, c, "'.lib NAME' (a section definition) is only accepted inside a library file read with "
                  "'.lib FILE SECTION'");
  if (section.find_first_of(" \t") != std::string::npos) Fail(file, c, "'.lib FILE SECTION' takes one section name");
  const fs::path lib = Enter(file, c, target, section, depth);
  std::string unused;
  const std::vector<Card> cards = Split(lib.string(), ReadFile(lib), false, &unused);
  Expand(lib, Section(lib, cards, section, file, c), depth + 1);
  stack_.pop_back();
}

// The cards between ".lib NAME" and ".endl" of a library file.
std::vector<Card> Reader::Section(const fs::path& lib, const std::vector<Card>& cards, const std::string& name,
                                  const fs::path& file, const Card& ref) const {
  std::vector<Card> out;
  const Card* start = nullptr;
  for (const Card& k : cards) {
    if (!start) {
      if (k.word() == ".lib" && Lower(k.rest()) == Lower(name)) start = &k;
      continue;
    }
    if (k.word() == ".endl") return out;
    out.push_back(k);
  }
  if (!start) Fail(file, ref, "library file " + lib.string() + " has no section '" + Quote(name) + "'");
  throw NetlistProblem(lib.string(), start->line, "section '" + Quote(name) + "' has no '.endl'");
}

void Reader::CheckModel(const fs::path& file, const Card& c) const {
  std::istringstream ss(c.rest());
  std::string name, type;
  ss >> name >> type;
  if (name.find('(') != std::string::npos) type.clear();  // ".model name(...": no type
  type = Lower(type.substr(0, type.find('(')));
  if (name.empty() || type.empty()) Fail(file, c, "'.model' needs a name and a device type");
  if (!kModelTypes.count(type))
    Fail(file, c, "model type '" + Quote(type) + "' is not accepted (plain SPICE devices only: r c l d npn pnp "
                  "lpnp nmos pmos vdmos njf pjf nmf pmf sw csw ltra urc txl)");
}

void Reader::CheckOptions(const fs::path& file, const Card& c) const {
  std::string s;  // the options with no blanks around '='
  const std::string rest = c.rest();
  for (std::size_t i = 0; i < rest.size(); ++i) {
    if (Blank(rest[i])) {
      std::size_t j = i;
      while (j < rest.size() && Blank(rest[j])) ++j;
      if ((j < rest.size() && rest[j] == '=') || (!s.empty() && s.back() == '=')) {
        i = j - 1;
        continue;
      }
    }
    s += rest[i];
  }
  std::istringstream ss(s);
  std::string tok;
  while (ss >> tok) {
    const std::size_t eq = tok.find('=');
    const std::string name = Lower(tok.substr(0, eq));
    if (!kOptionNames.count(name)) Fail(file, c, "option '" + Quote(name) + "' is not a simulator option seedsim accepts");
    if (eq == std::string::npos) continue;
    const std::string value = tok.substr(eq + 1);
    const bool ok = !value.empty() && std::all_of(value.begin(), value.end(), [](char ch) {
      return IdentChar(ch) || ch == '.' || ch == '+' || ch == '-';
    });
    if (!ok) Fail(file, c, "option '" + name + "' needs a number or a word as its value");
  }
}

// Functions (.func NAME(ARGS) BODY, .param NAME(ARGS) = BODY) must not call
// themselves, directly or through others.
void Reader::CheckFunctions() const {
  std::map<std::string, std::pair<const Emitted*, std::set<std::string>>> funcs;
  for (const Emitted& e : emitted_) {
    if (e.word != ".func" && e.word != ".param") continue;
    std::string name, body;
    const std::string rest = Trim(e.text.substr(e.word.size()));
    if (!FunctionForm(rest, &name, &body)) {
      if (e.word == ".func") throw NetlistProblem(e.file, e.line, "'.func' needs NAME(ARGS) BODY: " + Quote(e.text));
      continue;
    }
    funcs[name] = {&e, Calls(body)};
  }
  std::map<std::string, int> state;  // 1 on the path, 2 done
  std::vector<std::string> path;
  std::function<void(const std::string&)> visit = [&](const std::string& f) {
    state[f] = 1;
    path.push_back(f);
    for (const std::string& g : funcs[f].second) {
      if (!funcs.count(g)) continue;
      if (state[g] == 1) {
        std::string chain;
        for (auto it = std::find(path.begin(), path.end(), g); it != path.end(); ++it) chain += *it + " -> ";
        const Emitted& e = *funcs[g].first;
        throw NetlistProblem(e.file, e.line, "function '" + g + "' calls itself (" + chain + g +
                                                 "); recursive functions crash ngspice and are refused: " +
                                                 Quote(e.text));
      }
      if (state[g] == 0) visit(g);
    }
    path.pop_back();
    state[f] = 2;
  };
  for (const auto& [name, def] : funcs)
    if (state[name] == 0) visit(name);
}

void Reader::Emit(const fs::path& file, const Card& c) {
  for (std::size_t i = 0; i < c.pieces.size(); ++i) {
    out_.lines.push_back(i == 0 ? c.pieces[0] : "+ " + c.pieces[i]);
    bytes_ += out_.lines.back().size() + 1;
  }
  if (bytes_ > 4 * kMaxNetlistBytes) Fail(file, c, "the expanded netlist exceeds 4 MiB");
  emitted_.push_back({file.string(), c.line, c.word(), c.text()});
}

}  // namespace

ExpandedNetlist ExpandNetlist(const std::string& value, const std::vector<std::string>& root_names) {
  std::vector<fs::path> roots;
  for (const auto& r : root_names) {
    fs::path c = CanonicalRoot(r);
    if (!c.empty()) roots.push_back(c);
  }
  if (roots.empty()) throw NetlistProblem("no allowed folder exists for the netlist");
  return Reader(std::move(roots)).Read(value);
}

std::string ExternalSourceProblem(const std::string& line) {
  // ngspice's tokens: separated by blanks, '=', ',', '(' and ')'.
  std::vector<std::string> tokens;
  std::string tok;
  for (char ch : line + " ") {
    if (Blank(ch) || ch == '=' || ch == ',' || ch == '(' || ch == ')') {
      if (!tok.empty()) tokens.push_back(Lower(tok));
      tok.clear();
    } else {
      tok += ch;
    }
  }
  if (tokens.empty() || (tokens[0][0] != 'v' && tokens[0][0] != 'i')) return "";
  if (std::find(tokens.begin() + 1, tokens.end(), "external") == tokens.end()) return "";
  if (tokens.size() >= 4 && tokens[3] == "external") return "";
  return "an EXTERNAL source is written 'Vname n+ n- external' (a value before 'external', e.g. 'dc 1', '1' or "
         "'{p}', crashes libngspice 39.3)";
}

std::vector<std::string> ExternalSourceNames(const std::vector<std::string>& lines) {
  std::vector<std::string> logical;
  for (const std::string& l : lines) {
    const std::string t = Lower(Trim(l));
    if (!t.empty() && t[0] == '+' && !logical.empty()) logical.back() += " " + t.substr(1);
    else logical.push_back(t);
  }
  std::vector<std::string> names;
  for (std::size_t i = 1; i < logical.size(); ++i) {  // line 0 is the title
    std::istringstream ss(logical[i]);
    std::string name, tok;
    if (!(ss >> name) || (name[0] != 'v' && name[0] != 'i')) continue;
    while (ss >> tok)
      if (tok == "external") {
        names.push_back(name);
        break;
      }
  }
  return names;
}

}  // namespace seedsim::spice
