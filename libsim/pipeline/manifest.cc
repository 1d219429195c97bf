#include "pipeline/manifest.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pipeline/pipeline.h"
#include "seedsim/version.h"

namespace seedsim::pipeline {

namespace fs = std::filesystem;

namespace {

constexpr const char* kAdvice = "give a new or empty folder, or remove it";

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// "<name>.tmp<digits>" with <name> listed (or the manifest): WriteFileAtomically's leftover.
bool IsTempOfListed(const std::string& n, const std::set<std::string>& listed) {
  const auto pos = n.rfind(".tmp");
  if (pos == std::string::npos || pos + 4 == n.size()) return false;
  for (std::size_t i = pos + 4; i < n.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(n[i]))) return false;
  const std::string base = n.substr(0, pos);
  return base == kManifestName || listed.count(base) > 0;
}

// Entries of `dir` (names, sorted); throws OutputRefused when it cannot be read.
std::vector<std::string> Entries(const std::string& dir, const std::string& what) {
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    names.push_back(it->path().filename().string());
  if (ec)
    throw OutputRefused(what + ": cannot read " + Quote(dir) + ": " + ec.message(), dir, "");
  std::sort(names.begin(), names.end());
  return names;
}

std::set<std::string> Listed(const std::string& dir, const std::string& what) {
  const fs::path m = fs::path(dir) / kManifestName;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(m, ec))) return {};
  if (!fs::is_regular_file(fs::symlink_status(m, ec)))
    throw OutputRefused(what + ": " + Quote(dir) + " holds " + Quote(kManifestName) +
                            ", which is not a file seedsim wrote; " + kAdvice,
                        dir, kManifestName);
  std::ifstream in(m, std::ios::binary);
  std::set<std::string> out;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (!j.is_object() || !j.contains("files") || !j.at("files").is_array()) throw std::runtime_error("no file list");
    for (const auto& f : j.at("files")) {
      const std::string n = f.get<std::string>();
      if (n.empty() || n == "." || n == ".." || n.find('/') != std::string::npos) throw std::runtime_error("bad name");
      out.insert(n);
    }
  } catch (const std::exception& e) {
    throw OutputRefused(what + ": " + Quote(dir) + ": " + kManifestName + " is not a seedsim manifest (" + e.what() +
                            "); " + kAdvice,
                        dir, kManifestName);
  }
  return out;
}

}  // namespace

std::vector<std::string> ManifestFiles(const std::string& dir) {
  const auto s = Listed(dir, "output folder");
  return {s.begin(), s.end()};
}

void CheckOwnedFolder(const std::string& dir, const std::string& what) {
  std::error_code ec;
  const auto st = fs::status(dir, ec);
  if (!fs::exists(st)) return;
  if (!fs::is_directory(st)) throw OutputRefused(what + ": " + Quote(dir) + " exists and is not a folder", dir, "");
  const auto names = Entries(dir, what);
  if (names.empty()) return;
  const auto listed = Listed(dir, what);
  for (const auto& n : names) {
    if (n == kManifestName || listed.count(n) || IsTempOfListed(n, listed)) continue;
    throw OutputRefused(what + ": " + Quote(dir) + " holds " + Quote(n) + ", which seedsim did not write (" +
                            (listed.empty() && !fs::exists(fs::path(dir) / kManifestName)
                                 ? std::string("the folder has no ") + kManifestName
                                 : std::string("not listed in its ") + kManifestName) +
                            "); seedsim replaces only folders it wrote; " + kAdvice,
                        dir, n);
  }
}

void CheckOwnedFiles(const std::string& dir, const std::vector<std::string>& names, const std::string& what) {
  std::error_code ec;
  const auto st = fs::status(dir, ec);
  if (!fs::exists(st)) return;
  if (!fs::is_directory(st)) throw OutputRefused(what + ": " + Quote(dir) + " exists and is not a folder", dir, "");
  const auto listed = Listed(dir, what);
  for (const auto& n : names) {
    if (listed.count(n) || !fs::exists(fs::symlink_status(fs::path(dir) / n, ec))) continue;
    throw OutputRefused(what + ": " + Quote(dir) + " holds " + Quote(n) + ", which seedsim did not write (not listed in " +
                            Quote((fs::path(dir) / kManifestName).string()) +
                            "); seedsim overwrites only files it wrote; move or remove it",
                        dir, n);
  }
}

void WriteManifest(const std::string& dir, std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  names.erase(std::remove(names.begin(), names.end(), std::string(kManifestName)), names.end());
  const nlohmann::json j = {{"format", 1}, {"seedsim_version", kVersion}, {"files", names}};
  WriteFileAtomically((fs::path(dir) / kManifestName).string(), j.dump(2) + "\n");
}

void WriteManifestOfContents(const std::string& dir) { WriteManifest(dir, Entries(dir, "output folder")); }

void ClaimOutputFolder(const std::string& dir, const std::vector<std::string>& names, const std::string& what) {
  CheckOwnedFolder(dir, what);
  fs::create_directories(dir);
  const auto listed = Listed(dir, what);
  std::vector<std::string> all(listed.begin(), listed.end());
  all.insert(all.end(), names.begin(), names.end());
  WriteManifest(dir, all);
}

}  // namespace seedsim::pipeline
