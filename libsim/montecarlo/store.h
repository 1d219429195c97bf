// seedsim::montecarlo::Store — the durable results of a Monte Carlo run in
// SQLite (WAL journal, synchronous = FULL): one row per sample (and per GUM
// sensitivity run), each committed in its own transaction, so a run killed at
// any moment keeps every finished sample and loses only those in flight.
// A `meta` table (the run record) says what the run is (scene hash, seed,
// samples, sampling, shard): it is written in the transaction that creates
// the tables (OpenRun), so a store never holds samples without it; a resumed
// or merged run must match it.
//
// Stores given to `merge` are untrusted: they are opened read-only
// (Mode::kReadOnly: nothing is created or switched, read-only files work),
// with SQLite's defensive and untrusted-schema settings, and `meta` and
// `samples` must be plain tables (no views). Their records are checked
// against the plan (RecordProblem) by the merge.
//
// Thread-safety: one Store per thread (or process).
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "montecarlo/record.h"

struct sqlite3;

namespace seedsim::montecarlo {

// A store (or output folder) that cannot be used: another run's, malformed,
// locked. The message names the file.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Store {
 public:
  enum class Mode { kReadWrite, kReadOnly };
  // Opens `path` (kReadWrite creates the file when missing; no tables are
  // created until OpenRun). Throws StoreError.
  explicit Store(const std::string& path, Mode mode = Mode::kReadWrite);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // The run record (empty when the store has none).
  std::map<std::string, std::string> Meta();
  // In one transaction: a new store gets its tables and `meta`; an existing
  // one must have a run record. Returns the stored run record (== meta when
  // new). Throws StoreError for a store with tables but no run record.
  std::map<std::string, std::string> OpenRun(const std::map<std::string, std::string>& meta);
  // Journal for a store written whole and then renamed into place (merge):
  // rollback journal, synchronous = NORMAL (commits still durable on close).
  void UseBulkJournal();

  // kind: "mc" (a sample) or "gum" (a sensitivity run). Inserting an index
  // already present is an error (nothing is ever counted twice).
  void Insert(const std::string& kind, const SampleRecord& r);
  // Many records in one transaction.
  void InsertBatch(const std::string& kind, const std::vector<const SampleRecord*>& rows);
  std::set<std::int64_t> Indices(const std::string& kind);  // empty when there is no samples table
  // By index; at most max_rows (StoreError beyond). Throws StoreError naming
  // the file and the row for a record that does not parse.
  std::vector<SampleRecord> Load(const std::string& kind, std::uint64_t max_rows = UINT64_MAX);
  // Folds the WAL into the main file (before the file is replaced).
  void Checkpoint();
  const std::string& path() const { return path_; }

 private:
  void Open(bool immutable);
  void Exec(const std::string& sql);
  bool HasTable(const std::string& name);  // throws StoreError when `name` is not a plain table
  sqlite3* db_ = nullptr;
  std::string path_;
  Mode mode_;
};

// An exclusive lock on an output folder (flock on DIR/.seedsim.lock), held
// for the object's lifetime and released by the kernel when the process (and
// its forked workers) die. Throws StoreError when another process holds it.
class FolderLock {
 public:
  explicit FolderLock(const std::string& dir);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

// Vectors of doubles as text, every value round-tripping exactly ("%.17g",
// "nan"), separated by ';'.
std::string JoinDoubles(const std::vector<double>& v);
std::vector<double> SplitDoubles(const std::string& s);

// One sample as a line of text (for the worker protocol and the store):
// exact round trip. DeserializeRecord throws std::invalid_argument for text
// that is not a record (never anything else).
std::string SerializeRecord(const SampleRecord& r);
SampleRecord DeserializeRecord(const std::string& s);

// What a record of one run must look like (from the plan, see runner.cc).
struct RecordShape {
  std::size_t values = 0;      // toleranced inputs
  std::size_t points = 0;      // readings per sample
  std::size_t validation = 0;  // validation points (error arrays)
  std::int64_t max_index = 0;  // indices are 0 .. max_index - 1
};

// Empty when record `r` fits `shape`, else the reason: index in range,
// status "ok" or "failed", arrays of the plan's sizes (a failed record may
// have its result arrays empty), every number finite (NaN only where a value
// was not computed; never in the drawn values), attempts and unsettled in
// range; and, when `expected_values` is given, the drawn values exactly those.
std::string RecordProblem(const RecordShape& shape, const SampleRecord& r,
                          const std::vector<double>* expected_values = nullptr);

}  // namespace seedsim::montecarlo
