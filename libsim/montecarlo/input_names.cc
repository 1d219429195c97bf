#include "montecarlo/input_names.h"

#include <cctype>
#include <map>
#include <vector>

namespace seedsim::montecarlo {

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out(1);
  for (char c : s) {
    if (c == '.') out.emplace_back();
    else out.back() += c;
  }
  return out;
}

// A stage instance of the chain (netlists/chain.cir) by its role.
std::string Stage(const std::string& instance) {
  static const std::map<std::string, std::string> kStages = {
      {"xdiff", "diff amp"}, {"xlpf", "low-pass"}, {"xbias", "bias"}, {"xenv", "envelope"}, {"xrc", "RC output"}};
  const auto it = kStages.find(instance);
  if (it != kStages.end()) return it->second;
  return instance.size() > 1 && (instance[0] == 'x' || instance[0] == 'X') ? instance.substr(1) : instance;
}

std::string Part(std::string element) {
  if (!element.empty()) element[0] = char(std::toupper(static_cast<unsigned char>(element[0])));
  return element;
}

// "r.xchain.xdiff.r2" -> "diff amp R2"; "v.xchain.xenv.xu1.vos" -> "envelope U1 offset".
std::string CircuitName(const std::vector<std::string>& seg) {
  std::vector<std::string> path(seg.begin() + 1, seg.end());
  if (!path.empty() && path.front() == "xchain") path.erase(path.begin());
  if (path.empty()) return "";
  std::string suffix;
  if (seg[0] == "v" && path.size() >= 2 && path.back() == "vos") {  // an op-amp's input offset
    path.pop_back();
    suffix = " offset";
  }
  std::string part = path.back();
  if (part.size() > 1 && part[0] == 'x') part = part.substr(1);  // a subcircuit instance (op-amp xu1)
  path.pop_back();
  std::string name;
  for (const std::string& p : path) {
    if (!name.empty()) name += ' ';
    name += Stage(p);
  }
  return (name.empty() ? "" : name + " ") + Part(part) + suffix;
}

// "natural_freq_hz" -> "natural frequency": unit suffixes dropped, words spelled out.
std::string Words(std::string key) {
  for (const char* unit : {"_v_per_sqrt_hz", "_v_per_n", "_rel", "_hz", "_kg", "_deg", "_mm"}) {
    const std::string u = unit;
    if (key.size() > u.size() && key.compare(key.size() - u.size(), u.size(), u) == 0) {
      key.resize(key.size() - u.size());
      break;
    }
  }
  static const std::map<std::string, std::string> kWords = {{"freq", "frequency"}, {"amp", "amplitude"},
                                                           {"noise", "noise density"}};
  std::string out, word;
  auto flush = [&] {
    const auto it = kWords.find(word);
    if (!out.empty()) out += ' ';
    out += it != kWords.end() ? it->second : word;
    word.clear();
  };
  for (char c : key) {
    if (c == '_') flush();
    else word += c;
  }
  flush();
  return out;
}

}  // namespace

std::string InputLabel(const std::string& target) {
  const std::vector<std::string> seg = Split(target);
  std::string name;
  if (seg.size() >= 3 && seg[0].size() == 1 && std::string("rcvil").find(seg[0][0]) != std::string::npos)
    name = CircuitName(seg);
  else if (target == "diode.is") name = "diode saturation current";
  else if (target == "opamp.gbw") name = "op-amp gain-bandwidth";
  else if (seg.size() == 3 && seg[0] == "sensors" && seg[1] == "mismatch") name = "sensor mismatch: " + Words(seg[2]);
  else if (seg.size() == 2 && seg[0] == "sensors") name = "sensor " + Words(seg[1]);
  else if (seg.size() == 2 && seg[0] == "vibration") name = "vibration " + Words(seg[1]);
  return name.empty() || name == target ? target : name + " (" + target + ")";
}

}  // namespace seedsim::montecarlo
