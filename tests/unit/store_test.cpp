#include "master/store/run_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <regex>
#include <stdexcept>
#include <string>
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
  EXPECT_EQ(raw.Text("PRAGMA user_version"), "1");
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
  EXPECT_EQ(DirectoryListing(), std::vector<std::string>{"run.db"});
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
  EXPECT_EQ(DirectoryListing(), std::vector<std::string>{"run.db"});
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
  ASSERT_EQ(DirectoryListing(), std::vector<std::string>{"run.db"});
  const std::string bytes = ReadBytes(db_path_);
  {
    const RunStore store = RunStore::Open(db_path_, Mode::kReadOnly);
    ASSERT_EQ(store.LoadTests().size(), 1u);
    ExpectSameTest(store.LoadTests()[0], FixtureTests()[0]);
    EXPECT_EQ(DirectoryListing(), std::vector<std::string>{"run.db"});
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
    raw.Exec("PRAGMA user_version = 2");
  }
  ExpectRefusedUntouched(db_path_,
                         "was written by a newer dca (schema 2, this build reads up to 1)");
}

TEST_F(RunStoreTest, RefusesANewerSchemaWhileItsWriterHasTheFileOpen) {
  // The newer version lives in the WAL only, not yet in the main file's header.
  { RunStore::Open(db_path_, Mode::kReadWrite); }
  RawDatabase raw(db_path_);
  raw.Exec("PRAGMA journal_mode=WAL");
  raw.Exec("PRAGMA wal_autocheckpoint=0");
  raw.Exec("PRAGMA user_version = 2");
  for (Mode mode : {Mode::kReadWrite, Mode::kReadOnly}) {
    EXPECT_THROW(RunStore::Open(db_path_, mode), StoreError);
  }
  EXPECT_EQ(raw.Text("PRAGMA user_version"), "2");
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

TEST(Fnv1a64HexTest, MatchesTheReferenceVectors) {
  EXPECT_EQ(Fnv1a64Hex(""), "cbf29ce484222325");
  EXPECT_EQ(Fnv1a64Hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(Fnv1a64Hex("foobar"), "85944171f73967e8");
}

}  // namespace
}  // namespace dca
