#pragma once
// The results database of a sweep (`DIR/results.sqlite`, sqlite3 C API). One row per run in
// table `runs`, keyed by (sweep_id, run_key) so that re-running never duplicates a row. Fixed
// columns describe the run; every metric of its summary.json is a column `m_NAME` and every
// swept parameter a column `p_KEY` (added on first sight), plus `params` as JSON.
//
// A file that is not an SQLite database, or an SQLite database that is not an mhgame results
// database, is refused with a clear error and left untouched.
#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

struct sqlite3;

namespace mhgame::sim {

/// Errors of the results database (corrupt or foreign file, disk full, read-only).
class ResultsDbError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One run's outcome as stored.
struct RunRecord {
  std::string sweep_id;
  std::string run_key;
  std::int64_t run_index = 0;
  std::string config_hash;
  std::int64_t seed = 0;
  std::string variant;
  std::vector<std::pair<std::string, std::string>> params;  ///< key -> value text
  std::string status;                                       ///< "ok", "failed", "timeout"
  std::string end_reason;  ///< summary's end_reason, or "timeout", "crash_SIGABRT", "exit_1", ...
  std::optional<int> exit_code;
  std::string log_tail;       ///< the end of the run's log (failed runs only)
  std::string config_json;    ///< the effective config from summary.json ("" if none)
  std::string versions_json;  ///< summary.json's versions
  std::string mhgame_version, sumo_version;
  std::string run_dir;  ///< relative to the database's folder
  double wall_time_s = 0;
  std::string finished_at;                                             ///< UTC, ISO 8601
  std::vector<std::pair<std::string, std::optional<double>>> metrics;  ///< name -> value or NULL

  std::optional<double> metric(const std::string& name) const;
  const std::string* param(const std::string& key) const;
};

/// Column name of a metric / parameter (non-identifier characters become '_').
std::string metricColumn(const std::string& name);
std::string paramColumn(const std::string& key);

class ResultsDb {
 public:
  enum class Mode { kReadOnly, kReadWrite };
  /// kWal: fast commits while open (local sweeps); kRollback: a classic rollback journal, safe
  /// on network file systems (Slurm shards and merges). Either way the file is left in
  /// rollback mode when closed.
  enum class Journal { kWal, kRollback };
  /// Opens (kReadWrite: creates if absent) and checks the format. Throws ResultsDbError.
  ResultsDb(const std::string& path, Mode mode, Journal journal = Journal::kWal);
  ~ResultsDb();
  ResultsDb(const ResultsDb&) = delete;
  ResultsDb& operator=(const ResultsDb&) = delete;

  const std::string& path() const { return path_; }

  /// Records the sweep (id, file, spec text) once; later calls update the spec.
  void recordSweep(const std::string& sweep_id, const std::string& file,
                   const std::string& spec_yaml);
  /// Inserts or replaces one run's row, in a transaction.
  void upsert(const RunRecord& r);
  /// Several rows in one transaction.
  void upsertAll(const std::vector<RunRecord>& rows);
  /// Key, config hash and status of every stored run of the sweep.
  struct StoredRun {
    std::string run_key, config_hash, status;
  };
  std::vector<StoredRun> finishedRuns(const std::string& sweep_id) const;
  /// Every stored run (of one sweep, or all if empty), ordered by sweep_id, run_index, run_key.
  std::vector<RunRecord> readRuns(const std::string& sweep_id = "") const;
  /// The sweep ids stored.
  std::vector<std::string> sweepIds() const;
  /// Sweep id -> (file, spec) rows, to carry them over in a merge.
  std::vector<std::vector<std::string>> sweeps() const;
  /// Folds every run and sweep of another results database into this one (one transaction).
  /// Returns the number of runs copied.
  std::size_t mergeFrom(const std::string& other_path);

 private:
  // The steps of the constructor (each closes the handle before it throws).
  void openFile(Mode mode, bool exists);
  std::vector<std::string> readTables();
  void createSchema();
  void checkSchema(const std::vector<std::string>& tables);
  void setJournal(Journal journal);
  void closeHandle();
  [[noreturn]] void refuse(const std::string& why);

  void exec(const std::string& sql) const;
  void ensureColumn(const std::string& column, const char* type);
  void upsertLocked(const RunRecord& r);
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  sqlite3* db_ = nullptr;
  std::set<std::string> columns_;
  bool wal_ = false;
};

}  // namespace mhgame::sim
