#include "montecarlo/store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <sqlite3.h>

namespace seedsim::montecarlo {

std::string JoinDoubles(const std::vector<double>& v) {
  std::string s;
  char buf[40];
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (std::isnan(v[i])) std::snprintf(buf, sizeof buf, "nan");
    else std::snprintf(buf, sizeof buf, "%.17g", v[i]);
    s += (i ? ";" : "");
    s += buf;
  }
  return s;
}

std::vector<double> SplitDoubles(const std::string& s) {
  std::vector<double> v;
  if (s.empty()) return v;
  const char* const text = s.c_str();  // NUL-terminated: strtod stops at ';' or the end
  std::size_t from = 0;
  while (true) {
    std::size_t to = s.find(';', from);
    if (to == std::string::npos) to = s.size();
    const std::size_t n = to - from;
    if (n == 3 && s.compare(from, 3, "nan") == 0) {
      v.push_back(NAN);
    } else {
      char* end = nullptr;
      const double x = n == 0 ? 0.0 : std::strtod(text + from, &end);
      if (n == 0 || end != text + to || std::isspace(static_cast<unsigned char>(text[from])))
        throw std::invalid_argument("not a number: '" + s.substr(from, std::min<std::size_t>(n, 40)) + "'");
      v.push_back(x);
    }
    if (to == s.size()) break;
    from = to + 1;
  }
  return v;
}

std::string SerializeRecord(const SampleRecord& r) {
  nlohmann::json j;
  j["index"] = r.index;
  j["status"] = r.status;
  j["attempts"] = r.attempts;
  j["reason"] = r.reason;
  j["values"] = JoinDoubles(r.values);
  j["readings"] = JoinDoubles(r.readings_v);
  j["err_nominal"] = JoinDoubles(r.err_nominal_pct);
  j["err_factory"] = JoinDoubles(r.err_factory_pct);
  j["worst"] = JoinDoubles({r.worst_nominal_pct, r.worst_factory_pct});
  j["unsettled"] = r.unsettled;
  j["wall_s"] = r.wall_s;
  return j.dump();
}

namespace {
using nlohmann::json;
const json& Field(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) throw std::invalid_argument(std::string("no field '") + key + "'");
  return *it;
}
std::string Text(const json& j, const char* key) {
  const json& v = Field(j, key);
  if (!v.is_string()) throw std::invalid_argument(std::string("field '") + key + "' is not a string");
  return v.get<std::string>();
}
std::int64_t Integer(const json& j, const char* key, std::int64_t lo, std::int64_t hi) {
  const json& v = Field(j, key);
  if (v.is_number_unsigned()) {
    const std::uint64_t u = v.get<std::uint64_t>();
    if (u <= std::uint64_t(hi) && std::int64_t(u) >= lo) return std::int64_t(u);
  } else if (v.is_number_integer()) {
    const std::int64_t i = v.get<std::int64_t>();
    if (i >= lo && i <= hi) return i;
  } else {
    throw std::invalid_argument(std::string("field '") + key + "' is not an integer");
  }
  throw std::invalid_argument(std::string("field '") + key + "' out of range [" + std::to_string(lo) + ", " +
                              std::to_string(hi) + "]");
}
std::vector<double> Doubles(const json& j, const char* key) {
  try {
    return SplitDoubles(Text(j, key));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("field '") + key + "': " + e.what());
  }
}
}  // namespace

SampleRecord DeserializeRecord(const std::string& s) {
  // Parsed without exceptions (a refused text is the common case for untrusted rows).
  const json j = json::parse(s, nullptr, false);
  if (j.is_discarded()) throw std::invalid_argument("not JSON");
  if (!j.is_object()) throw std::invalid_argument("not a JSON object");
  SampleRecord r;
  r.index = Integer(j, "index", INT64_MIN, INT64_MAX);
  r.status = Text(j, "status");
  r.attempts = int(Integer(j, "attempts", INT32_MIN, INT32_MAX));
  r.reason = Text(j, "reason");
  r.values = Doubles(j, "values");
  r.readings_v = Doubles(j, "readings");
  r.err_nominal_pct = Doubles(j, "err_nominal");
  r.err_factory_pct = Doubles(j, "err_factory");
  const auto w = Doubles(j, "worst");
  if (w.size() != 2) throw std::invalid_argument("field 'worst' needs 2 numbers, has " + std::to_string(w.size()));
  r.worst_nominal_pct = w[0];
  r.worst_factory_pct = w[1];
  r.unsettled = int(Integer(j, "unsettled", INT32_MIN, INT32_MAX));
  const json& wall = Field(j, "wall_s");
  if (!wall.is_number()) throw std::invalid_argument("field 'wall_s' is not a number");
  r.wall_s = wall.get<double>();
  return r;
}

namespace {
bool FiniteOrNan(const std::vector<double>& v) {
  for (double x : v)
    if (std::isinf(x)) return false;
  return true;
}
}  // namespace

std::string RecordProblem(const RecordShape& shape, const SampleRecord& r, const std::vector<double>* expected) {
  if (r.index < 0 || r.index >= shape.max_index)
    return "index " + std::to_string(r.index) + " outside 0.." + std::to_string(shape.max_index - 1);
  if (r.status != "ok" && r.status != "failed") return "status '" + r.status.substr(0, 20) + "' (expected ok or failed)";
  if (r.attempts < 1 || r.attempts > 16) return "attempts " + std::to_string(r.attempts) + " outside 1..16";
  if (r.values.size() != shape.values)
    return std::to_string(r.values.size()) + " drawn values, the plan has " + std::to_string(shape.values);
  for (double x : r.values)
    if (!std::isfinite(x)) return "a drawn value is not finite";
  if (expected && *expected != r.values) return "drawn values are not those of this index, seed and plan";
  const bool empty_ok = r.status == "failed" && r.readings_v.empty() && r.err_nominal_pct.empty() && r.err_factory_pct.empty();
  if (!empty_ok) {
    if (r.readings_v.size() != shape.points)
      return std::to_string(r.readings_v.size()) + " readings, the plan has " + std::to_string(shape.points);
    if (r.err_nominal_pct.size() != shape.validation || r.err_factory_pct.size() != shape.validation)
      return "error arrays of " + std::to_string(r.err_nominal_pct.size()) + " and " +
             std::to_string(r.err_factory_pct.size()) + " points, the plan has " + std::to_string(shape.validation);
  }
  if (!FiniteOrNan(r.readings_v) || !FiniteOrNan(r.err_nominal_pct) || !FiniteOrNan(r.err_factory_pct) ||
      std::isinf(r.worst_nominal_pct) || std::isinf(r.worst_factory_pct))
    return "an infinite reading or error";
  if (r.unsettled < 0 || std::size_t(r.unsettled) > shape.points)
    return "unsettled " + std::to_string(r.unsettled) + " outside 0.." + std::to_string(shape.points);
  if (!std::isfinite(r.wall_s) || r.wall_s < 0) return "wall_s not a finite time >= 0";
  return "";
}

namespace {
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const char* sql) {
    if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) != SQLITE_OK)
      throw StoreError(std::string("sqlite: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s); }
  void Text(int i, const std::string& v) { sqlite3_bind_text(s, i, v.c_str(), int(v.size()), SQLITE_TRANSIENT); }
  std::string Col(int i) {
    const unsigned char* t = sqlite3_column_text(s, i);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
};
}  // namespace

Store::Store(const std::string& path, Mode mode) : path_(path), mode_(mode) {
  Open(false);
}

void Store::Open(bool immutable) {
  const Mode mode = mode_;
  const std::string& path = path_;
  int flags = SQLITE_OPEN_FULLMUTEX;
  std::string name = path;
  if (mode == Mode::kReadOnly) {
    flags |= SQLITE_OPEN_READONLY;
    if (immutable) {
      // A WAL store in a folder we cannot write (its -shm cannot be made)
      // and without a pending WAL: read it as an unchanging file.
      flags |= SQLITE_OPEN_URI;
      name = "file:";
      for (char c : path) {
        if (c == '%' || c == '?' || c == '#') {
          char buf[4];
          std::snprintf(buf, sizeof buf, "%%%02X", static_cast<unsigned char>(c));
          name += buf;
        } else {
          name += c;
        }
      }
      name += "?immutable=1";
    }
  } else {
    flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  }
  if (sqlite3_open_v2(name.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreError("cannot open " + path + ": " + msg);
  }
  // Stores may come from elsewhere (merge inputs): no schema-defined
  // functions, no writes to the schema by SQL, bounded record sizes.
  sqlite3_db_config(db_, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
  sqlite3_db_config(db_, SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, nullptr);
  sqlite3_db_config(db_, SQLITE_DBCONFIG_ENABLE_TRIGGER, 0, nullptr);
  sqlite3_db_config(db_, SQLITE_DBCONFIG_ENABLE_VIEW, 0, nullptr);
  sqlite3_limit(db_, SQLITE_LIMIT_LENGTH, 1 << 24);
  sqlite3_busy_timeout(db_, 30000);
  try {
    if (mode == Mode::kReadOnly) {
      Exec("PRAGMA query_only=1");
      // Reading the schema now: a file that is not a database fails here.
      HasTable("meta");
    } else {
      Exec("PRAGMA journal_mode=WAL");
      Exec("PRAGMA synchronous=FULL");
    }
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    std::error_code ec;
    const auto wal = std::filesystem::file_size(path + "-wal", ec);
    if (mode == Mode::kReadOnly && !immutable && (ec || wal == 0) && ::access(path.c_str(), R_OK) == 0 &&
        ::access(std::filesystem::path(path).parent_path().empty() ? "." : std::filesystem::path(path).parent_path().c_str(), W_OK) != 0)
      return Open(true);
    throw;
  }
}

Store::~Store() { sqlite3_close(db_); }

void Store::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    throw StoreError(path_ + ": sqlite: " + msg + " (in: " + sql + ")");
  }
}

bool Store::HasTable(const std::string& name) {
  sqlite3_stmt* probe = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT type FROM sqlite_master WHERE name = ?", -1, &probe, nullptr) != SQLITE_OK) {
    const std::string msg = sqlite3_errmsg(db_);
    sqlite3_finalize(probe);
    throw StoreError(path_ + ": not a readable results store: " + msg);
  }
  sqlite3_finalize(probe);
  Stmt st(db_, "SELECT type FROM sqlite_master WHERE name = ?");
  st.Text(1, name);
  const int rc = sqlite3_step(st.s);
  if (rc == SQLITE_DONE) return false;
  if (rc != SQLITE_ROW) throw StoreError(path_ + ": not a readable results store: " + sqlite3_errmsg(db_));
  if (st.Col(0) != "table") throw StoreError(path_ + ": '" + name + "' is a " + st.Col(0) + ", not a table (not a seedsim store)");
  return true;
}

std::map<std::string, std::string> Store::Meta() {
  std::map<std::string, std::string> m;
  if (!HasTable("meta")) return m;
  Stmt st(db_, "SELECT key, value FROM meta");
  int rc;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) m[st.Col(0)] = st.Col(1);
  if (rc != SQLITE_DONE) throw StoreError(path_ + ": cannot read the run record: " + sqlite3_errmsg(db_));
  return m;
}

std::map<std::string, std::string> Store::OpenRun(const std::map<std::string, std::string>& meta) {
  Exec("BEGIN IMMEDIATE");
  try {
    const bool has_meta = HasTable("meta"), has_samples = HasTable("samples");
    std::map<std::string, std::string> have;
    if (has_meta) have = Meta();
    if (has_samples && have.empty())
      throw StoreError(path_ + ": holds samples but no run record (left by an interrupted or refused merge, or an "
                               "older seedsim): it cannot be resumed; use another --out");
    if (have.empty()) {
      Exec("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)");
      Exec("CREATE TABLE IF NOT EXISTS samples (kind TEXT NOT NULL, idx INTEGER NOT NULL, record TEXT NOT NULL, "
           "status TEXT NOT NULL, worst_nominal_pct REAL, worst_factory_pct REAL, PRIMARY KEY (kind, idx))");
      for (const auto& [k, v] : meta) {
        Stmt st(db_, "INSERT INTO meta (key, value) VALUES (?, ?)");
        st.Text(1, k);
        st.Text(2, v);
        if (sqlite3_step(st.s) != SQLITE_DONE) throw StoreError(path_ + ": " + sqlite3_errmsg(db_));
      }
      have = meta;
    } else if (!has_samples) {
      Exec("CREATE TABLE samples (kind TEXT NOT NULL, idx INTEGER NOT NULL, record TEXT NOT NULL, "
           "status TEXT NOT NULL, worst_nominal_pct REAL, worst_factory_pct REAL, PRIMARY KEY (kind, idx))");
    }
    Exec("COMMIT");
    return have;
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

void Store::UseBulkJournal() {
  Exec("PRAGMA journal_mode=DELETE");
  Exec("PRAGMA synchronous=NORMAL");
}

void Store::Checkpoint() { Exec("PRAGMA wal_checkpoint(TRUNCATE)"); }

namespace {
void BindRecord(Stmt& st, const std::string& kind, const SampleRecord& r) {
  sqlite3_reset(st.s);
  st.Text(1, kind);
  sqlite3_bind_int64(st.s, 2, r.index);
  st.Text(3, SerializeRecord(r));
  st.Text(4, r.status);
  if (std::isnan(r.worst_nominal_pct)) sqlite3_bind_null(st.s, 5);
  else sqlite3_bind_double(st.s, 5, r.worst_nominal_pct);
  if (std::isnan(r.worst_factory_pct)) sqlite3_bind_null(st.s, 6);
  else sqlite3_bind_double(st.s, 6, r.worst_factory_pct);
}
const char* kInsert =
    "INSERT INTO samples (kind, idx, record, status, worst_nominal_pct, worst_factory_pct) VALUES (?, ?, ?, ?, ?, ?)";
}  // namespace

void Store::Insert(const std::string& kind, const SampleRecord& r) {
  // A single INSERT statement is one (durable) transaction.
  Stmt st(db_, kInsert);
  BindRecord(st, kind, r);
  if (sqlite3_step(st.s) != SQLITE_DONE)
    throw StoreError(path_ + ": cannot store " + kind + " " + std::to_string(r.index) + ": " + sqlite3_errmsg(db_));
}

void Store::InsertBatch(const std::string& kind, const std::vector<const SampleRecord*>& rows) {
  Exec("BEGIN IMMEDIATE");
  try {
    Stmt st(db_, kInsert);
    for (const SampleRecord* r : rows) {
      BindRecord(st, kind, *r);
      if (sqlite3_step(st.s) != SQLITE_DONE)
        throw StoreError(path_ + ": cannot store " + kind + " " + std::to_string(r->index) + ": " + sqlite3_errmsg(db_));
    }
    Exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

std::set<std::int64_t> Store::Indices(const std::string& kind) {
  std::set<std::int64_t> s;
  if (!HasTable("samples")) return s;
  Stmt st(db_, "SELECT idx FROM samples WHERE kind = ?");
  st.Text(1, kind);
  while (sqlite3_step(st.s) == SQLITE_ROW) s.insert(sqlite3_column_int64(st.s, 0));
  return s;
}

std::vector<SampleRecord> Store::Load(const std::string& kind, std::uint64_t max_rows) {
  std::vector<SampleRecord> v;
  if (!HasTable("samples")) return v;
  Stmt st(db_, "SELECT idx, record FROM samples WHERE kind = ? ORDER BY idx");
  st.Text(1, kind);
  int rc;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
    if (v.size() >= max_rows)
      throw StoreError(path_ + ": more " + kind + " rows than the run has (" + std::to_string(max_rows) + ")");
    const std::int64_t idx = sqlite3_column_int64(st.s, 0);
    try {
      v.push_back(DeserializeRecord(st.Col(1)));
    } catch (const std::invalid_argument& e) {
      throw StoreError(path_ + ": " + kind + " row " + std::to_string(idx) + ": " + e.what());
    }
    if (v.back().index != idx)
      throw StoreError(path_ + ": " + kind + " row " + std::to_string(idx) + " holds the record of index " +
                       std::to_string(v.back().index));
  }
  if (rc != SQLITE_DONE) throw StoreError(path_ + ": cannot read the samples: " + sqlite3_errmsg(db_));
  return v;
}

FolderLock::FolderLock(const std::string& dir) {
  const std::string path = dir + "/.seedsim.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd_ < 0) throw StoreError("cannot open the lock file " + path + ": " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK)
      throw StoreError(dir + ": in use by another seedsim montecarlo or merge (lock " + path + "); wait for it or use another --out");
    throw StoreError("cannot lock " + path + ": " + std::strerror(e));
  }
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace seedsim::montecarlo
