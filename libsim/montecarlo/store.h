// seedsim::montecarlo::Store — the durable results of a Monte Carlo run in
// SQLite (WAL journal, synchronous = FULL): one row per sample (and per GUM
// sensitivity run), each committed in its own transaction, so a run killed at
// any moment keeps every finished sample and loses only those in flight.
// A `meta` table records what the run is (scene hash, seed, samples,
// sampling, shard): a resumed or merged run must match it.
//
// Thread-safety: one Store per thread (or process).
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <seedsim/montecarlo/sample.h>

struct sqlite3;

namespace seedsim::montecarlo {

class Store {
 public:
  // Opens (creating if needed) DIR/results.sqlite. Throws std::runtime_error.
  explicit Store(const std::string& path);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  std::map<std::string, std::string> Meta();
  void SetMeta(const std::map<std::string, std::string>& meta);  // one transaction

  // kind: "mc" (a sample) or "gum" (a sensitivity run). Inserting an index
  // already present is an error (nothing is ever counted twice).
  void Insert(const std::string& kind, const SampleRecord& r);
  std::set<std::int64_t> Indices(const std::string& kind);
  std::vector<SampleRecord> Load(const std::string& kind);  // by index

 private:
  void Exec(const std::string& sql);
  sqlite3* db_ = nullptr;
  std::string path_;
};

// Vectors of doubles as text, every value round-tripping exactly ("%.17g",
// "nan"), separated by ';'.
std::string JoinDoubles(const std::vector<double>& v);
std::vector<double> SplitDoubles(const std::string& s);

// One sample as a line of text (for the worker protocol): exact round trip.
std::string SerializeRecord(const SampleRecord& r);
SampleRecord DeserializeRecord(const std::string& s);

}  // namespace seedsim::montecarlo
