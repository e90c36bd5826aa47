// The results database: one row per (sweep, run key), dynamic metric columns, NULLs, refusal of
// foreign or corrupt files (left byte-for-byte untouched), merging shards.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "experiments/results_db.hpp"
#include "tests/app/run_binary.hpp"

namespace mhgame::sim {
namespace {
namespace fs = std::filesystem;

RunRecord record(const std::string& key, double gap, std::optional<double> ttc) {
  RunRecord r;
  r.sweep_id = "s";
  r.run_key = key;
  r.config_hash = "h";
  r.seed = 3;
  r.variant = "game";
  r.params = {{"hypotheses.lane_change_prior", "0.1"}, {"planner.mode", "fast"}};
  r.status = "ok";
  r.end_reason = "completed";
  r.exit_code = 0;
  r.metrics = {{"min_gap_m", gap}, {"min_ttc_s", ttc}};
  r.wall_time_s = 1.5;
  return r;
}

std::string readBytes(const std::string& path) {
  return testing::readFile(path);
}

int64_t count(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr);
  int64_t n = -1;
  if (st && sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

class ResultsDbTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::makeTempDir("db"); }
  void TearDown() override { fs::remove_all(dir_); }
  std::string dir_;
};

TEST_F(ResultsDbTest, UpsertNeverDuplicatesAndKeepsNulls) {
  const std::string path = dir_ + "/results.sqlite";
  {
    ResultsDb db(path, ResultsDb::Mode::kReadWrite);
    db.upsert(record("a", 1.0, 2.0));
    db.upsert(record("b", 3.0, std::nullopt));
    db.upsert(record("a", 5.0, 6.0));  // again: replaces
  }
  EXPECT_EQ(count(path, "SELECT count(*) FROM runs"), 2);
  EXPECT_EQ(count(path, "SELECT count(*) FROM runs WHERE m_min_ttc_s IS NULL"), 1);
  EXPECT_EQ(count(path, "SELECT m_min_gap_m FROM runs WHERE run_key='a'"), 5);
  EXPECT_EQ(count(path, "SELECT count(*) FROM runs WHERE p_planner_mode = 'fast'"), 2);
  ResultsDb db(path, ResultsDb::Mode::kReadOnly);
  const auto rows = db.readRuns();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].params, record("a", 0, 0).params);
  EXPECT_FALSE(rows[1].metric("min_ttc_s").has_value());
  EXPECT_DOUBLE_EQ(*rows[1].metric("min_gap_m"), 3.0);
  ASSERT_EQ(db.finishedRuns("s").size(), 2u);
}

TEST_F(ResultsDbTest, NewMetricsBecomeColumns) {
  const std::string path = dir_ + "/results.sqlite";
  ResultsDb db(path, ResultsDb::Mode::kReadWrite);
  RunRecord r = record("a", 1, 1);
  r.metrics.push_back({"brand_new_metric", 42.0});
  db.upsert(r);
  db.upsert(record("b", 1, 1));
  EXPECT_EQ(count(path, "SELECT m_brand_new_metric FROM runs WHERE run_key='a'"), 42);
  EXPECT_EQ(count(path, "SELECT count(*) FROM runs WHERE m_brand_new_metric IS NULL"), 1);
}

TEST_F(ResultsDbTest, ANonSqliteFileIsRefusedAndLeftUntouched) {
  const std::string path = dir_ + "/results.sqlite";
  {
    std::ofstream out(path);
    out << "this is not a database, but somebody's notes\n";
    for (int i = 0; i < 200; ++i) out << "line " << i << "\n";
  }
  const std::string before = readBytes(path);
  try {
    ResultsDb db(path, ResultsDb::Mode::kReadWrite);
    FAIL() << "opened a text file";
  } catch (const ResultsDbError& e) {
    EXPECT_NE(std::string(e.what()).find("not a usable SQLite database"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("left untouched"), std::string::npos);
  }
  EXPECT_EQ(readBytes(path), before);
}

TEST_F(ResultsDbTest, AForeignSqliteDatabaseIsRefusedAndLeftUntouched) {
  const std::string path = dir_ + "/results.sqlite";
  sqlite3* raw = nullptr;
  sqlite3_open(path.c_str(), &raw);
  sqlite3_exec(raw,
               "CREATE TABLE invoices(id INTEGER, amount REAL); INSERT INTO invoices VALUES(1, 2)",
               nullptr, nullptr, nullptr);
  sqlite3_close(raw);
  const std::string before = readBytes(path);
  try {
    ResultsDb db(path, ResultsDb::Mode::kReadWrite);
    FAIL() << "opened a foreign database";
  } catch (const ResultsDbError& e) {
    EXPECT_NE(std::string(e.what()).find("not an mhgame results database"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("invoices"), std::string::npos);
  }
  EXPECT_EQ(readBytes(path), before);
}

TEST_F(ResultsDbTest, ACorruptDatabaseIsRefusedAndLeftUntouched) {
  const std::string path = dir_ + "/results.sqlite";
  {
    ResultsDb db(path, ResultsDb::Mode::kReadWrite);
    std::vector<RunRecord> rows;
    for (int i = 0; i < 300; ++i) rows.push_back(record("k" + std::to_string(i), i, i));
    db.upsertAll(rows);
  }
  // Overwrite a page in the middle with garbage (the header stays valid).
  std::string bytes = readBytes(path);
  ASSERT_GT(bytes.size(), 3 * 4096u);
  for (size_t i = 4096 + 100; i < 2 * 4096; ++i) bytes[i] = static_cast<char>(i * 7);
  {
    std::ofstream out(path, std::ios::binary);
    out << bytes;
  }
  try {
    ResultsDb db(path, ResultsDb::Mode::kReadWrite);
    (void)db.readRuns();
    FAIL() << "opened a corrupt database";
  } catch (const ResultsDbError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt"), std::string::npos) << e.what();
  }
  EXPECT_EQ(readBytes(path), bytes);
}

TEST_F(ResultsDbTest, AMissingFolderOrReadOnlyModeGivesAClearError) {
  EXPECT_THROW(ResultsDb(dir_ + "/no/such/folder/r.sqlite", ResultsDb::Mode::kReadWrite),
               ResultsDbError);
  EXPECT_THROW(ResultsDb(dir_ + "/absent.sqlite", ResultsDb::Mode::kReadOnly), ResultsDbError);
  try {
    ResultsDb db("/proc/mhgame-results.sqlite", ResultsDb::Mode::kReadWrite);
    FAIL();
  } catch (const ResultsDbError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open results database /proc/"), std::string::npos)
        << e.what();
  }
}

TEST_F(ResultsDbTest, MergeFoldsShards) {
  {
    ResultsDb a(dir_ + "/a.sqlite", ResultsDb::Mode::kReadWrite);
    a.recordSweep("s", "f.yaml", "spec");
    a.upsert(record("a", 1, 1));
    RunRecord extra = record("b", 2, std::nullopt);
    extra.metrics.push_back({"only_in_a", 7.0});
    a.upsert(extra);
    ResultsDb b(dir_ + "/b.sqlite", ResultsDb::Mode::kReadWrite);
    b.upsert(record("c", 3, 3));
  }
  ResultsDb m(dir_ + "/m.sqlite", ResultsDb::Mode::kReadWrite);
  EXPECT_EQ(m.mergeFrom(dir_ + "/a.sqlite"), 2u);
  EXPECT_EQ(m.mergeFrom(dir_ + "/b.sqlite"), 1u);
  EXPECT_EQ(m.mergeFrom(dir_ + "/b.sqlite"), 1u);  // again: no duplicate
  const auto rows = m.readRuns("s");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_DOUBLE_EQ(*rows[1].metric("only_in_a"), 7.0);
  EXPECT_EQ(m.sweeps().size(), 1u);
}

}  // namespace
}  // namespace mhgame::sim
