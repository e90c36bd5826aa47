// The results database: format checks, schema, dynamic metric/parameter columns, upserts,
// reading back and merging shards.
#include "experiments/results_db.hpp"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace mhgame::sim {
namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "mhgame-results";
constexpr const char* kSchemaVersion = "1";
constexpr int kApplicationId = 0x6D68676D;  // "mhgm"

const std::vector<std::pair<const char*, const char*>>& fixedColumns() {
  static const std::vector<std::pair<const char*, const char*>> cols{
      {"sweep_id", "TEXT NOT NULL"}, {"run_key", "TEXT NOT NULL"},
      {"run_index", "INTEGER"},      {"config_hash", "TEXT NOT NULL"},
      {"seed", "INTEGER NOT NULL"},  {"variant", "TEXT NOT NULL"},
      {"params", "TEXT NOT NULL"},   {"status", "TEXT NOT NULL"},
      {"end_reason", "TEXT"},        {"exit_code", "INTEGER"},
      {"log_tail", "TEXT"},          {"config_json", "TEXT"},
      {"versions_json", "TEXT"},     {"mhgame_version", "TEXT"},
      {"sumo_version", "TEXT"},      {"run_dir", "TEXT"},
      {"wall_time_s", "REAL"},       {"finished_at", "TEXT"}};
  return cols;
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    out += ok ? c : '_';
  }
  return out;
}

std::string quoteId(const std::string& id) {
  std::string out = "\"";
  for (char c : id) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::optional<double> parseNumber(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(s.c_str(), &end);
  if (errno != 0 || end != s.c_str() + s.size()) return std::nullopt;
  return d;
}

// A prepared statement that finalizes itself.
class Stmt {
 public:
  Stmt(sqlite3* db, const std::string& sql) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st_, nullptr) != SQLITE_OK) st_ = nullptr;
  }
  ~Stmt() { sqlite3_finalize(st_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  bool ok() const { return st_ != nullptr; }
  sqlite3_stmt* get() const { return st_; }
  void text(int i, const std::string& s) {
    sqlite3_bind_text(st_, i, s.c_str(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
  }
  void textOrNull(int i, const std::string& s) {
    if (s.empty()) {
      sqlite3_bind_null(st_, i);
    } else {
      text(i, s);
    }
  }
  void integer(int i, std::int64_t v) { sqlite3_bind_int64(st_, i, v); }
  void real(int i, double v) { sqlite3_bind_double(st_, i, v); }
  void null(int i) { sqlite3_bind_null(st_, i); }

 private:
  sqlite3_stmt* st_ = nullptr;
};

std::string columnText(sqlite3_stmt* st, int i) {
  const unsigned char* t = sqlite3_column_text(st, i);
  return t ? reinterpret_cast<const char*>(t) : "";
}

std::string explain(int code) {
  switch (code & 0xff) {
    case SQLITE_FULL:
      return " (the disk is full)";
    case SQLITE_READONLY:
      return " (the database or its folder is read-only)";
    case SQLITE_CANTOPEN:
      return " (cannot open the file: missing folder or no permission)";
    case SQLITE_NOTADB:
      return " (not an SQLite database)";
    case SQLITE_CORRUPT:
      return " (the database is corrupt)";
    case SQLITE_IOERR:
      return " (an I/O error: disk full, read-only or failing storage?)";
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return " (the database is locked by another process)";
    default:
      return "";
  }
}

}  // namespace

std::string metricColumn(const std::string& name) {
  return "m_" + sanitize(name);
}
std::string paramColumn(const std::string& key) {
  return "p_" + sanitize(key);
}

std::optional<double> RunRecord::metric(const std::string& name) const {
  for (const auto& [k, v] : metrics)
    if (k == name) return v;
  return std::nullopt;
}

const std::string* RunRecord::param(const std::string& key) const {
  for (const auto& [k, v] : params)
    if (k == key) return &v;
  return nullptr;
}

namespace {

// The file (or, for a new one, its folder) must be usable before SQLite touches it.
void checkDbPath(const std::string& path, ResultsDb::Mode mode, bool exists) {
  if (mode == ResultsDb::Mode::kReadOnly && !exists)
    throw ResultsDbError("results database " + path + " does not exist");
  if (exists && !fs::is_regular_file(path))
    throw ResultsDbError("results database " + path + " is not a regular file");
  if (!exists) {
    const fs::path dir = fs::absolute(path).parent_path();
    if (!fs::is_directory(dir))
      throw ResultsDbError("cannot create " + path + ": folder " + dir.string() +
                           " does not exist");
    if (access(dir.c_str(), W_OK) != 0)
      throw ResultsDbError("cannot create " + path + ": folder " + dir.string() +
                           " is not writable (" + std::strerror(errno) + ")");
  } else if (mode == ResultsDb::Mode::kReadWrite && access(path.c_str(), W_OK) != 0) {
    throw ResultsDbError("results database " + path + " is read-only (" + std::strerror(errno) +
                         ")");
  }
}

}  // namespace

ResultsDb::ResultsDb(const std::string& path, Mode mode, Journal journal) : path_(path) {
  const bool exists = fs::exists(path);
  checkDbPath(path, mode, exists);
  openFile(mode, exists);
  const std::vector<std::string> tables = readTables();
  if (tables.empty()) {
    if (mode == Mode::kReadOnly) refuse("is an empty SQLite database, not mhgame results");
    createSchema();
  } else {
    checkSchema(tables);
  }
  if (mode == Mode::kReadWrite) setJournal(journal);
  Stmt info(db_, "PRAGMA table_info(runs)");
  while (info.ok() && sqlite3_step(info.get()) == SQLITE_ROW)
    columns_.insert(columnText(info.get(), 1));
}

void ResultsDb::closeHandle() {
  sqlite3_close_v2(db_);
  db_ = nullptr;
}

void ResultsDb::refuse(const std::string& why) {
  closeHandle();
  throw ResultsDbError(path_ + " " + why +
                       "; it was left untouched (move it away or choose another --out)");
}

void ResultsDb::openFile(Mode mode, bool exists) {
  int flags = mode == Mode::kReadOnly ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (!exists) flags |= SQLITE_OPEN_CREATE;
  if (sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    const int code = db_ ? sqlite3_extended_errcode(db_) : SQLITE_NOMEM;
    closeHandle();
    throw ResultsDbError("cannot open results database " + path_ + ": " + msg + explain(code));
  }
  sqlite3_busy_timeout(db_, 30000);
  sqlite3_extended_result_codes(db_, 1);
}

// Is it an SQLite database at all, and an intact one? (Reading changes nothing.)
std::vector<std::string> ResultsDb::readTables() {
  std::vector<std::string> tables;
  Stmt st(db_, "SELECT name FROM sqlite_master WHERE type='table' ORDER BY name");
  int rc = st.ok() ? SQLITE_ROW : sqlite3_errcode(db_);
  while (st.ok() && (rc = sqlite3_step(st.get())) == SQLITE_ROW)
    tables.push_back(columnText(st.get(), 0));
  if (!st.ok() || rc != SQLITE_DONE) {
    const std::string msg = sqlite3_errmsg(db_);
    const int code = sqlite3_extended_errcode(db_);
    closeHandle();
    throw ResultsDbError(path_ + " is not a usable SQLite database: " + msg + explain(code) +
                         "; it was left untouched (move it away or choose another --out)");
  }
  return tables;
}

void ResultsDb::createSchema() {
  exec("BEGIN IMMEDIATE");
  try {
    exec("CREATE TABLE mhgame_meta(key TEXT PRIMARY KEY, value TEXT NOT NULL)");
    exec(std::string("INSERT INTO mhgame_meta VALUES('format','") + kFormat +
         "'),('schema_version','" + kSchemaVersion + "')");
    exec("CREATE TABLE sweeps(sweep_id TEXT PRIMARY KEY, file TEXT, spec TEXT)");
    std::string sql = "CREATE TABLE runs(";
    for (const auto& [name, type] : fixedColumns()) sql += std::string(name) + " " + type + ", ";
    sql += "PRIMARY KEY(sweep_id, run_key))";
    exec(sql);
    exec("PRAGMA application_id = " + std::to_string(kApplicationId));
    exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    closeHandle();
    throw;
  }
}

// An existing database must be an intact mhgame results database of this schema version.
void ResultsDb::checkSchema(const std::vector<std::string>& tables) {
  if (std::find(tables.begin(), tables.end(), "mhgame_meta") == tables.end() ||
      std::find(tables.begin(), tables.end(), "runs") == tables.end()) {
    std::string list;
    for (size_t i = 0; i < tables.size() && i < 8; ++i) list += (i ? ", " : "") + tables[i];
    refuse("is an SQLite database but not an mhgame results database (its tables: " + list + ")");
  }
  {
    Stmt check(db_, "PRAGMA quick_check");
    if (!check.ok() || sqlite3_step(check.get()) != SQLITE_ROW)
      refuse(std::string("is corrupt: ") + sqlite3_errmsg(db_));
    const std::string res = columnText(check.get(), 0);
    if (res != "ok") refuse("is corrupt (quick_check: " + res + ")");
  }
  std::string format, version;
  {
    Stmt st(db_, "SELECT key, value FROM mhgame_meta");
    int rc = st.ok() ? SQLITE_ROW : SQLITE_ERROR;
    while (st.ok() && (rc = sqlite3_step(st.get())) == SQLITE_ROW) {
      const std::string k = columnText(st.get(), 0);
      if (k == "format") format = columnText(st.get(), 1);
      if (k == "schema_version") version = columnText(st.get(), 1);
    }
    if (rc != SQLITE_DONE) refuse(std::string("is corrupt: ") + sqlite3_errmsg(db_));
  }
  if (format != kFormat) refuse("is not an mhgame results database (format '" + format + "')");
  if (version != kSchemaVersion)
    refuse("has results schema version " + version + "; this mhgame reads version " +
           kSchemaVersion);
}

// WAL with synchronous=NORMAL: a commit costs no fsync (about 30 ms less per run), survives a
// killed process and never corrupts; a power loss may lose the last commits, which --resume runs
// again. Rollback journal for folders that may be on a network file system.
void ResultsDb::setJournal(Journal journal) {
  try {
    exec(journal == Journal::kWal ? "PRAGMA journal_mode=WAL" : "PRAGMA journal_mode=DELETE");
    exec("PRAGMA synchronous=NORMAL");
  } catch (...) {
    closeHandle();
    throw;
  }
  wal_ = journal == Journal::kWal;
}

ResultsDb::~ResultsDb() {
  // Leave a single self-contained file behind (no -wal/-shm), easy to copy and to read anywhere.
  if (wal_) sqlite3_exec(db_, "PRAGMA journal_mode=DELETE", nullptr, nullptr, nullptr);
  sqlite3_close_v2(db_);
}

void ResultsDb::fail(const std::string& what) const {
  throw ResultsDbError(what + " in " + path_ + ": " + sqlite3_errmsg(db_) +
                       explain(sqlite3_extended_errcode(db_)));
}

void ResultsDb::exec(const std::string& sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    sqlite3_free(err);
    fail("SQL '" + sql.substr(0, 60) + "' failed");
  }
}

void ResultsDb::ensureColumn(const std::string& column, const char* type) {
  if (columns_.count(column)) return;
  exec("ALTER TABLE runs ADD COLUMN " + quoteId(column) + " " + type);
  columns_.insert(column);
}

void ResultsDb::recordSweep(const std::string& sweep_id, const std::string& file,
                            const std::string& spec_yaml) {
  Stmt st(db_, "INSERT OR REPLACE INTO sweeps(sweep_id, file, spec) VALUES(?,?,?)");
  if (!st.ok()) fail("cannot record the sweep");
  st.text(1, sweep_id);
  st.text(2, file);
  st.text(3, spec_yaml);
  if (sqlite3_step(st.get()) != SQLITE_DONE) fail("cannot record the sweep");
}

void ResultsDb::upsertLocked(const RunRecord& r) {
  for (const auto& [name, value] : r.metrics) ensureColumn(metricColumn(name), "REAL");
  for (const auto& [key, value] : r.params) ensureColumn(paramColumn(key), "");
  nlohmann::json params = nlohmann::json::array();
  for (const auto& [k, v] : r.params) params.push_back({k, v});

  std::string cols, marks;
  int n = 0;
  auto add = [&](const std::string& c) {
    cols += (n ? ", " : "") + quoteId(c);
    marks += n ? ", ?" : "?";
    ++n;
  };
  for (const auto& [name, type] : fixedColumns()) add(name);
  for (const auto& [name, value] : r.metrics) add(metricColumn(name));
  for (const auto& [key, value] : r.params) add(paramColumn(key));
  Stmt st(db_, "INSERT OR REPLACE INTO runs(" + cols + ") VALUES(" + marks + ")");
  if (!st.ok()) fail("cannot prepare the insert of run " + r.run_key);
  int i = 1;
  st.text(i++, r.sweep_id);
  st.text(i++, r.run_key);
  st.integer(i++, r.run_index);
  st.text(i++, r.config_hash);
  st.integer(i++, r.seed);
  st.text(i++, r.variant);
  st.text(i++, params.dump());
  st.text(i++, r.status);
  st.textOrNull(i++, r.end_reason);
  if (r.exit_code) {
    st.integer(i++, *r.exit_code);
  } else {
    st.null(i++);
  }
  st.textOrNull(i++, r.log_tail);
  st.textOrNull(i++, r.config_json);
  st.textOrNull(i++, r.versions_json);
  st.textOrNull(i++, r.mhgame_version);
  st.textOrNull(i++, r.sumo_version);
  st.textOrNull(i++, r.run_dir);
  st.real(i++, r.wall_time_s);
  st.textOrNull(i++, r.finished_at);
  for (const auto& [name, value] : r.metrics) {
    if (value && std::isfinite(*value)) {
      st.real(i++, *value);
    } else {
      st.null(i++);
    }
  }
  for (const auto& [key, value] : r.params) {
    if (auto d = parseNumber(value)) {
      st.real(i++, *d);
    } else {
      st.text(i++, value);
    }
  }
  if (sqlite3_step(st.get()) != SQLITE_DONE) fail("cannot store run " + r.run_key);
}

void ResultsDb::upsert(const RunRecord& r) {
  upsertAll({r});
}

void ResultsDb::upsertAll(const std::vector<RunRecord>& rows) {
  exec("BEGIN IMMEDIATE");
  try {
    for (const auto& r : rows) upsertLocked(r);
    exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    // Columns added in the rolled-back transaction are gone again.
    columns_.clear();
    Stmt info(db_, "PRAGMA table_info(runs)");
    while (info.ok() && sqlite3_step(info.get()) == SQLITE_ROW)
      columns_.insert(columnText(info.get(), 1));
    throw;
  }
}

std::vector<ResultsDb::StoredRun> ResultsDb::finishedRuns(const std::string& sweep_id) const {
  std::vector<StoredRun> out;
  Stmt st(db_, "SELECT run_key, config_hash, status FROM runs WHERE sweep_id = ?");
  if (!st.ok()) fail("cannot read the runs");
  st.text(1, sweep_id);
  while (sqlite3_step(st.get()) == SQLITE_ROW)
    out.push_back({columnText(st.get(), 0), columnText(st.get(), 1), columnText(st.get(), 2)});
  return out;
}

std::vector<RunRecord> ResultsDb::readRuns(const std::string& sweep_id) const {
  std::string sql = "SELECT * FROM runs";
  if (!sweep_id.empty()) sql += " WHERE sweep_id = ?";
  sql += " ORDER BY sweep_id, run_index, run_key";
  Stmt st(db_, sql);
  if (!st.ok()) fail("cannot read the runs");
  if (!sweep_id.empty()) st.text(1, sweep_id);
  std::vector<RunRecord> out;
  const int ncol = sqlite3_column_count(st.get());
  int rc;
  while ((rc = sqlite3_step(st.get())) == SQLITE_ROW) {
    RunRecord r;
    for (int c = 0; c < ncol; ++c) {
      const std::string name = sqlite3_column_name(st.get(), c);
      const bool null = sqlite3_column_type(st.get(), c) == SQLITE_NULL;
      const std::string text = columnText(st.get(), c);
      if (name == "sweep_id")
        r.sweep_id = text;
      else if (name == "run_key")
        r.run_key = text;
      else if (name == "run_index")
        r.run_index = sqlite3_column_int64(st.get(), c);
      else if (name == "config_hash")
        r.config_hash = text;
      else if (name == "seed")
        r.seed = sqlite3_column_int64(st.get(), c);
      else if (name == "variant")
        r.variant = text;
      else if (name == "params") {
        // A run without its parameters would land silently in a blank group of every report.
        const auto j = nlohmann::json::parse(text, nullptr, false);
        const auto pair = [](const nlohmann::json& kv) {
          return kv.is_array() && kv.size() == 2 && kv[0].is_string() && kv[1].is_string();
        };
        if (!j.is_array() || !std::all_of(j.begin(), j.end(), pair))
          throw ResultsDbError(
              path_ + ": run '" + r.run_key +
              "': the params column is not a list of [key, value] strings: " + text.substr(0, 200));
        for (const auto& kv : j) r.params.emplace_back(kv[0], kv[1]);
      } else if (name == "status")
        r.status = text;
      else if (name == "end_reason")
        r.end_reason = text;
      else if (name == "exit_code") {
        if (!null) r.exit_code = sqlite3_column_int(st.get(), c);
      } else if (name == "log_tail")
        r.log_tail = text;
      else if (name == "config_json")
        r.config_json = text;
      else if (name == "versions_json")
        r.versions_json = text;
      else if (name == "mhgame_version")
        r.mhgame_version = text;
      else if (name == "sumo_version")
        r.sumo_version = text;
      else if (name == "run_dir")
        r.run_dir = text;
      else if (name == "wall_time_s")
        r.wall_time_s = sqlite3_column_double(st.get(), c);
      else if (name == "finished_at")
        r.finished_at = text;
      else if (name.rfind("m_", 0) == 0) {
        std::optional<double> v;
        if (!null) v = sqlite3_column_double(st.get(), c);
        r.metrics.emplace_back(name.substr(2), v);
      }
    }
    out.push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) fail("cannot read the runs");
  return out;
}

std::vector<std::string> ResultsDb::sweepIds() const {
  std::vector<std::string> out;
  Stmt st(db_, "SELECT DISTINCT sweep_id FROM runs ORDER BY sweep_id");
  while (st.ok() && sqlite3_step(st.get()) == SQLITE_ROW) out.push_back(columnText(st.get(), 0));
  return out;
}

std::vector<std::vector<std::string>> ResultsDb::sweeps() const {
  std::vector<std::vector<std::string>> out;
  Stmt st(db_, "SELECT sweep_id, file, spec FROM sweeps ORDER BY sweep_id");
  while (st.ok() && sqlite3_step(st.get()) == SQLITE_ROW)
    out.push_back({columnText(st.get(), 0), columnText(st.get(), 1), columnText(st.get(), 2)});
  return out;
}

std::size_t ResultsDb::mergeFrom(const std::string& other_path) {
  std::vector<RunRecord> rows;
  std::vector<std::vector<std::string>> sw;
  {
    ResultsDb other(other_path, Mode::kReadOnly);
    rows = other.readRuns();
    sw = other.sweeps();
  }
  exec("BEGIN IMMEDIATE");
  try {
    for (const auto& s : sw) recordSweep(s[0], s[1], s[2]);
    for (const auto& r : rows) upsertLocked(r);
    exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  return rows.size();
}

}  // namespace mhgame::sim
