#include "scene/param_name.h"

#include <cctype>
#include <cstdio>

namespace seedsim::scene {

namespace {
bool SegmentChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}
}  // namespace

bool IsAlterableDeviceLetter(char letter) {
  switch (std::tolower(static_cast<unsigned char>(letter))) {
    case 'r': case 'c': case 'l': case 'v': case 'i': return true;
    default: return false;
  }
}

std::string Printable(std::string_view text, std::size_t max) {
  std::string out;
  for (std::size_t i = 0; i < text.size() && out.size() < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += char(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  if (text.size() > out.size() && out.size() >= max) out += "...";
  return out;
}

std::string ParamNameProblem(std::string_view name) {
  if (name.empty()) return "empty name";
  if (name.size() > kMaxParamNameLength)
    return "name of " + std::to_string(name.size()) + " characters (at most " + std::to_string(kMaxParamNameLength) + ")";
  const char first = name[0];
  if (!((first >= 'a' && first <= 'z') || (first >= 'A' && first <= 'Z')))
    return "must start with a device letter (r, c, l, v, i)";
  if (!IsAlterableDeviceLetter(first))
    return std::string("device letter '") + first + "' has no value `alter` can set (allowed: r, c, l, v, i)";
  bool segment_empty = false;  // the first segment already has its letter
  for (std::size_t i = 1; i < name.size(); ++i) {
    const char c = name[i];
    if (c == '.') {
      if (segment_empty) return "empty segment at position " + std::to_string(i + 1);
      segment_empty = true;
      continue;
    }
    if (!SegmentChar(c))
      return "character '" + Printable(std::string_view(&name[i], 1)) + "' at position " + std::to_string(i + 1) +
             " not allowed (letters, digits, '_' and '.' only)";
    segment_empty = false;
  }
  if (segment_empty) return "ends with '.'";
  // The flattened form "<letter>.<x...>.<element>": the path segments are
  // subcircuit instances (they start with 'x').
  const std::size_t dot = name.find('.');
  if (dot != std::string_view::npos) {
    if (dot != 1) return "a flattened name starts with the single device letter, e.g. \"r.xchain.xdiff.r1\"";
    std::size_t from = 2;
    int path_segments = 0;
    while (true) {
      const std::size_t next = name.find('.', from);
      if (next == std::string_view::npos) break;
      const char s = char(std::tolower(static_cast<unsigned char>(name[from])));
      if (s != 'x') return "subcircuit path segment '" + std::string(name.substr(from, next - from)) + "' must start with 'x'";
      ++path_segments;
      from = next + 1;
    }
    if (path_segments == 0) return "a flattened name needs a subcircuit path, e.g. \"r.xchain.xdiff.r1\"";
    const char e = char(std::tolower(static_cast<unsigned char>(name[from])));
    if (e != char(std::tolower(static_cast<unsigned char>(first))))
      return "element '" + std::string(name.substr(from)) + "' does not start with the device letter '" + first + "'";
  }
  return "";
}

std::string VectorNameProblem(std::string_view name) {
  if (name.empty()) return "empty name";
  if (name.size() > kMaxParamNameLength) return "longer than " + std::to_string(kMaxParamNameLength) + " characters";
  auto node_char = [](char c) { return SegmentChar(c) || c == '.' || c == '#' || c == ':'; };
  std::string_view inner = name;
  const char f = char(std::tolower(static_cast<unsigned char>(name[0])));
  if (name.size() > 3 && (f == 'v' || f == 'i') && name[1] == '(' && name.back() == ')') {
    inner = name.substr(2, name.size() - 3);
    const std::size_t comma = inner.find(',');
    if (f == 'v' && comma != std::string_view::npos) {  // v(a,b): a differential voltage
      for (std::string_view part : {inner.substr(0, comma), inner.substr(comma + 1)}) {
        if (part.empty()) return "empty node in v(a,b)";
        for (char c : part)
          if (!node_char(c)) return "character '" + Printable(std::string_view(&c, 1)) + "' not allowed in a node name";
      }
      return "";
    }
  }
  if (inner.empty()) return "empty node name";
  for (char c : inner)
    if (!node_char(c))
      return "character '" + Printable(std::string_view(&c, 1)) + "' not allowed (letters, digits, _ . # : only)";
  return "";
}

}  // namespace seedsim::scene
