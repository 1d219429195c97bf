// libFuzzer target: the netlist reader/expander (spice/netlist_reader.h) on
// arbitrary files, with a differential check against the real libngspice.
//
// The input is up to three files separated by a line "---": the bench
// (bench.cir), then inc1.cir and inc2.lib, which the bench may include. They
// lie in a private folder (the only allowed root) that also holds the real
// netlists (netlists/*.cir, so ".include chain.cir" works), a symlink to a
// file outside the root and a subfolder; outside the root lies a file with a
// canary line. A NetlistProblem is the expected answer to bad input.
//
// Checked for an accepted netlist:
//  - the reader's own promises: a "seedsim: " title; every line ASCII
//    without control characters or backticks, at most kMaxLineLength long;
//    no comment, command, .control or include card left; every file listed
//    lies inside the root; the canary never appears (in lines or messages);
//  - for one accepted input in SEEDSIM_FUZZ_DIFFERENTIAL_EVERY (default 32,
//    chosen by a hash of the input, so a finding reproduces; a load into
//    ngspice costs ~30 ms), the differential check: the lines are loaded into libngspice (one
//    engine, private copy) and ngspice's own listing of the circuit it
//    parsed (`listing`) may name no element and no card the reader did not
//    hand over: whatever ngspice parsed came from the reader, never from a
//    file or command ngspice found by itself. A parse error from ngspice is
//    fine (the reader is not a SPICE parser); a crash inside ngspice
//    (SpiceError kCrash, contained by the engine) is reported as a finding.
#include <fcntl.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "spice/engine.h"
#include "spice/netlist_reader.h"

namespace fs = std::filesystem;
using namespace seedsim::spice;

namespace {

const char kCanary[] = "CANARY_OUTSIDE_THE_ROOT_7f3a";

struct World {
  std::string top;   // private mkdtemp folder, removed at exit
  std::string root;  // top/root: the allowed folder
  std::unique_ptr<Engine> engine;
  bool differential = true;
  unsigned differential_every = 32;
  bool canary_in_input = false;
};

World* g_world = nullptr;

void RemoveWorld() {
  if (!g_world) return;
  std::error_code ec;
  fs::remove_all(g_world->top, ec);
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << bytes;
}

World& TheWorld() {
  if (g_world) return *g_world;
  g_world = new World;
  // Three files are written per input: a memory file system when there is
  // one (twice the executions of ext4's truncates), else $TMPDIR.
  const char* tmp = std::getenv("TMPDIR");
  std::string base = tmp && *tmp ? tmp : "/tmp";
  if (::access("/dev/shm", W_OK) == 0 && !std::getenv("SEEDSIM_FUZZ_KEEP_TMPDIR")) base = "/dev/shm";
  std::string tmpl = base + "/seedsim-fuzz-netlist-XXXXXX";
  if (!mkdtemp(tmpl.data())) std::abort();
  g_world->top = tmpl;
  std::atexit(RemoveWorld);
  g_world->root = g_world->top + "/root";
  fs::create_directories(g_world->root + "/sub");
  fs::create_directories(g_world->top + "/outside");
  WriteFile(g_world->top + "/outside/secret.cir", std::string("r1 a b 1k ") + kCanary + "\n" + kCanary + " 1 0 1\n");
  WriteFile(g_world->top + "/outside/evil.inc", std::string("rcanary ") + kCanary + " 0 1\n");
  fs::create_symlink(g_world->top + "/outside/secret.cir", g_world->root + "/link.cir");
  WriteFile(g_world->root + "/sub/plain.inc", "rsub a 0 1k\n");
  for (const auto& e : fs::directory_iterator(SEEDSIM_FUZZ_NETLISTS))
    if (e.path().extension() == ".cir") fs::copy_file(e.path(), g_world->root + "/" + e.path().filename().string());
  if (const char* d = std::getenv("SEEDSIM_FUZZ_NO_NGSPICE")) g_world->differential = *d == '\0' || *d == '0';
  if (const char* d = std::getenv("SEEDSIM_FUZZ_DIFFERENTIAL_EVERY"); d && std::atoi(d) > 0)
    g_world->differential_every = unsigned(std::atoi(d));
  if (g_world->differential) {
    Engine::Options o;
    o.max_wall_s = 5.0;
    g_world->engine = std::make_unique<Engine>(o);
  }
  return *g_world;
}

bool HasCanary(const World& w, const std::string& text) {
  return !w.canary_in_input && text.find(kCanary) != std::string::npos;
}

[[noreturn]] void Finding(const std::string& what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_netlist_reader: %s\n%s\n", what.c_str(), detail.c_str());
  std::abort();
}

std::string Lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string FirstWord(const std::string& line) {
  std::istringstream ss(line);
  std::string w;
  ss >> w;
  return Lower(w.substr(0, w.find_first_of("(=")));
}

// The reader's own promises about an accepted netlist.
void CheckAccepted(const World& w, const ExpandedNetlist& n) {
  if (n.lines.empty() || n.lines[0].rfind("seedsim: ", 0) != 0) Finding("title not sanitised", n.lines.empty() ? "" : n.lines[0]);
  for (const std::string& f : n.files)
    if (f.rfind(w.root + "/", 0) != 0) Finding("a file outside the root was read", f);
  static const std::set<std::string> kCards = {".subckt", ".ends", ".model", ".param", ".func", ".global",
                                               ".options", ".option", ".opt", ".ic", ".nodeset", ".temp"};
  for (std::size_t i = 0; i < n.lines.size(); ++i) {
    const std::string& l = n.lines[i];
    if (HasCanary(w, l)) Finding("canary from outside the root in the lines", l);
    if (l.size() > kMaxLineLength + 2) Finding("over-long line", l.substr(0, 200));
    for (char ch : l) {
      const unsigned char c = static_cast<unsigned char>(ch);
      if ((c < 0x20 && c != '\t') || c >= 0x7f || c == '`') Finding("bad character in a line", l.substr(0, 200));
    }
    if (i == 0) continue;
    const std::string word = FirstWord(l);
    if (word.empty()) Finding("empty line handed on", "");
    if (word[0] == '*' || word[0] == 'a' || word[0] == 'n' || word[0] == 'p')
      Finding("comment or refused device handed on", l);
    if (word[0] == '.' && !kCards.count(word)) Finding("card outside the whitelist handed on", l);
    if (word[0] == '+' && i == 1) Finding("continuation with nothing before it", l);
  }
}

// Names ngspice lists: the first word of each line of `listing`, without
// its line number. ngspice prints the deck lower-cased, continuation lines
// joined, .func and .param lines substituted and subcircuits not expanded.
std::set<std::string> ListedNames(const std::vector<std::string>& log) {
  std::set<std::string> names;
  for (const std::string& raw : log) {
    std::istringstream ss(raw);
    std::string first, word;
    if (!(ss >> first)) continue;
    // Listing lines look like "   12 : r1 a b 1k"; anything else is not a card.
    if (first.find_first_not_of("0123456789") != std::string::npos) continue;
    if (!(ss >> word) || word != ":") continue;
    if (!(ss >> word)) continue;
    names.insert(Lower(word.substr(0, word.find_first_of("(="))));
  }
  return names;
}

void Differential(World& w, const ExpandedNetlist& n) {
  std::set<std::string> ours = {FirstWord(n.lines[0])};  // ngspice lists the title too
  std::string joined;
  for (std::size_t i = 1; i < n.lines.size(); ++i) {
    const std::string word = FirstWord(n.lines[i]);
    if (!word.empty() && word[0] != '+') ours.insert(word);
    joined += Lower(n.lines[i]) + "\n";
  }
  try {
    w.engine->LoadCircuit(n.lines);
    w.engine->Command("listing");
  } catch (const SpiceError& e) {
    if (e.kind() == ErrorKind::kCrash) Finding("ngspice crashed on a netlist the reader accepted", e.what());
    if (HasCanary(w, e.what())) Finding("ngspice read a file outside the root", e.what());
    return;  // ngspice refused it: fine
  }
  const std::vector<std::string> log = w.engine->last_log();
  for (const std::string& l : log)
    if (HasCanary(w, l)) Finding("ngspice listed a line from outside the root", l);
  // Cards ngspice adds or rewrites itself.
  static const std::set<std::string> kNgspiceOwn = {".end", ".title", ".global", ".options", ".option", ".param",
                                                     ".func", ".subckt", ".ends", ".model", ".csparam", ".save",
                                                     ".temp", ".ic", ".nodeset", ".opt"};
  for (const std::string& name : ListedNames(log)) {
    if (ours.count(name) || kNgspiceOwn.count(name)) continue;
    // A name the reader did not hand over: ngspice parsed something it found by itself.
    Finding("ngspice lists '" + name + "', which the reader did not hand over", joined.substr(0, 4000));
  }
}

}  // namespace

// ngspice never frees much of what it allocates; its leaks are not findings.
// A small quarantine and no malloc fill: this target allocates much per input.
extern "C" const char* __asan_default_options() {
  return "detect_leaks=0:quarantine_size_mb=16:max_malloc_fill_size=0";
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  World& w = TheWorld();
  const std::string text(reinterpret_cast<const char*>(data), size);
  // The canary checks hold only for inputs that do not write it themselves
  // (libFuzzer learns it from the comparisons).
  w.canary_in_input = text.find(kCanary) != std::string::npos;
  std::vector<std::string> parts;
  std::size_t from = 0;
  while (parts.size() < 2) {
    const std::size_t at = text.find("\n---\n", from);
    if (at == std::string::npos) break;
    parts.push_back(text.substr(from, at - from + 1));
    from = at + 5;
  }
  parts.push_back(text.substr(from));
  const char* names[] = {"bench.cir", "inc1.cir", "inc2.lib"};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string p = w.root + "/" + names[i];
    if (i < parts.size()) WriteFile(p, parts[i]);
    else ::unlink(p.c_str());
  }
  try {
    const ExpandedNetlist n = ExpandNetlist("bench.cir", {w.root});
    CheckAccepted(w, n);
    std::uint32_t hash = 2166136261u;  // FNV-1a of the input
    for (std::size_t i = 0; i < size; ++i) hash = (hash ^ data[i]) * 16777619u;
    if (w.differential && hash % w.differential_every == 0) Differential(w, n);
  } catch (const NetlistProblem& e) {
    if (HasCanary(w, e.what())) Finding("a message quotes a file outside the root", e.what());
  }
  return 0;
}
