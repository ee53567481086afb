#include "master/store/run_store.h"

#include <unistd.h>

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace dca {
namespace {

namespace fs = std::filesystem;
using Mode = RunStore::Mode;

// Direct SQLite access, to inspect the file and to forge files the store must refuse.
class RawDatabase {
 public:
  explicit RawDatabase(const fs::path& path) {
    if (sqlite3_open(path.c_str(), &db_) != SQLITE_OK) {
      ADD_FAILURE() << "cannot open " << path << ": " << sqlite3_errmsg(db_);
    }
  }
  ~RawDatabase() { sqlite3_close(db_); }

  void Exec(const std::string& sql) {
    char* error = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
      ADD_FAILURE() << sql << ": " << (error != nullptr ? error : "?");
    }
    sqlite3_free(error);
  }

  // The first column of the first row, as text; "" if there is no row.
  std::string Text(const std::string& sql) {
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &statement, nullptr) != SQLITE_OK) {
      ADD_FAILURE() << sql << ": " << sqlite3_errmsg(db_);
      return "";
    }
    std::string text;
    if (sqlite3_step(statement) == SQLITE_ROW && sqlite3_column_text(statement, 0) != nullptr) {
      text = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
    }
    sqlite3_finalize(statement);
    return text;
  }

 private:
  sqlite3* db_ = nullptr;
};

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

bool BitEqual(double a, double b) {
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

bool BitEqual(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || BitEqual(*a, *b));
}

void ExpectSameTest(const TestRecord& actual, const TestRecord& expected) {
  SCOPED_TRACE("test " + std::to_string(expected.index));
  EXPECT_EQ(actual.index, expected.index);
  EXPECT_EQ(actual.phase, expected.phase);
  EXPECT_EQ(actual.design, expected.design);
  EXPECT_EQ(actual.fitness.games, expected.fitness.games);
  EXPECT_TRUE(BitEqual(actual.fitness.goal_diff, expected.fitness.goal_diff));
  EXPECT_TRUE(BitEqual(actual.fitness.std_error, expected.fitness.std_error));
  EXPECT_TRUE(BitEqual(actual.fitness.points, expected.fitness.points));
  EXPECT_TRUE(BitEqual(actual.temperature, expected.temperature));
  EXPECT_TRUE(BitEqual(actual.acceptance, expected.acceptance));
  EXPECT_EQ(actual.mark, expected.mark);
  EXPECT_EQ(actual.note, expected.note);
  EXPECT_EQ(actual.stopped, expected.stopped);
}

void ExpectSameConstraint(const InducedConstraint& actual, const InducedConstraint& expected) {
  EXPECT_EQ(actual.constraint, expected.constraint);
  EXPECT_EQ(actual.test_better, expected.test_better);
  EXPECT_EQ(actual.test_worse, expected.test_worse);
  EXPECT_TRUE(BitEqual(actual.difference, expected.difference));
  EXPECT_TRUE(BitEqual(actual.threshold, expected.threshold));
  EXPECT_EQ(actual.added, expected.added);
}

// Doubles that a decimal text representation with too few digits would not round-trip.
std::vector<TestRecord> FixtureTests() {
  std::vector<TestRecord> tests(3);
  tests[0].index = 0;
  tests[0].design = DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8});
  tests[0].fitness = {-4.17144, 0.04529, 0.1 + 0.2, 2000};
  tests[0].note = "initial";

  tests[1].index = 3;
  tests[1].design = DesignPoint({2, 3, 10, 11, 9, 6, 4, 5, 7, 8});
  tests[1].fitness = {-3.8928900000000001, std::nextafter(0.061798, 1.0), 1.0 / 3.0, 1000};
  tests[1].mark = "*";
  tests[1].note = "insert 11 at rank 4, \"quoted\"\nand a second line";

  tests[2].index = 39;
  tests[2].phase = 2;
  tests[2].design = DesignPoint({2, 5, 3, 4, 7, 8, 6, 10, 11, 9});
  tests[2].fitness = {-3.05799, std::numeric_limits<double>::denorm_min(), 2.0, 16000};
  tests[2].temperature = 0.07;
  tests[2].acceptance = std::exp(-0.00673 / 0.07);
  tests[2].mark = "a";
  return tests;
}

std::vector<InducedConstraint> FixtureConstraints() {
  return {{{10, 11}, 3, 2, -3.89289 - -4.041, 0.061798, true},
          {{11, 9}, 3, 4, -3.89289 - -4.06928, std::nextafter(0.061798, 0.0), true},
          {{11, 9}, 3, 4, 0.17639, 1e-300, false}};
}

class RunStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "dca_store_test_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    db_path_ = dir_ / "run.db";
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<std::string> DirectoryListing() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) {
      names.push_back(entry.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

  // Opening `path` in either mode throws a StoreError containing `message`, and leaves the
  // directory (the file and any side files) exactly as it was.
  void ExpectRefusedUntouched(const fs::path& path, const std::string& message) {
    const std::string bytes = ReadBytes(path);
    const std::vector<std::string> listing = DirectoryListing();
    for (Mode mode : {Mode::kReadWrite, Mode::kReadOnly}) {
      SCOPED_TRACE(mode == Mode::kReadWrite ? "read-write" : "read-only");
      try {
        RunStore::Open(path, mode);
        ADD_FAILURE() << "opened " << path;
      } catch (const StoreError& e) {
        EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
      }
      EXPECT_EQ(ReadBytes(path), bytes);
      EXPECT_EQ(DirectoryListing(), listing);
    }
  }

  fs::path dir_;
  fs::path db_path_;
};

TEST_F(RunStoreTest, SavesAndLoadsExactly) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  const std::vector<TestRecord> tests = FixtureTests();
  // Saved out of order; loaded in test order.
  store.SaveTest(tests[2]);
  store.SaveTest(tests[0]);
  store.SaveTest(tests[1]);
  for (const InducedConstraint& c : FixtureConstraints()) {
    store.SaveConstraint(c);
  }

  const std::vector<TestRecord> loaded = store.LoadTests();
  ASSERT_EQ(loaded.size(), tests.size());
  for (size_t i = 0; i < tests.size(); ++i) {
    ExpectSameTest(loaded[i], tests[i]);
  }
  const std::vector<InducedConstraint> constraints = store.LoadConstraints();
  ASSERT_EQ(constraints.size(), 3u);
  for (size_t i = 0; i < constraints.size(); ++i) {
    ExpectSameConstraint(constraints[i], FixtureConstraints()[i]);
  }
}

TEST_F(RunStoreTest, NewStoreIsRunningWithNothingInIt) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  EXPECT_EQ(store.State(), "running");
  EXPECT_FALSE(store.StoredConfig().has_value());
  EXPECT_TRUE(store.LoadTests().empty());
  EXPECT_TRUE(store.LoadConstraints().empty());
  EXPECT_TRUE(store.LoadEvents().empty());
  EXPECT_EQ(store.path(), db_path_);
  EXPECT_EQ(store.mode(), Mode::kReadWrite);
}

TEST_F(RunStoreTest, FileCarriesApplicationIdVersionAndWal) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  RawDatabase raw(db_path_);
  EXPECT_EQ(raw.Text("PRAGMA application_id"), std::to_string(0x44434131));
  EXPECT_EQ(raw.Text("PRAGMA user_version"), std::to_string(RunStore::kSchemaVersion));
  EXPECT_EQ(raw.Text("PRAGMA journal_mode"), "wal");
  const std::regex iso(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)");
  EXPECT_TRUE(std::regex_match(raw.Text("SELECT value FROM meta WHERE key = 'created_at'"), iso));
  EXPECT_TRUE(std::regex_match(raw.Text("SELECT value FROM meta WHERE key = 'updated_at'"), iso));
}

TEST_F(RunStoreTest, ReopenedReadOnlySeesEverything) {
  const nlohmann::json config = {{"seed", 7}, {"search", {{"games", 1000}, {"k", 1.0}}}};
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    store.SaveConfig(config);
    for (const TestRecord& t : FixtureTests()) {
      store.SaveTest(t);
    }
    for (const InducedConstraint& c : FixtureConstraints()) {
      store.SaveConstraint(c);
    }
    store.LogEvent("info", "phase 1 finished");
    store.LogEvent("warn", "worker w3 went silent");
    store.SetState("finished");
  }
  // The closed store left one self-contained file, and reading it creates nothing.
  EXPECT_EQ(DirectoryListing(), (std::vector<std::string>{"run.db", "run.db.lock"}));
  const std::string bytes = ReadBytes(db_path_);

  const RunStore store = RunStore::Open(db_path_, Mode::kReadOnly);
  EXPECT_EQ(store.mode(), Mode::kReadOnly);
  EXPECT_EQ(store.StoredConfig(), config);
  EXPECT_EQ(store.State(), "finished");
  const std::vector<TestRecord> tests = store.LoadTests();
  ASSERT_EQ(tests.size(), 3u);
  for (size_t i = 0; i < tests.size(); ++i) {
    ExpectSameTest(tests[i], FixtureTests()[i]);
  }
  const std::vector<InducedConstraint> constraints = store.LoadConstraints();
  ASSERT_EQ(constraints.size(), 3u);
  for (size_t i = 0; i < constraints.size(); ++i) {
    ExpectSameConstraint(constraints[i], FixtureConstraints()[i]);
  }
  const std::vector<StoredEvent> events = store.LoadEvents();
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].level, "info");
  EXPECT_EQ(events[0].message, "phase 1 finished");
  EXPECT_EQ(events[1].level, "warn");
  EXPECT_EQ(events[1].message, "worker w3 went silent");
  EXPECT_LT(events[0].id, events[1].id);
  EXPECT_EQ(DirectoryListing(), (std::vector<std::string>{"run.db", "run.db.lock"}));
  EXPECT_EQ(ReadBytes(db_path_), bytes);
}

TEST_F(RunStoreTest, ReadOnlySeesWhatTheWriterCommitsMeanwhile) {
  RunStore writer = RunStore::Open(db_path_, Mode::kReadWrite);
  const std::vector<TestRecord> tests = FixtureTests();
  writer.SaveTest(tests[0]);
  const RunStore reader = RunStore::Open(db_path_, Mode::kReadOnly);
  EXPECT_EQ(reader.LoadTests().size(), 1u);
  writer.SaveTest(tests[1]);
  writer.SetState("finished");
  EXPECT_EQ(reader.LoadTests().size(), 2u);
  EXPECT_EQ(reader.State(), "finished");
}

TEST_F(RunStoreTest, ReadOnlyOpenOfAWalFileWithoutSideFilesCreatesNothing) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    store.SaveTest(FixtureTests()[0]);
  }
  {
    // As if copied while in WAL mode: the header says WAL, but there is no -wal or -shm.
    RawDatabase raw(db_path_);
    raw.Exec("PRAGMA journal_mode=WAL");
  }
  ASSERT_EQ(DirectoryListing(), (std::vector<std::string>{"run.db", "run.db.lock"}));
  const std::string bytes = ReadBytes(db_path_);
  {
    const RunStore store = RunStore::Open(db_path_, Mode::kReadOnly);
    ASSERT_EQ(store.LoadTests().size(), 1u);
    ExpectSameTest(store.LoadTests()[0], FixtureTests()[0]);
    EXPECT_EQ(DirectoryListing(), (std::vector<std::string>{"run.db", "run.db.lock"}));
  }
  EXPECT_EQ(ReadBytes(db_path_), bytes);
}

TEST_F(RunStoreTest, WriterClosingBeforeItsReaderLeavesAReadableFile) {
  std::optional<RunStore> writer = RunStore::Open(db_path_, Mode::kReadWrite);
  writer->SaveTest(FixtureTests()[0]);
  const RunStore reader = RunStore::Open(db_path_, Mode::kReadOnly);
  writer.reset();  // cannot switch back to a rollback journal while the reader is there
  EXPECT_EQ(reader.LoadTests().size(), 1u);
  const RunStore late_reader = RunStore::Open(db_path_, Mode::kReadOnly);
  EXPECT_EQ(late_reader.LoadTests().size(), 1u);
  RunStore resumed = RunStore::Open(db_path_, Mode::kReadWrite);
  resumed.SaveTest(FixtureTests()[1]);
  EXPECT_EQ(reader.LoadTests().size(), 2u);
}

TEST_F(RunStoreTest, ReadOnlyStoreRefusesWrites) {
  { RunStore::Open(db_path_, Mode::kReadWrite); }
  RunStore store = RunStore::Open(db_path_, Mode::kReadOnly);
  EXPECT_THROW(store.SaveTest(FixtureTests()[0]), StoreError);
  EXPECT_THROW(store.SaveConstraint(FixtureConstraints()[0]), StoreError);
  EXPECT_THROW(store.SaveConfig({{"seed", 1}}), StoreError);
  EXPECT_THROW(store.SetState("finished"), StoreError);
  EXPECT_THROW(store.LogEvent("info", "x"), StoreError);
  EXPECT_TRUE(store.LoadTests().empty());
}

TEST_F(RunStoreTest, ReadOnlyOpenOfAMissingFileFailsAndCreatesNothing) {
  try {
    RunStore::Open(db_path_, Mode::kReadOnly);
    FAIL() << "opened a missing file";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find(db_path_.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(DirectoryListing().empty());
}

TEST_F(RunStoreTest, AnEmptyFileIsRefusedReadOnlyAndInitialisedReadWrite) {
  WriteBytes(db_path_, "");
  EXPECT_THROW(RunStore::Open(db_path_, Mode::kReadOnly), StoreError);
  EXPECT_EQ(DirectoryListing(), std::vector<std::string>{"run.db"});
  EXPECT_EQ(fs::file_size(db_path_), 0u);
  // SQLite takes a zero-byte file for a new database, and so does the master.
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  EXPECT_EQ(store.State(), "running");
}

TEST_F(RunStoreTest, RefusesAnotherApplicationsDatabaseUntouched) {
  {
    RawDatabase raw(db_path_);
    raw.Exec("CREATE TABLE customers(id INTEGER PRIMARY KEY, name TEXT)");
    raw.Exec("INSERT INTO customers(name) VALUES ('Ada')");
    raw.Exec("PRAGMA application_id = 305419896");  // 0x12345678
  }
  ExpectRefusedUntouched(db_path_,
                         "not a dca database (an SQLite file with application_id "
                         "0x12345678");
}

TEST_F(RunStoreTest, RefusesAPlainSqliteDatabaseUntouched) {
  {
    RawDatabase raw(db_path_);
    raw.Exec("PRAGMA journal_mode=WAL");
    raw.Exec("CREATE TABLE tests(x)");  // even with a table name of ours
  }
  ExpectRefusedUntouched(db_path_, "application_id 0x00000000");
}

TEST_F(RunStoreTest, RefusesAFileThatIsNotSqliteUntouched) {
  std::string garbage;
  for (int i = 0; i < 200; ++i) {
    garbage += "this is a results table, not a database\n";
  }
  WriteBytes(db_path_, garbage);
  ExpectRefusedUntouched(db_path_, "not a dca database (not an SQLite file)");
  WriteBytes(db_path_, "abc");
  ExpectRefusedUntouched(db_path_, "not a dca database (not an SQLite file)");
}

// A run of many tests, closed, so the file spans many pages and has no side files.
void WriteManyTests(const fs::path& path) {
  RunStore store = RunStore::Open(path, Mode::kReadWrite);
  TestRecord test = FixtureTests()[1];
  for (int i = 0; i < 400; ++i) {
    test.index = i;
    test.note = "a note long enough to fill pages " + std::to_string(i) + std::string(80, '.');
    store.SaveTest(test);
  }
}

TEST_F(RunStoreTest, RefusesADatabaseWithADamagedPageUntouched) {
  WriteManyTests(db_path_);
  std::string bytes = ReadBytes(db_path_);
  constexpr size_t kPage = 4096;
  ASSERT_GT(bytes.size(), 8 * kPage);
  // Page 4 is inside the tests table's b-tree: garbage where its cells are.
  for (size_t i = 3 * kPage; i < 4 * kPage; ++i) {
    bytes[i] = static_cast<char>(0xA5 ^ (i * 31));
  }
  WriteBytes(db_path_, bytes);
  ExpectRefusedUntouched(db_path_, "is corrupt (SQLite's quick_check failed)");
}

TEST_F(RunStoreTest, RefusesATruncatedDatabaseUntouched) {
  WriteManyTests(db_path_);
  const std::string bytes = ReadBytes(db_path_);
  WriteBytes(db_path_, bytes.substr(0, bytes.size() / 2));
  ExpectRefusedUntouched(db_path_, "is corrupt");
}

TEST_F(RunStoreTest, RefusesADirectory) {
  fs::create_directory(db_path_);
  for (Mode mode : {Mode::kReadWrite, Mode::kReadOnly}) {
    EXPECT_THROW(RunStore::Open(db_path_, mode), StoreError);
  }
}

TEST_F(RunStoreTest, RefusesAFileOfANewerSchemaUntouched) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    store.SaveTest(FixtureTests()[0]);
  }
  {
    RawDatabase raw(db_path_);
    raw.Exec("PRAGMA user_version = " + std::to_string(RunStore::kSchemaVersion + 1));
  }
  ExpectRefusedUntouched(db_path_, "was written by a newer dca (schema " +
                                       std::to_string(RunStore::kSchemaVersion + 1) +
                                       ", this build reads up to " +
                                       std::to_string(RunStore::kSchemaVersion) + ")");
}

TEST_F(RunStoreTest, RefusesANewerSchemaWhileItsWriterHasTheFileOpen) {
  // The newer version lives in the WAL only, not yet in the main file's header.
  { RunStore::Open(db_path_, Mode::kReadWrite); }
  RawDatabase raw(db_path_);
  raw.Exec("PRAGMA journal_mode=WAL");
  raw.Exec("PRAGMA wal_autocheckpoint=0");
  const std::string newer = std::to_string(RunStore::kSchemaVersion + 1);
  raw.Exec("PRAGMA user_version = " + newer);
  for (Mode mode : {Mode::kReadWrite, Mode::kReadOnly}) {
    EXPECT_THROW(RunStore::Open(db_path_, mode), StoreError);
  }
  EXPECT_EQ(raw.Text("PRAGMA user_version"), newer);
}

TEST_F(RunStoreTest, SaveConfigStoresTextAndHashOnce) {
  const nlohmann::json config = {{"seed", 7}, {"search", {{"games", 1000}}}};
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  store.SaveConfig(config);
  store.SaveConfig(config);  // resuming with the same config
  EXPECT_EQ(store.StoredConfig(), config);
  RawDatabase raw(db_path_);
  EXPECT_EQ(raw.Text("SELECT value FROM meta WHERE key = 'config'"), config.dump());
  EXPECT_EQ(raw.Text("SELECT value FROM meta WHERE key = 'config_hash'"),
            Fnv1a64Hex(config.dump()));
}

TEST_F(RunStoreTest, SaveConfigRefusesADifferentConfigNamingTheFields) {
  const nlohmann::json config = {{"seed", 7}, {"search", {{"games", 1000}, {"k", 1}}}};
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  store.SaveConfig(config);
  nlohmann::json other = config;
  other["search"]["games"] = 2000;
  other["seed"] = 8;
  try {
    store.SaveConfig(other);
    FAIL() << "accepted a different config";
  } catch (const StoreError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/search/games"), std::string::npos) << what;
    EXPECT_NE(what.find("/seed"), std::string::npos) << what;
    EXPECT_EQ(what.find("/search/k"), std::string::npos) << what;
  }
  EXPECT_EQ(store.StoredConfig(), config);
}

// A staged test is saved at each stage; a resumed search replays its earlier stages.
TEST_F(RunStoreTest, AStagedTestKeepsItsLatestStage) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  TestRecord first = FixtureTests()[1];
  first.fitness.games = 60;
  first.stopped = "first stage";
  store.SaveTest(first);
  TestRecord later = first;
  later.fitness.games = 120;
  later.fitness.goal_diff = -3.5;
  later.mark = "*";
  later.stopped = "beats 0 (sprt)";
  store.SaveTest(later);
  ASSERT_EQ(store.LoadTests().size(), 1u);
  ExpectSameTest(store.LoadTests()[0], later);

  store.SaveTest(first);  // the replay of its first stage changes nothing
  ExpectSameTest(store.LoadTests()[0], later);

  TestRecord other = later;
  other.fitness.games = 180;
  other.design = DesignPoint({2, 3, 10, 11, 9, 6, 4, 5, 8, 7});
  EXPECT_THROW(store.SaveTest(other), StoreError) << "a different design point is another test";
  ExpectSameTest(store.LoadTests()[0], later);
}

// Version 1 had no tests.stopped: a query reads such a file as it is, the master upgrades it.
TEST_F(RunStoreTest, AVersion1FileIsReadAsItIsAndUpgradedByTheMaster) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    store.SaveTest(FixtureTests()[1]);
  }
  {
    RawDatabase raw(db_path_);
    raw.Exec("ALTER TABLE tests DROP COLUMN stopped");
    raw.Exec(
        "DROP TABLE job_totals; DROP TABLE worker_totals; DROP TABLE recent_activity; "
        "DROP INDEX attempts_unsuccessful");
    raw.Exec("ALTER TABLE attempts DROP COLUMN lease");
    raw.Exec("ALTER TABLE attempts DROP COLUMN counts");
    raw.Exec("ALTER TABLE jobs DROP COLUMN retried_after");
    raw.Exec("DROP TABLE workers");
    raw.Exec("PRAGMA user_version = 1");
  }
  {
    const RunStore reader = RunStore::Open(db_path_, Mode::kReadOnly);
    ASSERT_EQ(reader.LoadTests().size(), 1u);
    ExpectSameTest(reader.LoadTests()[0], FixtureTests()[1]);
  }
  EXPECT_EQ(RawDatabase(db_path_).Text("PRAGMA user_version"), "1") << "a query changed it";
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    ExpectSameTest(store.LoadTests()[0], FixtureTests()[1]);
    TestRecord staged = FixtureTests()[0];
    staged.stopped = "first stage";
    store.SaveTest(staged);
    EXPECT_EQ(store.LoadTests()[0].stopped, "first stage");
  }
  EXPECT_EQ(RawDatabase(db_path_).Text("PRAGMA user_version"),
            std::to_string(RunStore::kSchemaVersion));
}

TEST_F(RunStoreTest, SavingATestAgainIsANoOpUnlessItDiffers) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  const TestRecord test = FixtureTests()[1];
  store.SaveTest(test);
  store.SaveTest(test);  // a replayed test
  ASSERT_EQ(store.LoadTests().size(), 1u);

  TestRecord conflicting = test;
  conflicting.fitness.goal_diff = std::nextafter(test.fitness.goal_diff, 0.0);
  conflicting.note = "something else";
  try {
    store.SaveTest(conflicting);
    FAIL() << "accepted a conflicting test";
  } catch (const StoreError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("test 3 is stored already with a different goal_diff, note"),
              std::string::npos)
        << what;
  }
  const std::vector<TestRecord> tests = store.LoadTests();
  ASSERT_EQ(tests.size(), 1u);
  ExpectSameTest(tests[0], test);

  TestRecord phase2 = FixtureTests()[2];
  store.SaveTest(phase2);
  phase2.temperature.reset();
  EXPECT_THROW(store.SaveTest(phase2), StoreError);
}

TEST_F(RunStoreTest, RefusesNaN) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  TestRecord test = FixtureTests()[2];
  test.acceptance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(store.SaveTest(test), StoreError);
  InducedConstraint constraint = FixtureConstraints()[0];
  constraint.difference = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(store.SaveConstraint(constraint), StoreError);
  EXPECT_TRUE(store.LoadTests().empty());
  EXPECT_TRUE(store.LoadConstraints().empty());
}

TEST_F(RunStoreTest, StateIsRunningOrFinished) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    EXPECT_EQ(store.State(), "running");
    store.SetState("finished");
    EXPECT_THROW(store.SetState("paused"), std::invalid_argument);
    EXPECT_EQ(store.State(), "finished");
  }
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  EXPECT_EQ(store.State(), "finished");  // reopening does not reset it
  store.SetState("running");
  EXPECT_EQ(store.State(), "running");
}

TEST_F(RunStoreTest, ReopeningReadWriteKeepsEverything) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    store.SaveTest(FixtureTests()[0]);
    store.SaveConstraint(FixtureConstraints()[0]);
  }
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  store.SaveTest(FixtureTests()[1]);
  store.SaveConstraint(FixtureConstraints()[1]);
  EXPECT_EQ(store.LoadTests().size(), 2u);
  const std::vector<InducedConstraint> constraints = store.LoadConstraints();
  ASSERT_EQ(constraints.size(), 2u);
  ExpectSameConstraint(constraints[0], FixtureConstraints()[0]);
  ExpectSameConstraint(constraints[1], FixtureConstraints()[1]);
}

TEST_F(RunStoreTest, SynchronousIsNormalUnlessSetToFull) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  EXPECT_EQ(store.Synchronous(), "normal");
  store.SetSynchronous("full");
  EXPECT_EQ(store.Synchronous(), "full");
  store.SetSynchronous("normal");
  EXPECT_EQ(store.Synchronous(), "normal");
  EXPECT_THROW(store.SetSynchronous("off"), std::invalid_argument);
  EXPECT_EQ(store.Synchronous(), "normal");
  const RunStore reader = RunStore::Open(db_path_, Mode::kReadOnly);
  EXPECT_THROW(const_cast<RunStore&>(reader).SetSynchronous("full"), StoreError);
}

TEST_F(RunStoreTest, IsMovable) {
  RunStore first = RunStore::Open(db_path_, Mode::kReadWrite);
  RunStore second = std::move(first);
  second.SaveTest(FixtureTests()[0]);
  RunStore third = RunStore::Open(dir_ / "other.db", Mode::kReadWrite);
  third = std::move(second);
  EXPECT_EQ(third.path(), db_path_);
  EXPECT_EQ(third.LoadTests().size(), 1u);
}

TEST_F(RunStoreTest, FailsInADirectoryThatDoesNotExistCreatingNothing) {
  EXPECT_THROW(RunStore::Open(dir_ / "missing" / "run.db", Mode::kReadWrite), StoreError);
  EXPECT_TRUE(DirectoryListing().empty());
}

// A clock the test moves: 2019-07-02 at the given time of day.
class FakeClock {
 public:
  FakeClock() : time_(std::make_shared<std::chrono::system_clock::time_point>()) {
    Set("08:00:00.000");
  }
  void Set(const std::string& time_of_day) {
    *time_ = *ParseTimestamp("2019-07-02T" + time_of_day + "Z");
  }
  StoreClock clock() const {
    return [time = time_] { return *time; };
  }

 private:
  std::shared_ptr<std::chrono::system_clock::time_point> time_;
};

MatchJob Job(int64_t test, int opponent, int game) {
  MatchJob job;
  job.test = test;
  job.opponent = opponent;
  job.game_index = game;
  job.seed = static_cast<uint64_t>(1000 + 10 * opponent + game);
  job.side = game % 2 == 1 ? Side::kRight : Side::kLeft;
  job.design = DesignPoint({2, 3, 4});
  return job;
}

// Two tests of two opponents and two games each: jobs 1..8.
std::vector<MatchJob> TwoTests() {
  std::vector<MatchJob> jobs;
  for (int test = 0; test < 2; ++test) {
    for (int opponent = 0; opponent < 2; ++opponent) {
      for (int game = 0; game < 2; ++game) {
        jobs.push_back(Job(test, opponent, game));
      }
    }
  }
  return jobs;
}

void Lease(RunStore& store, int64_t job, int attempt, const std::string& worker) {
  JobWrites writes;
  writes.leased.push_back({job, attempt, worker, "", "", "lease-" + std::to_string(job), false});
  store.Commit(writes);
}

void End(RunStore& store, int64_t job, int attempt, const std::string& worker,
         const std::string& result, const std::string& detail) {
  JobWrites writes;
  // As the broker counts them: what neither the master nor a stopping worker chose.
  const bool counts = result != "ok" && result != "abandoned" && result != "cancelled";
  writes.ended.push_back({job, attempt, worker, result, detail, "", counts});
  store.Commit(writes);
}

void Done(RunStore& store, int64_t job, int attempt, const std::string& worker, int goals_for,
          int goals_against) {
  JobWrites writes;
  writes.ended.push_back({job, attempt, worker, "ok", "", "", false});
  writes.done.push_back({job, attempt, worker, {goals_for, goals_against, 600.25}});
  store.Commit(writes);
}

JobFilter Filter(std::optional<int64_t> test, std::optional<int> opponent = {},
                 std::optional<std::string> state = {}, std::optional<std::string> worker = {}) {
  JobFilter filter;
  filter.test = test;
  filter.opponent = opponent;
  filter.state = std::move(state);
  filter.worker = std::move(worker);
  return filter;
}

std::vector<int64_t> Ids(const std::vector<JobRecord>& jobs) {
  std::vector<int64_t> ids;
  for (const JobRecord& job : jobs) {
    ids.push_back(job.id);
  }
  return ids;
}

TEST(TimestampTest, FormatsAndParsesIsoUtcWithMilliseconds) {
  using std::chrono::milliseconds;
  const std::chrono::system_clock::time_point epoch{};
  EXPECT_EQ(FormatTimestamp(epoch), "1970-01-01T00:00:00.000Z");
  const auto time = epoch + milliseconds(1562055330125);  // 2019-07-02T08:15:30.125Z
  EXPECT_EQ(FormatTimestamp(time), "2019-07-02T08:15:30.125Z");
  EXPECT_EQ(ParseTimestamp("2019-07-02T08:15:30.125Z"), time);
  EXPECT_EQ(FormatTimestamp(*ParseTimestamp("2024-02-29T23:59:59.999Z")),
            "2024-02-29T23:59:59.999Z");
  // Sub-millisecond parts are cut, never rounded up into the next second.
  EXPECT_EQ(FormatTimestamp(time + std::chrono::microseconds(999)), "2019-07-02T08:15:30.125Z");
  for (const char* bad :
       {"", "2019-07-02T08:15:30Z", "2019-07-02T08:15:30.125", "2019-13-02T08:15:30.125Z",
        "2019-02-30T08:15:30.125Z", "2019-07-02T24:00:00.000Z", "2019-07-02 08:15:30.125Z",
        "2019-07-02T08:15:3x.125Z"}) {
    EXPECT_FALSE(ParseTimestamp(bad).has_value()) << bad;
  }
}

TEST_F(RunStoreTest, EveryTimestampComesFromTheInjectedClock) {
  FakeClock clock;
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite, clock.clock());
  EXPECT_EQ(store.CreatedAt(), "2019-07-02T08:00:00.000Z");
  EXPECT_EQ(store.UpdatedAt(), "2019-07-02T08:00:00.000Z");
  clock.Set("08:01:00.000");
  store.SaveTest(FixtureTests()[0]);
  EXPECT_EQ(store.UpdatedAt(), "2019-07-02T08:01:00.000Z");
  clock.Set("08:02:00.000");
  store.LogEvent("info", "x");
  EXPECT_EQ(store.LoadEvents()[0].at, "2019-07-02T08:02:00.000Z");
  clock.Set("08:03:00.000");
  store.EnsureJobs({Job(0, 0, 0)});
  Lease(store, 1, 1, "w1");
  EXPECT_EQ(store.UpdatedAt(), "2019-07-02T08:03:00.000Z");  // games count as updates
  clock.Set("08:04:00.000");
  Done(store, 1, 1, "w1", 1, 0);
  EXPECT_EQ(store.LoadJob(1)->finished_at, "2019-07-02T08:04:00.000Z");
  clock.Set("08:05:00.000");
  store.PutInfo("progress", {{"test", 0}});
  EXPECT_EQ(store.UpdatedAt(), "2019-07-02T08:05:00.000Z");  // so is the master's progress
  EXPECT_EQ(store.CreatedAt(), "2019-07-02T08:00:00.000Z");

  std::vector<std::string> attempt;
  store.ReadTable(
      "attempts", [](const std::vector<std::string>&) {},
      [&](const std::vector<StoredValue>& row) {
        attempt = {std::get<std::string>(row[3]), std::get<std::string>(row[4])};
      });
  EXPECT_EQ(attempt,
            (std::vector<std::string>{"2019-07-02T08:03:00.000Z", "2019-07-02T08:04:00.000Z"}));
}

// A speculative guess at the next new test holds jobs under its number; if the search then
// evaluates another design point as that test, the guess's games are parked, not lost.
TEST_F(RunStoreTest, AWrongGuessIsParkedAndTheTestGetsJobsOfItsOwn) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  using OnConflict = RunStore::OnConflict;
  const std::vector<MatchJob> guess = {Job(3, 0, 0), Job(3, 0, 1)};  // design {2, 3, 4}
  const std::vector<JobRecord> guessed = store.EnsureJobs(guess, OnConflict::kLeaveOut);
  ASSERT_EQ(guessed.size(), 2u);
  Done(store, guessed[0].id, 1, "w1", 2, 0);

  std::vector<MatchJob> asked = guess;
  for (MatchJob& job : asked) {
    job.design = DesignPoint({4, 3, 2});
  }
  EXPECT_THROW(store.EnsureJobs(asked), StoreError) << "conflicts are refused unless asked";
  // Another guess never displaces one: the conflicting jobs are left out.
  EXPECT_TRUE(store.EnsureJobs(asked, OnConflict::kLeaveOut).empty());

  const std::vector<JobRecord> own = store.EnsureJobs(asked, OnConflict::kParkGuesses);
  ASSERT_EQ(own.size(), 2u);
  for (const JobRecord& job : own) {
    EXPECT_EQ(job.state, "queued");
    EXPECT_EQ(job.match.design, DesignPoint({4, 3, 2}));
    EXPECT_NE(job.id, guessed[0].id);
    EXPECT_NE(job.id, guessed[1].id);
  }
  const std::optional<JobRecord> parked = store.LoadJob(guessed[0].id);
  ASSERT_TRUE(parked.has_value());
  EXPECT_EQ(parked->match.test, -guessed[0].id);
  EXPECT_EQ(parked->state, "done") << "the guess's finished game is kept";
  EXPECT_EQ(parked->match.design, DesignPoint({2, 3, 4}));
  EXPECT_EQ(store.CountJobsByState(3).total, 2);
  EXPECT_EQ(store.TestsWithJobs(), (std::pair<int64_t, int64_t>{3, 3}));

  // Once the test is stored, a conflict is a different search again.
  TestRecord test = FixtureTests()[1];
  test.design = DesignPoint({4, 3, 2});
  store.SaveTest(test);
  EXPECT_THROW(store.EnsureJobs(guess, OnConflict::kParkGuesses), StoreError);
  EXPECT_EQ(store.CountJobsByState(3).total, 2);
}

TEST_F(RunStoreTest, LoadJobsGathersEveryAttemptOfEveryJob) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  store.EnsureJobs(TwoTests());
  // Attempts in an order unlike the jobs', as a broker writes them.
  Lease(store, 8, 1, "w2");
  Lease(store, 1, 1, "w1");
  End(store, 8, 1, "w2", "lost", "lost: worker w2 went silent");
  Lease(store, 8, 2, "w1");
  End(store, 8, 2, "w1", "abandoned", "abandoned: worker stopping");
  Lease(store, 8, 3, "w3");
  End(store, 8, 3, "w3", "runner_error", "player 7 died");
  Lease(store, 8, 4, "w2");
  End(store, 8, 4, "w2", "cancelled", "the search asked for other games");
  Lease(store, 8, 5, "w1");
  Done(store, 8, 5, "w1", 3, 1);
  Done(store, 1, 1, "w1", 0, 2);
  Lease(store, 5, 1, "w3");
  End(store, 5, 1, "w3", "timeout", "timeout: killed");
  {
    JobWrites writes;
    writes.failed.push_back(5);
    store.Commit(writes);
  }
  Lease(store, 6, 1, "w2");  // still out

  const std::vector<JobRecord> jobs = store.LoadJobs({});
  ASSERT_EQ(Ids(jobs), (std::vector<int64_t>{1, 2, 3, 4, 5, 6, 7, 8}));
  for (const JobRecord& job : jobs) {
    SCOPED_TRACE("job " + std::to_string(job.id));
    const std::optional<JobRecord> one = store.LoadJob(job.id);
    ASSERT_TRUE(one.has_value());
    EXPECT_EQ(job.attempts, one->attempts);
    EXPECT_EQ(job.failures, one->failures);
    EXPECT_EQ(job.leased_to, one->leased_to);
    EXPECT_EQ(job.state, one->state);
    EXPECT_EQ(job.finished_at, one->finished_at);
    EXPECT_EQ(job.last_failure.has_value(), one->last_failure.has_value());
  }
  const JobRecord& eight = jobs[7];
  EXPECT_EQ(eight.state, "done");
  EXPECT_EQ(eight.worker, "w1");
  EXPECT_EQ(eight.attempts, 5);
  // runner_error; lost (its worker died), abandoned and cancelled do not count
  EXPECT_EQ(eight.failures, 1);
  ASSERT_EQ(eight.losses.size(), 1u);
  EXPECT_EQ(eight.losses[0].worker, "w2");
  EXPECT_EQ(eight.leases_after_first_loss, 3);  // abandoned, runner_error and ok
  EXPECT_EQ(eight.leased_to,
            (std::map<int, std::string>{{1, "w2"}, {2, "w1"}, {3, "w3"}, {4, "w2"}, {5, "w1"}}));
  ASSERT_TRUE(eight.last_failure.has_value());
  EXPECT_EQ(eight.last_failure->attempt, 3);
  EXPECT_EQ(eight.last_failure->worker, "w3");
  EXPECT_EQ(eight.last_failure->result, "runner_error");
  EXPECT_EQ(eight.last_failure->detail, "player 7 died");
  ASSERT_TRUE(eight.outcome.has_value());
  EXPECT_EQ(eight.outcome->goals_for, 3);
  EXPECT_EQ(eight.outcome->duration_s, 600.25);
  EXPECT_EQ(jobs[4].state, "failed");
  EXPECT_EQ(jobs[4].last_failure->result, "timeout");
  EXPECT_EQ(jobs[5].attempts, 1);
  EXPECT_FALSE(jobs[5].last_failure.has_value());
  EXPECT_EQ(jobs[5].leased_to, (std::map<int, std::string>{{1, "w2"}}));
  EXPECT_EQ(jobs[1].attempts, 0);
  EXPECT_TRUE(jobs[1].finished_at.empty());

  // Filters, alone and together; the attempts stay with their jobs.
  EXPECT_EQ(Ids(store.LoadJobs(Filter(1))), (std::vector<int64_t>{5, 6, 7, 8}));
  EXPECT_EQ(Ids(store.LoadJobs(Filter({}, 1))), (std::vector<int64_t>{3, 4, 7, 8}));
  EXPECT_EQ(Ids(store.LoadJobs(Filter({}, {}, "done"))), (std::vector<int64_t>{1, 8}));
  EXPECT_EQ(Ids(store.LoadJobs(Filter({}, {}, {}, "w1"))), (std::vector<int64_t>{1, 8}));
  const std::vector<JobRecord> filtered = store.LoadJobs(Filter(1, 1, "done", "w1"));
  ASSERT_EQ(Ids(filtered), (std::vector<int64_t>{8}));
  EXPECT_EQ(filtered[0].leased_to.size(), 5u);
  EXPECT_TRUE(store.LoadJobs(Filter(7)).empty());

  // ForEachJob yields the same, one at a time.
  std::vector<int64_t> visited;
  store.ForEachJob(Filter({}, 0), [&](const JobRecord& job) { visited.push_back(job.id); });
  EXPECT_EQ(visited, (std::vector<int64_t>{1, 2, 5, 6}));
}

TEST_F(RunStoreTest, CountsForStatus) {
  FakeClock clock;
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite, clock.clock());
  EXPECT_FALSE(store.TestsWithJobs().has_value());
  EXPECT_EQ(store.CountJobsByState().total, 0);
  EXPECT_TRUE(store.WorkerNames().empty());
  store.EnsureJobs(TwoTests());
  clock.Set("08:10:00.000");
  Lease(store, 1, 1, "w1");
  Lease(store, 2, 1, "w2");
  Lease(store, 5, 1, "w2");
  clock.Set("08:20:00.000");
  Done(store, 1, 1, "w1", 1, 0);
  End(store, 2, 1, "w2", "lost", "lost: worker w2 went silent");
  End(store, 5, 1, "w2", "lost", "lost: worker w2 went silent");
  Lease(store, 2, 2, "w1");
  clock.Set("08:29:00.000");
  Done(store, 2, 2, "w1", 0, 0);
  Lease(store, 5, 2, "w3");
  End(store, 5, 2, "w3", "runner_error", "x");
  {
    JobWrites writes;
    writes.failed.push_back(5);
    store.Commit(writes);
  }

  const JobCounts all = store.CountJobsByState();
  EXPECT_EQ(all.total, 8);
  EXPECT_EQ(all.done, 2);
  EXPECT_EQ(all.failed, 1);
  EXPECT_EQ(all.queued(), 5);
  const JobCounts second = store.CountJobsByState(1);
  EXPECT_EQ(second.total, 4);
  EXPECT_EQ(second.done, 0);
  EXPECT_EQ(second.failed, 1);
  EXPECT_EQ(store.CountJobsByState(9).total, 0);
  EXPECT_EQ(store.TestsWithJobs(), std::make_pair(int64_t{0}, int64_t{1}));
  EXPECT_EQ(store.CountGamesFinishedSince({"2019-07-02T08:29:00.000Z", "2019-07-02T08:20:00.000Z",
                                           "2019-07-02T08:29:01.000Z"}),
            (std::vector<int64_t>{1, 2, 0}));
  EXPECT_EQ(store.CountFailedAttempts(),
            (std::map<std::string, int64_t>{{"lost", 2}, {"runner_error", 1}}));

  const std::vector<WorkerActivity> active = store.WorkersActiveSince("2019-07-02T08:20:00.000Z");
  ASSERT_EQ(active.size(), 2u);
  EXPECT_EQ(active[0].worker, "w1");
  EXPECT_EQ(active[0].leases, 1);
  EXPECT_EQ(active[0].games, 2);  // both its results were stored since
  EXPECT_EQ(active[0].games_total, 2);
  EXPECT_EQ(active[0].last_leased_at, "2019-07-02T08:20:00.000Z");
  EXPECT_EQ(active[1].worker, "w3");
  EXPECT_EQ(active[1].games, 0);
  EXPECT_EQ(store.WorkersActiveSince("2019-07-02T08:29:01.000Z").size(), 0u);

  EXPECT_TRUE(store.HasWorker("w2"));  // leased, never counted
  EXPECT_FALSE(store.HasWorker("w4"));
  EXPECT_EQ(store.WorkerNames(), (std::vector<std::string>{"w1", "w2", "w3"}));
}

TEST_F(RunStoreTest, ReadTableGivesEveryColumnAsStored) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  store.SaveTest(FixtureTests()[2]);
  store.SaveTest(FixtureTests()[0]);
  std::vector<std::string> columns;
  std::vector<std::vector<StoredValue>> rows;
  store.ReadTable(
      "tests", [&](const std::vector<std::string>& names) { columns = names; },
      [&](const std::vector<StoredValue>& row) { rows.push_back(row); });
  EXPECT_EQ(columns, (std::vector<std::string>{"test", "phase", "assignment", "games", "goal_diff",
                                               "std_error", "points", "temperature", "acceptance",
                                               "mark", "note", "recorded_at", "stopped"}));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(std::get<int64_t>(rows[0][0]), 0);  // primary key order
  EXPECT_TRUE(std::holds_alternative<std::monostate>(rows[0][7]));
  EXPECT_EQ(std::get<double>(rows[0][4]), -4.17144);
  EXPECT_EQ(std::get<double>(rows[1][5]), std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(std::get<std::string>(rows[1][2]), "2 5 3 4 7 8 6 10 11 9");
  EXPECT_EQ(std::get<double>(rows[1][7]), 0.07);

  for (const std::string& table : RunStore::TableNames()) {
    bool header = false;
    store.ReadTable(
        table, [&](const std::vector<std::string>& names) { header = !names.empty(); },
        [](const std::vector<StoredValue>&) {});
    EXPECT_TRUE(header) << table;
  }
  EXPECT_THROW(store.ReadTable(
                   "sqlite_master", [](const std::vector<std::string>&) {},
                   [](const std::vector<StoredValue>&) {}),
               std::invalid_argument);
}

TEST_F(RunStoreTest, ReadConsistentlyReadsOneSnapshotWithoutHoldingTheWriterUp) {
  RunStore writer = RunStore::Open(db_path_, Mode::kReadWrite);
  writer.SaveTest(FixtureTests()[0]);
  const RunStore reader = RunStore::Open(db_path_, Mode::kReadOnly);
  reader.ReadConsistently([&] {
    EXPECT_EQ(reader.LoadTests().size(), 1u);
    writer.SaveTest(FixtureTests()[1]);  // does not wait for the reader
    writer.EnsureJobs({Job(3, 0, 0)});
    EXPECT_EQ(reader.LoadTests().size(), 1u);
    reader.ReadConsistently([&] { EXPECT_EQ(reader.CountJobsByState().total, 0); });  // nests
    EXPECT_TRUE(reader.LoadJobs({}).empty());
  });
  EXPECT_EQ(reader.LoadTests().size(), 2u);
  EXPECT_EQ(reader.LoadJobs({}).size(), 1u);
  // An exception inside ends the snapshot too.
  EXPECT_THROW(reader.ReadConsistently([] { throw std::runtime_error("x"); }), std::runtime_error);
  writer.SaveTest(FixtureTests()[2]);
  EXPECT_EQ(reader.LoadTests().size(), 3u);
}

TEST_F(RunStoreTest, ReadOnlyQueriesOfAClosedRunCreateNoSideFiles) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    store.EnsureJobs(TwoTests());
    Lease(store, 1, 1, "w1");
    Done(store, 1, 1, "w1", 1, 1);
    store.PutInfo("progress", {{"test", 0}});
  }
  const std::string bytes = ReadBytes(db_path_);
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadOnly);
    store.ReadConsistently([&] {
      EXPECT_EQ(store.LoadJobs({}).size(), 8u);
      EXPECT_EQ(store.CountJobsByState().done, 1);
      EXPECT_EQ(store.CountGamesFinishedSince({""}), std::vector<int64_t>{1});
      EXPECT_EQ(store.CountFailedAttempts().size(), 0u);
      EXPECT_EQ(store.WorkersActiveSince("").size(), 1u);
      store.ReadTable(
          "jobs", [](const std::vector<std::string>&) {}, [](const std::vector<StoredValue>&) {});
    });
    EXPECT_EQ(DirectoryListing(), (std::vector<std::string>{"run.db", "run.db.lock"}));
    EXPECT_THROW(store.PutInfo("progress", {}), StoreError);
  }
  EXPECT_EQ(DirectoryListing(), (std::vector<std::string>{"run.db", "run.db.lock"}));
  EXPECT_EQ(ReadBytes(db_path_), bytes);
}

TEST(Fnv1a64HexTest, MatchesTheReferenceVectors) {
  EXPECT_EQ(Fnv1a64Hex(""), "cbf29ce484222325");
  EXPECT_EQ(Fnv1a64Hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(Fnv1a64Hex("foobar"), "85944171f73967e8");
}

// Version 2 had no lease tokens, no counts and no workers: a query reads its attempts by the
// rule they were written by, and the master's upgrade keeps that rule for them.
TEST_F(RunStoreTest, AVersion2FileKeepsItsFailureCountsThroughTheUpgrade) {
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    const std::vector<JobRecord> jobs = store.EnsureJobs({Job(0, 0, 0), Job(0, 0, 1)});
    for (const auto& [attempt, result] : std::vector<std::pair<int, std::string>>{
             {1, "runner_error"}, {2, "abandoned"}, {3, "lost"}, {4, "ok"}}) {
      Lease(store, jobs[0].id, attempt, "w1");
      if (result == "ok") {
        Done(store, jobs[0].id, attempt, "w1", 2, 1);
      } else {
        End(store, jobs[0].id, attempt, "w1", result, "");
      }
    }
    Lease(store, jobs[1].id, 1, "w2");  // still out
  }
  {
    RawDatabase raw(db_path_);
    raw.Exec("ALTER TABLE attempts DROP COLUMN lease");
    raw.Exec("ALTER TABLE attempts DROP COLUMN counts");
    raw.Exec("ALTER TABLE jobs DROP COLUMN retried_after");
    raw.Exec("DROP TABLE workers");
    raw.Exec(
        "DROP TABLE job_totals; DROP TABLE worker_totals; DROP TABLE recent_activity; "
        "DROP INDEX attempts_unsuccessful");
    raw.Exec("PRAGMA user_version = 2");
  }
  const auto failures = [](const RunStore& store) {
    std::vector<int> counts;
    for (const JobRecord& job : store.LoadJobs({})) {
      counts.push_back(job.failures);
      EXPECT_TRUE(job.lease_tokens.empty());
    }
    return counts;
  };
  {
    const RunStore reader = RunStore::Open(db_path_, Mode::kReadOnly);
    // The runner_error; the lost lease counted by the rule of version 2 counts no more.
    EXPECT_EQ(failures(reader), (std::vector<int>{1, 0}));
    EXPECT_TRUE(reader.LoadWorkers().empty());
  }
  EXPECT_EQ(RawDatabase(db_path_).Text("PRAGMA user_version"), "2") << "a query changed it";
  {
    RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
    EXPECT_EQ(failures(store), (std::vector<int>{1, 0}));
    EXPECT_TRUE(store.LoadWorkers().empty());
    EXPECT_EQ(store.CountOpenLeases(), 1);
  }
  EXPECT_EQ(RawDatabase(db_path_).Text("PRAGMA user_version"),
            std::to_string(RunStore::kSchemaVersion));
  EXPECT_EQ(RawDatabase(db_path_).Text("SELECT COUNT(*) FROM attempts WHERE counts IS NULL"), "1")
      << "only the open lease has no counts yet";
}

TEST_F(RunStoreTest, EndingOpenLeasesCountsAgainstNoJobAndKeepsTheirTokens) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  const std::vector<JobRecord> jobs = store.EnsureJobs({Job(0, 0, 0), Job(0, 0, 1)});
  Lease(store, jobs[0].id, 1, "w1");
  Lease(store, jobs[1].id, 1, "w1");
  Done(store, jobs[1].id, 1, "w1", 1, 0);
  EXPECT_EQ(store.CountOpenLeases(), 1);
  EXPECT_EQ(store.EndOpenLeases("lost", "the master stopped"), 1);
  EXPECT_EQ(store.CountOpenLeases(), 0);
  EXPECT_EQ(store.EndOpenLeases("lost", "the master stopped"), 0);
  const JobRecord job = *store.LoadJob(jobs[0].id);
  EXPECT_EQ(job.failures, 0) << "a master stopping is not the job's fault";
  ASSERT_TRUE(job.last_failure);
  EXPECT_EQ(job.last_failure->result, "lost");
  EXPECT_EQ(job.last_failure->detail, "the master stopped");
  EXPECT_EQ(job.lease_tokens.at(1), "lease-" + std::to_string(jobs[0].id))
      << "a result the worker still sends can be checked";
}

TEST_F(RunStoreTest, WorkersAreSeenQuarantinedAndReleased) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  JobWrites writes;
  writes.seen.push_back({"node1", true, "n1.cluster"});
  writes.seen.push_back({"laptop:77", false, "laptop"});
  store.Commit(writes);
  writes = JobWrites();
  writes.seen.push_back({"node1", true, "n1b.cluster"});
  writes.quarantined.push_back({"node1", "its last 3 games failed"});
  store.Commit(writes);
  std::vector<WorkerRecord> workers = store.LoadWorkers();
  ASSERT_EQ(workers.size(), 2u);
  EXPECT_EQ(workers[1].worker, "node1");
  EXPECT_TRUE(workers[1].authenticated);
  EXPECT_EQ(workers[1].host, "n1b.cluster") << "the latest hello's host";
  EXPECT_TRUE(workers[1].quarantined());
  EXPECT_EQ(workers[1].quarantine_reason, "its last 3 games failed");
  EXPECT_FALSE(workers[0].quarantined());
  EXPECT_FALSE(workers[0].authenticated);

  // Released beside the running master, which holds the lock.
  RunStore side = RunStore::Open(db_path_, Mode::kSideWrite);
  EXPECT_TRUE(side.ReleaseWorker("node1"));
  EXPECT_FALSE(side.ReleaseWorker("node1"));
  EXPECT_FALSE(side.ReleaseWorker("laptop:77"));
  EXPECT_FALSE(store.LoadWorkers()[1].quarantined());
  EXPECT_THROW(side.SaveTest(FixtureTests()[0]), StoreError) << "a side write is only that";
}

TEST_F(RunStoreTest, ASecondWriterIsRefusedNamingTheFirstAndQueriesStillRead) {
  RunStore store = RunStore::Open(db_path_, Mode::kReadWrite);
  store.SaveTest(FixtureTests()[0]);
  try {
    RunStore::Open(db_path_, Mode::kReadWrite);
    FAIL() << "a second writer was let in";
  } catch (const StoreError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("is in use by another master"), std::string::npos) << what;
    EXPECT_NE(what.find("pid " + std::to_string(getpid())), std::string::npos) << what;
    EXPECT_NE(what.find("since 20"), std::string::npos) << what;
  }
  EXPECT_EQ(RunStore::Open(db_path_, Mode::kReadOnly).LoadTests().size(), 1u);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(RunStore::Open(db_path_, Mode::kReadWrite, {}, std::chrono::milliseconds(600)),
               StoreError);
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(600));
}

}  // namespace
}  // namespace dca
