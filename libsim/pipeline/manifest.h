// seedsim::pipeline — the mark seedsim leaves in every output folder it
// writes, so that it only ever replaces or overwrites its own files.
//
// The mark is a file ".seedsim-manifest.json" in the folder:
//   {"format": 1, "seedsim_version": "...", "files": ["name", ...]}
// "files" lists the folder's entries (top-level names; a listed sub-folder is
// seedsim's with everything in it) that seedsim wrote. It is written last.
//
// A folder is seedsim's to replace (OutputFolder) or to write into
// (ClaimOutputFolder) when it does not exist, is empty, or holds a manifest
// that parses and lists every entry in it. A leftover temporary file of
// WriteFileAtomically ("<listed name>.tmp<digits>") counts as listed.
// Anything else is refused with OutputRefused naming the folder and the first
// foreign entry (in name order), so a user file added later is never removed.
//
// Thread-safety: the functions touch only the given folder; callers writing
// one folder from several threads or processes must serialise themselves.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace seedsim::pipeline {

inline constexpr const char* kManifestName = ".seedsim-manifest.json";

// An output location seedsim will not write: it holds something seedsim did
// not write (or is not a folder). what() names the folder and the entry.
struct OutputRefused : std::runtime_error {
  OutputRefused(const std::string& message, std::string folder, std::string entry)
      : std::runtime_error(message), folder(std::move(folder)), entry(std::move(entry)) {}
  std::string folder;  // as given
  std::string entry;   // the first foreign entry's name; empty when `folder` is not a folder
};

// The names `dir`'s manifest lists; empty when it has none. Throws
// OutputRefused when the manifest exists but does not parse.
std::vector<std::string> ManifestFiles(const std::string& dir);

// Throws OutputRefused unless `dir` is seedsim's (see above). `what` starts
// the message (e.g. "--out"); the message ends with what the user can do.
void CheckOwnedFolder(const std::string& dir, const std::string& what = "output folder");

// For a folder shared with the user's own files (calibrate --tables): throws
// OutputRefused when one of `names` exists in `dir` and the manifest does not
// list it. Other entries are not looked at.
void CheckOwnedFiles(const std::string& dir, const std::vector<std::string>& names,
                     const std::string& what = "output folder");

// Writes `dir`'s manifest (atomically) listing `names` (sorted, duplicates
// and the manifest itself dropped).
void WriteManifest(const std::string& dir, std::vector<std::string> names);

// Writes `dir`'s manifest listing every entry now in it.
void WriteManifestOfContents(const std::string& dir);

// A folder written in place (montecarlo --out, merge --out, bench --out):
// checks it with CheckOwnedFolder, creates it, and writes a manifest listing
// what it already lists plus `names`, the entries the command will write, so
// that a run killed half-way leaves a folder it can be rerun on.
void ClaimOutputFolder(const std::string& dir, const std::vector<std::string>& names,
                       const std::string& what = "--out");

}  // namespace seedsim::pipeline
