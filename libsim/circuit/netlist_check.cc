#include "circuit/netlist_check.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "circuit/data_dir.h"

namespace seedsim::circuit {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxIncludeDepth = 8;
constexpr std::size_t kMaxFiles = 64;

std::string Lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A line of a confined file for an error message: printable ASCII only, cut.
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

// Resolves `value` against `bases` in order; the result must exist, be inside
// one of `roots` and be a regular file within the size cap.
fs::path Confine(const std::string& value, const std::vector<fs::path>& bases, const std::vector<fs::path>& roots,
                 const std::string& what) {
  if (value.empty()) throw NetlistProblem(what + ": empty path");
  if (value.find('\0') != std::string::npos) throw NetlistProblem(what + ": path contains a NUL byte");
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
      throw NetlistProblem(what + " '" + Quote(value) + "' resolves outside the allowed folders (" + allowed +
                           "): refused");
    struct stat st;
    if (::stat(canon.c_str(), &st) != 0) continue;
    if (!S_ISREG(st.st_mode)) throw NetlistProblem(what + " '" + Quote(value) + "' is not a regular file: refused");
    if (std::size_t(st.st_size) > kMaxNetlistBytes)
      throw NetlistProblem(what + " '" + Quote(value) + "' is " + std::to_string(st.st_size) +
                           " bytes, more than the limit of " + std::to_string(kMaxNetlistBytes));
    return canon;
  }
  throw NetlistProblem(what + " '" + Quote(value) + "' not found (looked in " + allowed + ")");
}

// Control-language words that have no place in a circuit description.
const std::set<std::string> kCommandWords = {"shell", "source", "quit", "exit", "cd", "exec", "load", "write",
                                             "wrdata", "wrs2p", "set", "unset", "alias", "run", "control",
                                             "listing", "echo", "print", "plot", "edit", "rusage", "codemodel",
                                             "use", "bg", "reset", "remcirc", "destroy"};

void CheckFile(const fs::path& file, const std::vector<fs::path>& roots, int depth, std::vector<std::string>& seen,
               std::vector<std::string>& stack) {
  if (std::find(stack.begin(), stack.end(), file.string()) != stack.end())
    throw NetlistProblem(stack.back() + ": includes " + file.string() + ", which includes it again (include cycle)");
  if (std::find(seen.begin(), seen.end(), file.string()) != seen.end()) return;  // included twice: fine, once checked
  if (seen.size() >= kMaxFiles) throw NetlistProblem(file.string() + ": more than 64 included files");
  seen.push_back(file.string());
  std::ifstream in(file, std::ios::binary);
  if (!in) throw NetlistProblem(file.string() + ": cannot read");
  std::string line;
  int n = 0;
  auto fail = [&](const std::string& why) {
    throw NetlistProblem(file.string() + ":" + std::to_string(n) + ": " + why + ": " + Quote(line));
  };
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::string l = Lower(line);
    const std::size_t lead = l.find_first_not_of(" \t");
    if (lead == std::string::npos) continue;
    l.erase(0, lead);
    if (n == 1 && l.rfind("*ng_script", 0) == 0) fail("a '*ng_script' file is a command script, not a circuit");
    if (l[0] == '*') continue;  // comment
    for (char ch : line) {
      const unsigned char c = static_cast<unsigned char>(ch);
      if ((c < 0x20 && c != '\t') || c == 0x7f) fail("control character in a netlist line");
      if (c == '`') fail("backtick (command substitution) not allowed in a netlist");
    }
    std::istringstream ss(l);
    std::string word;
    ss >> word;
    if (word == ".control" || word == ".endc" || word == ".exec" || word.rfind(".control", 0) == 0)
      fail("'.control' blocks run simulator commands and are not allowed in a circuit netlist");
    if (kCommandWords.count(word)) fail("'" + word + "' is a simulator command, not a circuit element");
    if (word == ".include" || word == ".inc" || word == ".lib") {
      std::istringstream os(line.substr(lead));
      std::string directive, target, section;
      os >> directive >> target >> section;
      // `.lib name` alone opens a section inside a library file (until .endl);
      // `.lib file section` and `.include file` read a file.
      if (word == ".lib" && section.empty()) continue;
      if (target.size() >= 2 && (target.front() == '"' || target.front() == '\'') && target.back() == target.front())
        target = target.substr(1, target.size() - 2);
      if (target.empty()) fail("'" + word + "' without a file");
      if (depth + 1 > kMaxIncludeDepth) fail("includes nested more than 8 deep");
      const fs::path inc =
          Confine(target, {file.parent_path()}, roots, file.string() + ":" + std::to_string(n) + ": included file");
      stack.push_back(file.string());
      CheckFile(inc, roots, depth + 1, seen, stack);
      stack.pop_back();
    }
  }
}

}  // namespace

CheckedNetlist CheckNetlist(const std::string& value, const std::vector<std::string>& root_names) {
  std::vector<fs::path> roots;
  for (const auto& r : root_names) {
    fs::path c = CanonicalRoot(r);
    if (!c.empty()) roots.push_back(c);
  }
  if (roots.empty()) throw NetlistProblem("no allowed folder exists for the netlist");
  CheckedNetlist out;
  const fs::path p = Confine(value, roots, roots, "netlist");
  std::vector<std::string> stack;
  CheckFile(p, roots, 0, out.files, stack);
  out.path = p.string();
  return out;
}

CheckedNetlist CheckSceneNetlist(const std::string& value, const std::string& scene_path) {
  std::vector<std::string> roots = {DataDir()};
  const fs::path scene_dir = fs::absolute(fs::path(scene_path)).parent_path();
  roots.push_back(scene_dir.string());
  return CheckNetlist(value, roots);
}

}  // namespace seedsim::circuit
