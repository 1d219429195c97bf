#include "montecarlo/store.h"

#include <cmath>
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
  std::size_t from = 0;
  while (true) {
    const std::size_t to = s.find(';', from);
    const std::string cell = s.substr(from, to == std::string::npos ? std::string::npos : to - from);
    v.push_back(cell == "nan" ? NAN : std::strtod(cell.c_str(), nullptr));
    if (to == std::string::npos) break;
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

SampleRecord DeserializeRecord(const std::string& s) {
  const nlohmann::json j = nlohmann::json::parse(s);
  SampleRecord r;
  r.index = j.at("index").get<std::int64_t>();
  r.status = j.at("status").get<std::string>();
  r.attempts = j.at("attempts").get<int>();
  r.reason = j.at("reason").get<std::string>();
  r.values = SplitDoubles(j.at("values").get<std::string>());
  r.readings_v = SplitDoubles(j.at("readings").get<std::string>());
  r.err_nominal_pct = SplitDoubles(j.at("err_nominal").get<std::string>());
  r.err_factory_pct = SplitDoubles(j.at("err_factory").get<std::string>());
  const auto w = SplitDoubles(j.at("worst").get<std::string>());
  r.worst_nominal_pct = w.at(0);
  r.worst_factory_pct = w.at(1);
  r.unsettled = j.at("unsettled").get<int>();
  r.wall_s = j.at("wall_s").get<double>();
  return r;
}

namespace {
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const char* sql) {
    if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s); }
  void Text(int i, const std::string& v) { sqlite3_bind_text(s, i, v.c_str(), int(v.size()), SQLITE_TRANSIENT); }
  std::string Col(int i) {
    const unsigned char* t = sqlite3_column_text(s, i);
    return t ? reinterpret_cast<const char*>(t) : "";
  }
};
}  // namespace

Store::Store(const std::string& path) : path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw std::runtime_error("cannot open " + path + ": " + msg);
  }
  sqlite3_busy_timeout(db_, 30000);
  Exec("PRAGMA journal_mode=WAL");
  Exec("PRAGMA synchronous=FULL");
  Exec("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)");
  Exec("CREATE TABLE IF NOT EXISTS samples (kind TEXT NOT NULL, idx INTEGER NOT NULL, record TEXT NOT NULL, "
       "status TEXT NOT NULL, worst_nominal_pct REAL, worst_factory_pct REAL, PRIMARY KEY (kind, idx))");
}

Store::~Store() { sqlite3_close(db_); }

void Store::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "?";
    sqlite3_free(err);
    throw std::runtime_error(path_ + ": sqlite: " + msg + " (in: " + sql + ")");
  }
}

std::map<std::string, std::string> Store::Meta() {
  std::map<std::string, std::string> m;
  Stmt st(db_, "SELECT key, value FROM meta");
  while (sqlite3_step(st.s) == SQLITE_ROW) m[st.Col(0)] = st.Col(1);
  return m;
}

void Store::SetMeta(const std::map<std::string, std::string>& meta) {
  Exec("BEGIN IMMEDIATE");
  try {
    for (const auto& [k, v] : meta) {
      Stmt st(db_, "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)");
      st.Text(1, k);
      st.Text(2, v);
      if (sqlite3_step(st.s) != SQLITE_DONE) throw std::runtime_error(sqlite3_errmsg(db_));
    }
    Exec("COMMIT");
  } catch (...) {
    Exec("ROLLBACK");
    throw;
  }
}

void Store::Insert(const std::string& kind, const SampleRecord& r) {
  // A single INSERT statement is one (durable) transaction.
  Stmt st(db_, "INSERT INTO samples (kind, idx, record, status, worst_nominal_pct, worst_factory_pct) VALUES (?, ?, ?, ?, ?, ?)");
  st.Text(1, kind);
  sqlite3_bind_int64(st.s, 2, r.index);
  st.Text(3, SerializeRecord(r));
  st.Text(4, r.status);
  if (std::isnan(r.worst_nominal_pct)) sqlite3_bind_null(st.s, 5);
  else sqlite3_bind_double(st.s, 5, r.worst_nominal_pct);
  if (std::isnan(r.worst_factory_pct)) sqlite3_bind_null(st.s, 6);
  else sqlite3_bind_double(st.s, 6, r.worst_factory_pct);
  if (sqlite3_step(st.s) != SQLITE_DONE)
    throw std::runtime_error(path_ + ": cannot store " + kind + " " + std::to_string(r.index) + ": " + sqlite3_errmsg(db_));
}

std::set<std::int64_t> Store::Indices(const std::string& kind) {
  std::set<std::int64_t> s;
  Stmt st(db_, "SELECT idx FROM samples WHERE kind = ?");
  st.Text(1, kind);
  while (sqlite3_step(st.s) == SQLITE_ROW) s.insert(sqlite3_column_int64(st.s, 0));
  return s;
}

std::vector<SampleRecord> Store::Load(const std::string& kind) {
  std::vector<SampleRecord> v;
  Stmt st(db_, "SELECT record FROM samples WHERE kind = ? ORDER BY idx");
  st.Text(1, kind);
  while (sqlite3_step(st.s) == SQLITE_ROW) v.push_back(DeserializeRecord(st.Col(0)));
  return v;
}

}  // namespace seedsim::montecarlo
