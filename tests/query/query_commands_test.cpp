// The query commands as dca-master runs them (AddQueryCommands), against fixture databases
// written through RunStore with a fake clock: every command in every format, with its exact
// output; argument errors; queries while the master writes; and no file left behind.
#include "master/cli/query_commands.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "master/store/run_store.h"
#include "tests/query/fixture.h"
#include "tests/support/subcommand.h"

namespace dca {
namespace {

namespace fs = std::filesystem;
using testing::FixtureNow;
using testing::FixtureWriter;

using Result = testing::SubcommandResult;

// Runs `args` as dca-master's MasterMain would, with the query commands only; "now" is the
// fixture's 08:30:00.
Result Query(std::vector<std::string> args) {
  return testing::RunSubcommand(std::move(args), [](CLI::App& app, std::function<int()>& action,
                                                    std::ostream* out, std::ostream* err) {
    AddQueryCommands(app, action, {out, err, [] { return FixtureNow(); }});
  });
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::vector<std::string> Listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

fs::path MakeTempDir() {
  std::string pattern = (fs::temp_directory_path() / "dca_query_test_XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) {
    throw std::runtime_error("mkdtemp failed");
  }
  return pattern;
}

// Two fixture runs, written once: one in the middle of phase 1, one finished.
class QueryCommandsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(MakeTempDir());
    {
      FixtureWriter writer(Running());
      testing::WriteRunningFixture(writer);
    }
    {
      FixtureWriter writer(Finished());
      testing::WriteFinishedFixture(writer);
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override { scratch_ = MakeTempDir(); }
  void TearDown() override { fs::remove_all(scratch_); }

  static fs::path Running() { return *dir_ / "running.db"; }
  static fs::path Finished() { return *dir_ / "finished.db"; }

  static fs::path* dir_;
  fs::path scratch_;  // per test
};

fs::path* QueryCommandsTest::dir_ = nullptr;

TEST_F(QueryCommandsTest, MatchesTable) {
  const Result r = Query({"matches", "--db", Running()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(
      r.out,
      "job  test  opponent     game        seed  side   worker      attempts  status  for  against "
      " diff  duration_s  finished_at           last_failure\n"
      "  1     0  HELIOS2018      0   620203426  left   w1                 1  done      0        3 "
      "   -3       600.5  2019-07-02T08:00:30Z\n"
      "  2     0  HELIOS2018      1  1071080149  right  w1                 1  done      1        2 "
      "   -1       600.0  2019-07-02T08:00:30Z\n"
      "  3     0  MT2018          0  1779706153  left   w1                 1  done      2        2 "
      "    0       598.2  2019-07-02T08:00:30Z\n"
      "  4     0  MT2018          1   306379289  right  w1                 1  done      1        0 "
      "   +1       601.0  2019-07-02T08:00:30Z\n"
      "  5     0  Gliders2013     0  1248457124  left   w1                 1  done      3        1 "
      "   +2       600.1  2019-07-02T08:00:30Z\n"
      "  6     0  Gliders2013     1  1041111232  right  w1                 1  done      2        0 "
      "   +2       599.0  2019-07-02T08:00:30Z\n"
      "  7     1  HELIOS2018      0   620203426  left   w1                 1  done      1        1 "
      "    0       600.0  2019-07-02T08:10:00Z\n"
      "  8     1  HELIOS2018      1  1071080149  right  w1                 1  done      1        1 "
      "    0       600.0  2019-07-02T08:10:00Z\n"
      "  9     1  MT2018          0  1779706153  left   w1                 1  done      1        1 "
      "    0       600.0  2019-07-02T08:10:00Z\n"
      " 10     1  MT2018          1   306379289  right  w1                 2  done      2        1 "
      "   +1       599.5  2019-07-02T08:13:00Z  lost: worker w2 went silent\n"
      " 11     1  Gliders2013     0  1248457124  left   w1                 2  done      2        1 "
      "   +1       599.5  2019-07-02T08:13:00Z  lost: worker w2 went silent\n"
      " 12     1  Gliders2013     1  1041111232  right  w1                 2  done      2        1 "
      "   +1       599.5  2019-07-02T08:13:00Z  lost: worker w2 went silent\n"
      " 13     2  HELIOS2018      0   620203426  left   w1                 1  done      0        0 "
      "    0       600.0  2019-07-02T08:20:00Z\n"
      " 14     2  HELIOS2018      1  1071080149  right  w1                 1  done      1        3 "
      "   -2       601.5  2019-07-02T08:29:30Z\n"
      " 15     2  MT2018          0  1779706153  left                      2  queued               "
      "                                         abandoned: worker stopping\n"
      " 16     2  MT2018          1   306379289  right  w3, rack 2         1  done      4        1 "
      "   +3       600.8  2019-07-02T08:26:00Z\n"
      " 17     2  Gliders2013     0  1248457124  left                      3  failed               "
      "                                         runner_error: rcssserver exited with code 1\n"
      " 18     2  Gliders2013     1  1041111232  right                     2  queued               "
      "                                         runner_error: player 7 died\n");
}

TEST_F(QueryCommandsTest, MatchesCsv) {
  const Result r = Query({"matches", "--db", Running(), "--test", "2", "--format", "csv"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "job,test,opponent,game,seed,side,worker,attempts,status,goals_for,goals_against,goal_"
            "diff,duration_s,finished_at,failure,failure_detail\n"
            "13,2,HELIOS2018,0,620203426,left,w1,1,done,0,0,0,600,2019-07-02T08:20:00.000Z,,\n"
            "14,2,HELIOS2018,1,1071080149,right,w1,1,done,1,3,-2,601.5,2019-07-02T08:29:30.000Z,,\n"
            "15,2,MT2018,0,1779706153,left,,2,queued,,,,,,abandoned,abandoned: worker stopping\n"
            "16,2,MT2018,1,306379289,right,\"w3, rack "
            "2\",1,done,4,1,3,600.75,2019-07-02T08:26:00.000Z,,\n"
            "17,2,Gliders2013,0,1248457124,left,,3,failed,,,,,,runner_error,runner_error: "
            "rcssserver exited with code 1\n"
            "18,2,Gliders2013,1,1041111232,right,,2,queued,,,,,,runner_error,player 7 died\n");
}

TEST_F(QueryCommandsTest, MatchesJson) {
  const Result r = Query({"matches", "--db", Running(), "--test", "2", "--format", "json"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(
      r.out,
      "[\n"
      "  "
      "{\"job\":13,\"test\":2,\"opponent\":\"HELIOS2018\",\"game\":0,\"seed\":620203426,\"side\":"
      "\"left\",\"worker\":\"w1\",\"attempts\":1,\"status\":\"done\",\"goals_for\":0,\"goals_"
      "against\":0,\"goal_diff\":0,\"duration_s\":600.0,\"finished_at\":\"2019-07-02T08:20:00."
      "000Z\",\"failure\":null,\"failure_detail\":null},\n"
      "  "
      "{\"job\":14,\"test\":2,\"opponent\":\"HELIOS2018\",\"game\":1,\"seed\":1071080149,\"side\":"
      "\"right\",\"worker\":\"w1\",\"attempts\":1,\"status\":\"done\",\"goals_for\":1,\"goals_"
      "against\":3,\"goal_diff\":-2,\"duration_s\":601.5,\"finished_at\":\"2019-07-02T08:29:30."
      "000Z\",\"failure\":null,\"failure_detail\":null},\n"
      "  "
      "{\"job\":15,\"test\":2,\"opponent\":\"MT2018\",\"game\":0,\"seed\":1779706153,\"side\":"
      "\"left\",\"worker\":null,\"attempts\":2,\"status\":\"queued\",\"goals_for\":null,\"goals_"
      "against\":null,\"goal_diff\":null,\"duration_s\":null,\"finished_at\":null,\"failure\":"
      "\"abandoned\",\"failure_detail\":\"abandoned: worker stopping\"},\n"
      "  "
      "{\"job\":16,\"test\":2,\"opponent\":\"MT2018\",\"game\":1,\"seed\":306379289,\"side\":"
      "\"right\",\"worker\":\"w3, rack "
      "2\",\"attempts\":1,\"status\":\"done\",\"goals_for\":4,\"goals_against\":1,\"goal_diff\":3,"
      "\"duration_s\":600.75,\"finished_at\":\"2019-07-02T08:26:00.000Z\",\"failure\":null,"
      "\"failure_detail\":null},\n"
      "  "
      "{\"job\":17,\"test\":2,\"opponent\":\"Gliders2013\",\"game\":0,\"seed\":1248457124,\"side\":"
      "\"left\",\"worker\":null,\"attempts\":3,\"status\":\"failed\",\"goals_for\":null,\"goals_"
      "against\":null,\"goal_diff\":null,\"duration_s\":null,\"finished_at\":null,\"failure\":"
      "\"runner_error\",\"failure_detail\":\"runner_error: rcssserver exited with code 1\"},\n"
      "  "
      "{\"job\":18,\"test\":2,\"opponent\":\"Gliders2013\",\"game\":1,\"seed\":1041111232,\"side\":"
      "\"right\",\"worker\":null,\"attempts\":2,\"status\":\"queued\",\"goals_for\":null,\"goals_"
      "against\":null,\"goal_diff\":null,\"duration_s\":null,\"finished_at\":null,\"failure\":"
      "\"runner_error\",\"failure_detail\":\"player 7 died\"}\n"
      "]\n");
  const nlohmann::json parsed = nlohmann::json::parse(r.out);
  ASSERT_EQ(parsed.size(), 6u);
  EXPECT_EQ(parsed[3]["duration_s"].get<double>(), 600.75);
}

TEST_F(QueryCommandsTest, MatchesMarkdown) {
  const Result r = Query({"matches", "--db", Running(), "--test", "2", "--format", "markdown"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "| job | test | opponent | game | seed | side | worker | attempts | status | for | "
            "against | diff | duration_s | finished_at | last_failure |\n"
            "|---:|---:|:---|---:|---:|:---|:---|---:|:---|---:|---:|---:|---:|:---|:---|\n"
            "| 13 | 2 | HELIOS2018 | 0 | 620203426 | left | w1 | 1 | done | 0 | 0 | 0 | 600.0 | "
            "2019-07-02T08:20:00Z |  |\n"
            "| 14 | 2 | HELIOS2018 | 1 | 1071080149 | right | w1 | 1 | done | 1 | 3 | -2 | 601.5 | "
            "2019-07-02T08:29:30Z |  |\n"
            "| 15 | 2 | MT2018 | 0 | 1779706153 | left |  | 2 | queued |  |  |  |  |  | abandoned: "
            "worker stopping |\n"
            "| 16 | 2 | MT2018 | 1 | 306379289 | right | w3, rack 2 | 1 | done | 4 | 1 | +3 | "
            "600.8 | 2019-07-02T08:26:00Z |  |\n"
            "| 17 | 2 | Gliders2013 | 0 | 1248457124 | left |  | 3 | failed |  |  |  |  |  | "
            "runner_error: rcssserver exited with code 1 |\n"
            "| 18 | 2 | Gliders2013 | 1 | 1041111232 | right |  | 2 | queued |  |  |  |  |  | "
            "runner_error: player 7 died |\n");
}

// The job ids of a CSV answer.
std::vector<std::string> JobIds(const std::string& csv) {
  std::vector<std::string> ids;
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    ids.push_back(line.substr(0, line.find(',')));
  }
  return ids;
}

TEST_F(QueryCommandsTest, MatchesFilters) {
  using Ids = std::vector<std::string>;
  auto ids = [](std::vector<std::string> filter) {
    std::vector<std::string> args = {"matches", "--db", Running(), "--format", "csv"};
    args.insert(args.end(), filter.begin(), filter.end());
    const Result r = Query(args);
    EXPECT_EQ(r.code, 0) << r.err;
    return JobIds(r.out);
  };
  EXPECT_EQ(ids({"--opponent", "MT2018"}), (Ids{"3", "4", "9", "10", "15", "16"}));
  EXPECT_EQ(ids({"--opponent", "1"}), ids({"--opponent", "MT2018"}));
  EXPECT_EQ(ids({"--status", "queued"}), (Ids{"15", "18"}));
  EXPECT_EQ(ids({"--status", "failed"}), (Ids{"17"}));
  EXPECT_EQ(ids({"--worker", "w3, rack 2"}), (Ids{"16"}));
  EXPECT_EQ(ids({"--worker", "w2"}), Ids{});  // it leased games, but no result of it counts
  EXPECT_EQ(ids({"--test", "1", "--opponent", "Gliders2013", "--status", "done", "--worker", "w1"}),
            (Ids{"11", "12"}));
  EXPECT_EQ(ids({"--test", "0"}).size(), 6u);
}

TEST_F(QueryCommandsTest, MatchesOfARunWithoutGamesIsJustTheHeader) {
  const Result r = Query({"matches", "--db", Finished(), "--format", "csv"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "job,test,opponent,game,seed,side,worker,attempts,status,goals_for,goals_against,"
            "goal_diff,duration_s,finished_at,failure,failure_detail\n");
  EXPECT_EQ(Query({"matches", "--db", Finished(), "--format", "json"}).out, "[]\n");
}

TEST_F(QueryCommandsTest, BadArgumentsNameTheOption) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::string db = Running();
  const std::vector<Case> cases = {
      {{"matches", "--db", db, "--format", "dot"},
       "error: --format: expected one of table, csv, json, markdown, got 'dot'\n"},
      {{"matches", "--db", db, "--status", "running"},
       "error: --status: expected queued, done or failed, got 'running'\n"},
      {{"matches", "--db", db, "--test", "9"},
       "error: --test: no games of test 9 are stored (the run has games of tests 0 to 2)\n"},
      {{"matches", "--db", Finished(), "--test", "0"},
       "error: --test: no games of test 0 are stored (the run has no games stored)\n"},
      {{"matches", "--db", db, "--test", "-1"},
       "error: --test: expected a test index >= 0, got -1\n"},
      {{"matches", "--db", db, "--opponent", "X"},
       "error: --opponent: no opponent named 'X' (the run has HELIOS2018, MT2018, "
       "Gliders2013)\n"},
      {{"matches", "--db", db, "--opponent", "3"},
       "error: --opponent: no opponent with index 3 (the run has HELIOS2018, MT2018, "
       "Gliders2013, indices 0 to 2)\n"},
      {{"matches", "--db", db, "--worker", "w9"},
       "error: --worker: no worker named 'w9' took a game (workers: 'w1', 'w2', "
       "'w3, rack 2')\n"},
      {{"status", "--db", db, "--format", "csv"},
       "error: --format: expected one of table, json, got 'csv'\n"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args[0] + " " + c.args[3]);
    const Result r = Query(c.args);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, c.message);
    EXPECT_EQ(r.out, "");
  }
  // CLI11 reports what it parses itself, with exit code 2 too.
  const Result not_a_number = Query({"matches", "--db", db, "--test", "x"});
  EXPECT_EQ(not_a_number.code, 2);
  EXPECT_NE(not_a_number.err.find("--test"), std::string::npos) << not_a_number.err;
  const Result no_out = Query({"export", "--db", db});
  EXPECT_EQ(no_out.code, 2);
  EXPECT_NE(no_out.err.find("--out is required"), std::string::npos) << no_out.err;
}

TEST_F(QueryCommandsTest, AMissingDatabaseIsAFailureNotAUsageError) {
  const fs::path missing = scratch_ / "missing.db";
  for (const char* command : {"matches", "status"}) {
    const Result r = Query({command, "--db", missing});
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err, "error: " + missing.string() +
                         ": no such file (a query needs the database of an existing run)\n");
  }
  EXPECT_EQ(Query({"export", "--db", missing, "--out", scratch_ / "out"}).code, 1);
  EXPECT_EQ(Listing(scratch_), std::vector<std::string>{});
}

TEST_F(QueryCommandsTest, ModelFitsTheStoredGamesOrSaysWhyItCannot) {
  const Result csv = Query({"model", "--db", Running(), "--format", "csv"});
  ASSERT_EQ(csv.code, 0) << csv.err;
  EXPECT_EQ(csv.out.substr(0, csv.out.find('\n')), "element,rank,effect,std_error");
  EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), 1 + 3 * 3) << "3 elements x 3 ranks";
  const Result json = Query({"model", "--db", Running(), "--format", "json"});
  ASSERT_EQ(json.code, 0) << json.err;
  const nlohmann::json fitted = nlohmann::json::parse(json.out);
  EXPECT_EQ(fitted["tests"].get<int>(), 2) << "the tests stored so far";
  EXPECT_EQ(fitted["effects"].size(), 9u);
  EXPECT_TRUE(Query({"model", "--db", Running()}).out.starts_with("Fitness model of run "));

  const Result none = Query({"model", "--db", Finished()});
  EXPECT_EQ(none.code, 1);
  EXPECT_NE(none.err.find("keeps no games"), std::string::npos) << none.err;
  const fs::path empty = scratch_ / "empty.db";
  RunStore::Open(empty, RunStore::Mode::kReadWrite);
  const Result not_a_run = Query({"model", "--db", empty});
  EXPECT_EQ(not_a_run.code, 1);
  EXPECT_EQ(not_a_run.err, "error: the database holds no run (no config is stored)\n");
  const Result bad = Query({"model", "--db", Running(), "--format", "markdown"});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--format"), std::string::npos) << bad.err;
  const Result missing = Query({"model", "--db", scratch_ / "missing.db"});
  EXPECT_EQ(missing.code, 1);
}

TEST_F(QueryCommandsTest, StatusTable) {
  const Result r = Query({"status", "--db", Running()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(
      r.out,
      "run       fixture: running\n"
      "phase     1 (hill climbing)\n"
      "tests     2 stored (2 in phase 1, 0 in phase 2)\n"
      "test      2 [2 3 4]: 3 of 6 games done, 1 failed\n"
      "games     15 of 18 done, 1 failed, 2 queued\n"
      "failures  abandoned 1, lost 3, runner_error 3, timeout 1 (failed attempts)\n"
      "games/s   0.017 (1 min), 0.007 (5 min), 0.003 (15 min)\n"
      "eta       phase 1 ends in at most 1h 05m (at most 5 tests, 26 games at 0.007 games/s)\n"
      "broker    2 workers, 2 of 8 slots busy (6 free); results 15, duplicates 1, malformed 0, "
      "lost leases 3, failures 5\n"
      "slots     87.4% busy since the master started (874 of 1000 slot-seconds)\n"
      "best      test 1 [2 4 3]: -0.50000 ± 0.40000 over 6 games\n"
      "updated   2s ago (2019-07-02T08:29:58.000Z)\n"
      "workers   2 active in the last 5 min\n"
      "  worker      leases  games  games_total  z  last_lease\n"
      "  w1               1      1           14  -  2019-07-02T08:29:50.000Z\n"
      "  w3, rack 2       1      1            1  -  2019-07-02T08:28:00.000Z\n");
}

TEST_F(QueryCommandsTest, WorkersTable) {
  const Result r = Query({"workers", "--db", Running()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "worker      host  slots  leases  games  failures  first_leased_at       "
            "last_leased_at        last_seen             quarantined\n"
            "w1                    4      15     14         0  2019-07-02T08:00:02Z  "
            "2019-07-02T08:29:50Z  2019-07-02T08:29:50Z\n"
            "w2                    4       7      0         7  2019-07-02T08:05:00Z  "
            "2019-07-02T08:22:30Z  2019-07-02T08:23:00Z\n"
            "w3, rack 2            2       3      1         1  2019-07-02T08:18:00Z  "
            "2019-07-02T08:28:00Z  2019-07-02T08:28:00Z\n");
}

// Identities and quarantine come from the workers table: w2 is quarantined, w1 was released
// after a quarantine, and w4 said hello but never took a lease.
TEST_F(QueryCommandsTest, WorkersShowIdentitiesAndQuarantine) {
  const fs::path db = scratch_ / "identities.db";
  fs::copy_file(Running(), db);
  {
    FixtureWriter w(db);
    w.SetTime("08:29:58.500");
    w.Hello("w1", true, "node1");
    w.Hello("w2", false, "node2");
    w.Hello("w4", true, "node4");
    w.Quarantine("w1", "timeout x3");
    w.Quarantine("w2", "runner_error x7: \"crashed\"");
    w.SetTime("08:29:59.000");
    ASSERT_TRUE(w.store().ReleaseWorker("w1"));
  }
  const Result csv = Query({"workers", "--db", db, "--format", "csv"});
  EXPECT_EQ(csv.code, 0) << csv.err;
  EXPECT_EQ(
      csv.out,
      "worker,authenticated,host,slots,leases,games,failures,first_leased_at,last_leased_at,"
      "last_seen,quarantined_at,quarantine_reason\n"
      "w1,1,node1,4,15,14,0,2019-07-02T08:00:02.000Z,2019-07-02T08:29:50.000Z,"
      "2019-07-02T08:29:58.500Z,,\n"
      "w2,0,node2,4,7,0,7,2019-07-02T08:05:00.000Z,2019-07-02T08:22:30.000Z,"
      "2019-07-02T08:29:58.500Z,2019-07-02T08:29:58.500Z,\"runner_error x7: \"\"crashed\"\"\"\n"
      "\"w3, rack 2\",,,2,3,1,1,2019-07-02T08:18:00.000Z,2019-07-02T08:28:00.000Z,"
      "2019-07-02T08:28:00.000Z,,\n"
      "w4,1,node4,,0,0,0,,,2019-07-02T08:29:58.500Z,,\n");
  const Result table = Query({"workers", "--db", db});
  EXPECT_EQ(table.code, 0) << table.err;
  EXPECT_EQ(table.out,
            "worker      host   slots  leases  games  failures  first_leased_at       "
            "last_leased_at        last_seen             quarantined\n"
            "w1          node1      4      15     14         0  2019-07-02T08:00:02Z  "
            "2019-07-02T08:29:50Z  2019-07-02T08:29:58Z\n"
            "w2          node2      4       7      0         7  2019-07-02T08:05:00Z  "
            "2019-07-02T08:22:30Z  2019-07-02T08:29:58Z  2019-07-02T08:29:58Z\n"
            "w3, rack 2             2       3      1         1  2019-07-02T08:18:00Z  "
            "2019-07-02T08:28:00Z  2019-07-02T08:28:00Z\n"
            "w4          node4              0      0         0                        "
            "                      2019-07-02T08:29:58Z\n");
}

TEST_F(QueryCommandsTest, WorkersCsvAndJson) {
  const Result csv = Query({"workers", "--db", Running(), "--format", "csv"});
  EXPECT_EQ(csv.code, 0) << csv.err;
  EXPECT_EQ(
      csv.out,
      "worker,authenticated,host,slots,leases,games,failures,first_leased_at,last_leased_at,"
      "last_seen,quarantined_at,quarantine_reason\n"
      "w1,,,4,15,14,0,2019-07-02T08:00:02.000Z,2019-07-02T08:29:50.000Z,"
      "2019-07-02T08:29:50.000Z,,\n"
      "w2,,,4,7,0,7,2019-07-02T08:05:00.000Z,2019-07-02T08:22:30.000Z,2019-07-02T08:23:00.000Z,,\n"
      "\"w3, rack 2\",,,2,3,1,1,2019-07-02T08:18:00.000Z,2019-07-02T08:28:00.000Z,"
      "2019-07-02T08:28:00.000Z,,\n");
  const Result json = Query({"workers", "--db", Running(), "--format", "json"});
  EXPECT_EQ(json.code, 0) << json.err;
  EXPECT_EQ(json.out,
            "[\n"
            "  "
            "{\"worker\":\"w1\",\"authenticated\":null,\"host\":null,\"slots\":4,\"leases\":15,"
            "\"games\":14,\"failures\":0,"
            "\"first_leased_at\":\"2019-07-02T08:00:02.000Z\",\"last_leased_at\":"
            "\"2019-07-02T08:29:50.000Z\",\"last_seen\":\"2019-07-02T08:29:50.000Z\","
            "\"quarantined_at\":null,\"quarantine_reason\":null},\n"
            "  "
            "{\"worker\":\"w2\",\"authenticated\":null,\"host\":null,\"slots\":4,\"leases\":7,"
            "\"games\":0,\"failures\":7,"
            "\"first_leased_at\":\"2019-07-02T08:05:00.000Z\",\"last_leased_at\":"
            "\"2019-07-02T08:22:30.000Z\",\"last_seen\":\"2019-07-02T08:23:00.000Z\","
            "\"quarantined_at\":null,\"quarantine_reason\":null},\n"
            "  {\"worker\":\"w3, rack "
            "2\",\"authenticated\":null,\"host\":null,\"slots\":2,\"leases\":3,\"games\":1,"
            "\"failures\":1,"
            "\"first_leased_at\":\"2019-07-02T08:18:00.000Z\",\"last_leased_at\":"
            "\"2019-07-02T08:28:00.000Z\",\"last_seen\":\"2019-07-02T08:28:00.000Z\","
            "\"quarantined_at\":null,\"quarantine_reason\":null}\n"
            "]\n");
  EXPECT_EQ(Query({"workers", "--db", Running(), "--format", "markdown"}).code, 2);
  // A run without games has no workers.
  const Result none = Query({"workers", "--db", Finished(), "--format", "json"});
  EXPECT_EQ(none.out, "[]\n");
}

TEST_F(QueryCommandsTest, StatusJson) {
  const Result r = Query({"status", "--db", Running(), "--format", "json"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "{\n"
            "  \"now\": \"2019-07-02T08:30:00.000Z\",\n"
            "  \"run\": \"fixture\",\n"
            "  \"kind\": \"search\",\n"
            "  \"state\": \"running\",\n"
            "  \"created_at\": \"2019-07-02T08:00:00.000Z\",\n"
            "  \"updated_at\": \"2019-07-02T08:29:58.000Z\",\n"
            "  \"seconds_since_update\": 2.0,\n"
            "  \"phase\": 1,\n"
            "  \"tests\": {\n"
            "    \"stored\": 2,\n"
            "    \"phase1\": 2,\n"
            "    \"phase2\": 0\n"
            "  },\n"
            "  \"current_test\": {\n"
            "    \"test\": 2,\n"
            "    \"phase\": 1,\n"
            "    \"assignment\": [\n"
            "      2,\n"
            "      3,\n"
            "      4\n"
            "    ],\n"
            "    \"games_done\": 3,\n"
            "    \"games_asked\": 6,\n"
            "    \"games_failed\": 1,\n"
            "    \"stored\": false\n"
            "  },\n"
            "  \"games\": {\n"
            "    \"asked\": 18,\n"
            "    \"done\": 15,\n"
            "    \"failed\": 1,\n"
            "    \"queued\": 2,\n"
            "    \"budget\": null\n"
            "  },\n"
            "  \"failures\": {\n"
            "    \"abandoned\": 1,\n"
            "    \"lost\": 3,\n"
            "    \"runner_error\": 3,\n"
            "    \"timeout\": 1\n"
            "  },\n"
            "  \"workers\": [\n"
            "    {\n"
            "      \"worker\": \"w1\",\n"
            "      \"leases\": 1,\n"
            "      \"games\": 1,\n"
            "      \"games_total\": 14,\n"
            "      \"last_leased_at\": \"2019-07-02T08:29:50.000Z\"\n"
            "    },\n"
            "    {\n"
            "      \"worker\": \"w3, rack 2\",\n"
            "      \"leases\": 1,\n"
            "      \"games\": 1,\n"
            "      \"games_total\": 1,\n"
            "      \"last_leased_at\": \"2019-07-02T08:28:00.000Z\"\n"
            "    }\n"
            "  ],\n"
            "  \"quarantined\": [],\n"
            "  \"outliers\": [\n"
            "    {\n"
            "      \"worker\": \"w1\",\n"
            "      \"games\": 0,\n"
            "      \"seeds\": 0,\n"
            "      \"mean_residual\": 0.0,\n"
            "      \"z\": null,\n"
            "      \"flagged\": false\n"
            "    },\n"
            "    {\n"
            "      \"worker\": \"w3, rack 2\",\n"
            "      \"games\": 0,\n"
            "      \"seeds\": 0,\n"
            "      \"mean_residual\": 0.0,\n"
            "      \"z\": null,\n"
            "      \"flagged\": false\n"
            "    }\n"
            "  ],\n"
            "  \"games_per_s\": {\n"
            "    \"1m\": 0.016666666666666666,\n"
            "    \"5m\": 0.006666666666666667,\n"
            "    \"15m\": 0.0033333333333333335\n"
            "  },\n"
            "  \"games_in_window\": {\n"
            "    \"1m\": 1,\n"
            "    \"5m\": 2,\n"
            "    \"15m\": 3\n"
            "  },\n"
            "  \"window_s\": {\n"
            "    \"1m\": 60.0,\n"
            "    \"5m\": 300.0,\n"
            "    \"15m\": 900.0\n"
            "  },\n"
            "  \"eta\": {\n"
            "    \"phase\": 1,\n"
            "    \"at_most\": true,\n"
            "    \"tests\": 5,\n"
            "    \"games\": 26,\n"
            "    \"seconds\": 3900.0\n"
            "  },\n"
            "  \"budget\": null,\n"
            "  \"broker\": {\n"
            "    \"busy\": 2,\n"
            "    \"busy_slot_seconds\": 873.5,\n"
            "    \"duplicates\": 1,\n"
            "    \"failures\": 5,\n"
            "    \"lost_leases\": 3,\n"
            "    \"malformed\": 0,\n"
            "    \"results\": 15,\n"
            "    \"slot_seconds\": 1000.0,\n"
            "    \"slots\": 8,\n"
            "    \"workers\": 2,\n"
            "    \"free\": 6,\n"
            "    \"slot_utilisation\": 0.8735\n"
            "  },\n"
            "  \"best\": {\n"
            "    \"test\": 1,\n"
            "    \"phase\": 1,\n"
            "    \"assignment\": [\n"
            "      2,\n"
            "      4,\n"
            "      3\n"
            "    ],\n"
            "    \"games\": 6,\n"
            "    \"goal_diff\": -0.5,\n"
            "    \"std_error\": 0.4,\n"
            "    \"points\": 1.2\n"
            "  },\n"
            "  \"weights\": null\n"
            "}\n");
}

TEST_F(QueryCommandsTest, StatusOfAFinishedRunTable) {
  const Result r = Query({"status", "--db", Finished()});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "run       fixture: finished\n"
            "phase     2 (annealing)\n"
            "tests     4 stored (2 in phase 1, 2 in phase 2)\n"
            "games     none stored\n"
            "failures  none\n"
            "best      test 3 [2 3 4]: +0.30000 ± 0.25000 over 6 games\n"
            "updated   25m 00s ago (2019-07-02T08:05:00.000Z)\n"
            "workers   0 active in the last 5 min\n");
}

TEST_F(QueryCommandsTest, StatusOfAFinishedRunJson) {
  const Result r = Query({"status", "--db", Finished(), "--format", "json"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out,
            "{\n"
            "  \"now\": \"2019-07-02T08:30:00.000Z\",\n"
            "  \"run\": \"fixture\",\n"
            "  \"kind\": \"search\",\n"
            "  \"state\": \"finished\",\n"
            "  \"created_at\": \"2019-07-02T08:00:00.000Z\",\n"
            "  \"updated_at\": \"2019-07-02T08:05:00.000Z\",\n"
            "  \"seconds_since_update\": 1500.0,\n"
            "  \"phase\": 2,\n"
            "  \"tests\": {\n"
            "    \"stored\": 4,\n"
            "    \"phase1\": 2,\n"
            "    \"phase2\": 2\n"
            "  },\n"
            "  \"current_test\": null,\n"
            "  \"games\": {\n"
            "    \"asked\": 0,\n"
            "    \"done\": 0,\n"
            "    \"failed\": 0,\n"
            "    \"queued\": 0,\n"
            "    \"budget\": null\n"
            "  },\n"
            "  \"failures\": {},\n"
            "  \"workers\": [],\n"
            "  \"quarantined\": [],\n"
            "  \"outliers\": [],\n"
            "  \"games_per_s\": {\n"
            "    \"1m\": 0.0,\n"
            "    \"5m\": 0.0,\n"
            "    \"15m\": 0.0\n"
            "  },\n"
            "  \"games_in_window\": {\n"
            "    \"1m\": 0,\n"
            "    \"5m\": 0,\n"
            "    \"15m\": 0\n"
            "  },\n"
            "  \"window_s\": {\n"
            "    \"1m\": 60.0,\n"
            "    \"5m\": 300.0,\n"
            "    \"15m\": 900.0\n"
            "  },\n"
            "  \"eta\": null,\n"
            "  \"budget\": null,\n"
            "  \"broker\": null,\n"
            "  \"best\": {\n"
            "    \"test\": 3,\n"
            "    \"phase\": 2,\n"
            "    \"assignment\": [\n"
            "      2,\n"
            "      3,\n"
            "      4\n"
            "    ],\n"
            "    \"games\": 6,\n"
            "    \"goal_diff\": 0.30000000000000004,\n"
            "    \"std_error\": 0.25,\n"
            "    \"points\": 1.75\n"
            "  },\n"
            "  \"weights\": null\n"
            "}\n");
}

TEST_F(QueryCommandsTest, ExportWritesEveryTableExactly) {
  const fs::path out = scratch_ / "export";
  const Result r = Query({"export", "--db", Running(), "--out", out});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, "exported " + Running().string() + " to " + out.string() +
                       ": meta.csv (7 rows), tests.csv (2 rows), constraints.csv (1 row), "
                       "jobs.csv (18 rows), attempts.csv (25 rows), events.csv (2 rows), "
                       "workers.csv (0 rows), config.json\n");
  EXPECT_EQ(Listing(out), (std::vector<std::string>{"attempts.csv", "config.json",
                                                    "constraints.csv", "events.csv", "jobs.csv",
                                                    "meta.csv", "tests.csv", "workers.csv"}));
  EXPECT_EQ(ReadBytes(out / "tests.csv"),
            "test,phase,assignment,games,goal_diff,std_error,points,temperature,acceptance,mark,"
            "note,recorded_at,stopped\n"
            "0,1,4 2 3,6,-1.5,0.5,0.8,,,*,initial design point,2019-07-02T08:01:00.000Z,\n"
            "1,1,2 4 3,6,-0.5,0.4,1.2,,,*,insert 4 at rank 2,2019-07-02T08:14:00.000Z,\n");
  EXPECT_EQ(ReadBytes(out / "constraints.csv"),
            "id,before,after,test_better,test_worse,difference,threshold,added\n"
            "1,2,4,1,0,1,0.5,1\n");
  EXPECT_EQ(
      ReadBytes(out / "jobs.csv"),
      "job,test,opponent,game,seed,side,assignment,state,worker,attempt,goals_for,goals_against,"
      "duration_s,finished_at,retried_after\n"
      "1,0,0,0,620203426,left,4 2 3,done,w1,1,0,3,600.5,2019-07-02T08:00:30.000Z,\n"
      "2,0,0,1,1071080149,right,4 2 3,done,w1,1,1,2,600,2019-07-02T08:00:30.000Z,\n"
      "3,0,1,0,1779706153,left,4 2 3,done,w1,1,2,2,598.25,2019-07-02T08:00:30.000Z,\n"
      "4,0,1,1,306379289,right,4 2 3,done,w1,1,1,0,601,2019-07-02T08:00:30.000Z,\n"
      "5,0,2,0,1248457124,left,4 2 3,done,w1,1,3,1,600.125,2019-07-02T08:00:30.000Z,\n"
      "6,0,2,1,1041111232,right,4 2 3,done,w1,1,2,0,599,2019-07-02T08:00:30.000Z,\n"
      "7,1,0,0,620203426,left,2 4 3,done,w1,1,1,1,600,2019-07-02T08:10:00.000Z,\n"
      "8,1,0,1,1071080149,right,2 4 3,done,w1,1,1,1,600,2019-07-02T08:10:00.000Z,\n"
      "9,1,1,0,1779706153,left,2 4 3,done,w1,1,1,1,600,2019-07-02T08:10:00.000Z,\n"
      "10,1,1,1,306379289,right,2 4 3,done,w1,2,2,1,599.5,2019-07-02T08:13:00.000Z,\n"
      "11,1,2,0,1248457124,left,2 4 3,done,w1,2,2,1,599.5,2019-07-02T08:13:00.000Z,\n"
      "12,1,2,1,1041111232,right,2 4 3,done,w1,2,2,1,599.5,2019-07-02T08:13:00.000Z,\n"
      "13,2,0,0,620203426,left,2 3 4,done,w1,1,0,0,600,2019-07-02T08:20:00.000Z,\n"
      "14,2,0,1,1071080149,right,2 3 4,done,w1,1,1,3,601.5,2019-07-02T08:29:30.000Z,\n"
      "15,2,1,0,1779706153,left,2 3 4,queued,,,,,,,\n"
      "16,2,1,1,306379289,right,2 3 4,done,\"w3, rack 2\",1,4,1,600.75,2019-07-02T08:26:00.000Z,\n"
      "17,2,2,0,1248457124,left,2 3 4,failed,,,,,,,\n"
      "18,2,2,1,1041111232,right,2 3 4,queued,,,,,,,\n");
  EXPECT_EQ(
      ReadBytes(out / "attempts.csv"),
      "job,attempt,worker,leased_at,ended_at,result,detail,lease,counts\n"
      "1,1,w1,2019-07-02T08:00:02.000Z,2019-07-02T08:00:30.000Z,ok,,lease-1,0\n"
      "2,1,w1,2019-07-02T08:00:02.000Z,2019-07-02T08:00:30.000Z,ok,,lease-2,0\n"
      "3,1,w1,2019-07-02T08:00:02.000Z,2019-07-02T08:00:30.000Z,ok,,lease-3,0\n"
      "4,1,w1,2019-07-02T08:00:02.000Z,2019-07-02T08:00:30.000Z,ok,,lease-4,0\n"
      "5,1,w1,2019-07-02T08:00:02.000Z,2019-07-02T08:00:30.000Z,ok,,lease-5,0\n"
      "6,1,w1,2019-07-02T08:00:02.000Z,2019-07-02T08:00:30.000Z,ok,,lease-6,0\n"
      "7,1,w1,2019-07-02T08:05:00.000Z,2019-07-02T08:10:00.000Z,ok,,lease-7,0\n"
      "8,1,w1,2019-07-02T08:05:00.000Z,2019-07-02T08:10:00.000Z,ok,,lease-8,0\n"
      "9,1,w1,2019-07-02T08:05:00.000Z,2019-07-02T08:10:00.000Z,ok,,lease-9,0\n"
      "10,1,w2,2019-07-02T08:05:00.000Z,2019-07-02T08:10:00.000Z,lost,lost: worker w2 went "
      "silent,lease-10,1\n"
      "10,2,w1,2019-07-02T08:10:05.000Z,2019-07-02T08:13:00.000Z,ok,,lease-10,0\n"
      "11,1,w2,2019-07-02T08:05:00.000Z,2019-07-02T08:10:00.000Z,lost,lost: worker w2 went "
      "silent,lease-11,1\n"
      "11,2,w1,2019-07-02T08:10:05.000Z,2019-07-02T08:13:00.000Z,ok,,lease-11,0\n"
      "12,1,w2,2019-07-02T08:05:00.000Z,2019-07-02T08:10:00.000Z,lost,lost: worker w2 went "
      "silent,lease-12,1\n"
      "12,2,w1,2019-07-02T08:10:05.000Z,2019-07-02T08:13:00.000Z,ok,,lease-12,0\n"
      "13,1,w1,2019-07-02T08:18:00.000Z,2019-07-02T08:20:00.000Z,ok,,lease-13,0\n"
      "14,1,w1,2019-07-02T08:18:00.000Z,2019-07-02T08:29:30.000Z,ok,,lease-14,0\n"
      "15,1,\"w3, rack 2\",2019-07-02T08:18:00.000Z,2019-07-02T08:24:00.000Z,abandoned,abandoned: "
      "worker stopping,lease-15,0\n"
      "15,2,w1,2019-07-02T08:29:50.000Z,,,,lease-15,\n"
      "16,1,\"w3, rack 2\",2019-07-02T08:18:00.000Z,2019-07-02T08:26:00.000Z,ok,,lease-16,0\n"
      "17,1,w2,2019-07-02T08:18:00.000Z,2019-07-02T08:20:00.000Z,runner_error,runner_error: "
      "rcssserver exited with code 1,lease-17,1\n"
      "17,2,w2,2019-07-02T08:21:00.000Z,2019-07-02T08:22:00.000Z,timeout,\"timeout: no \"\"Waiting "
      "after end of match\"\" within 900 s, killed\",lease-17,1\n"
      "17,3,w2,2019-07-02T08:22:30.000Z,2019-07-02T08:23:00.000Z,runner_error,runner_error: "
      "rcssserver exited with code 1,lease-17,1\n"
      "18,1,w2,2019-07-02T08:18:00.000Z,2019-07-02T08:23:00.000Z,runner_error,player 7 "
      "died,lease-18,1\n"
      "18,2,\"w3, rack 2\",2019-07-02T08:28:00.000Z,,,,lease-18,\n");
  EXPECT_EQ(
      ReadBytes(out / "events.csv"),
      "id,at,level,message\n"
      "1,2019-07-02T08:10:00.000Z,warn,worker w2 went silent\n"
      "2,2019-07-02T08:23:00.000Z,error,\"job 17 (test 2, opponent 2, game 0) failed 3 times\"\n");

  // meta.csv holds the config's JSON text in one quoted field; config.json the same config.
  const RunStore store = RunStore::Open(Running(), RunStore::Mode::kReadOnly);
  const std::string config = store.StoredConfig()->dump();
  std::string quoted;
  for (char c : config) {
    quoted += c == '"' ? "\"\"" : std::string(1, c);
  }
  EXPECT_EQ(
      ReadBytes(out / "meta.csv"),
      "key,value\n"
      "config,\"" +
          quoted +
          "\"\n"
          "config_hash," +
          Fnv1a64Hex(config) +
          "\n"
          "created_at,2019-07-02T08:00:00.000Z\n"
          "info.broker,\"{\"\"busy\"\":2,\"\"busy_slot_seconds\"\":873.5,\"\"duplicates\"\":1,"
          "\"\"failures\"\":5,\"\"lost_leases\"\":3,\"\"malformed\"\":0,\"\"results\"\":15,"
          "\"\"slot_seconds\"\":1000.0,\"\"slots\"\":8,\"\"workers\"\":2}\"\n"
          "info.progress,\"{\"\"design\"\":\"\"2 3 4\"\",\"\"games_asked\"\":6,"
          "\"\"games_done\"\":3,\"\"phase\"\":1,\"\"test\"\":2}\"\n"
          "state,running\n"
          "updated_at,2019-07-02T08:29:58.000Z\n");
  EXPECT_EQ(ReadBytes(out / "config.json"), store.StoredConfig()->dump(2) + "\n");
  EXPECT_EQ(nlohmann::json::parse(ReadBytes(out / "config.json")), *store.StoredConfig());
}

TEST_F(QueryCommandsTest, ExportRefusesToOverwriteUnlessForced) {
  const fs::path out = scratch_ / "export";
  fs::create_directories(out);
  std::ofstream(out / "jobs.csv") << "mine\n";
  std::ofstream(out / "notes.txt") << "also mine\n";
  const Result refused = Query({"export", "--db", Running(), "--out", out});
  EXPECT_EQ(refused.code, 2);
  EXPECT_EQ(refused.err, "error: --out: " + out.string() +
                             " has jobs.csv already; nothing was written (--force replaces "
                             "them)\n");
  EXPECT_EQ(Listing(out), (std::vector<std::string>{"jobs.csv", "notes.txt"}));
  EXPECT_EQ(ReadBytes(out / "jobs.csv"), "mine\n");

  const Result forced = Query({"export", "--db", Running(), "--out", out, "--force"});
  EXPECT_EQ(forced.code, 0) << forced.err;
  EXPECT_EQ(Listing(out), (std::vector<std::string>{
                              "attempts.csv", "config.json", "constraints.csv", "events.csv",
                              "jobs.csv", "meta.csv", "notes.txt", "tests.csv", "workers.csv"}));
  EXPECT_EQ(ReadBytes(out / "jobs.csv").substr(0, 4), "job,");
  EXPECT_EQ(ReadBytes(out / "notes.txt"), "also mine\n");
}

TEST_F(QueryCommandsTest, ExportRefusesADirectoryInTheWayEvenWhenForced) {
  const fs::path out = scratch_ / "export";
  fs::create_directories(out / "tests.csv");
  const Result r = Query({"export", "--db", Running(), "--out", out, "--force"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: --out: " + (out / "tests.csv").string() +
                       ": exists and is not a regular file\n");
  EXPECT_EQ(Listing(out), std::vector<std::string>{"tests.csv"});
}

TEST_F(QueryCommandsTest, AFailedExportLeavesNothingBehind) {
  // A database whose events table is gone: the export fails on its fifth table, after
  // writing four files under temporary names.
  const fs::path db = scratch_ / "broken.db";
  fs::copy_file(Running(), db);
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, "DROP TABLE events", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(raw);
  const fs::path out = scratch_ / "export";
  const Result r = Query({"export", "--db", db, "--out", out});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("events"), std::string::npos) << r.err;
  EXPECT_EQ(Listing(out), std::vector<std::string>{});
}

TEST_F(QueryCommandsTest, QueriesCreateNoFilesAndChangeNothing) {
  // The fixture's writer has closed: each database is one self-contained file.
  const std::vector<std::string> listing = Listing(*dir_);
  ASSERT_EQ(listing, (std::vector<std::string>{"finished.db", "finished.db.lock", "running.db",
                                               "running.db.lock"}));
  const std::string running = ReadBytes(Running()), finished = ReadBytes(Finished());
  for (const fs::path& db : {Running(), Finished()}) {
    for (const char* format : {"table", "csv", "json", "markdown"}) {
      EXPECT_EQ(Query({"matches", "--db", db, "--format", format}).code, 0);
    }
    for (const char* format : {"table", "json"}) {
      EXPECT_EQ(Query({"status", "--db", db, "--format", format}).code, 0);
    }
    EXPECT_EQ(Query({"export", "--db", db, "--out", scratch_ / db.stem(), "--force"}).code, 0);
  }
  EXPECT_EQ(Listing(*dir_), listing);
  EXPECT_EQ(ReadBytes(Running()), running);
  EXPECT_EQ(ReadBytes(Finished()), finished);
}

// The number of data rows of a CSV export file.
size_t Rows(const fs::path& csv) {
  const std::string text = ReadBytes(csv);
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n')) - 1;
}

TEST_F(QueryCommandsTest, QueriesRunWhileTheMasterWrites) {
  const fs::path db = scratch_ / "live.db";
  FixtureWriter writer(db);
  testing::WriteRunningFixture(writer);  // the writer stays open, in WAL mode

  const Result before = Query({"matches", "--db", db, "--status", "queued", "--format", "csv"});
  EXPECT_EQ(JobIds(before.out), (std::vector<std::string>{"15", "18"}));
  EXPECT_NE(Query({"status", "--db", db}).out.find("15 of 18 done"), std::string::npos);

  // The master goes on: a result, and the next test's jobs.
  writer.SetTime("08:29:59.000");
  writer.Done(15, 2, "w1", 2, 2, 600.0);
  writer.Jobs(3, {3, 2, 4}, 2);
  const Result after = Query({"matches", "--db", db, "--status", "queued", "--format", "csv"});
  EXPECT_EQ(JobIds(after.out),
            (std::vector<std::string>{"18", "19", "20", "21", "22", "23", "24"}));
  const std::string status = Query({"status", "--db", db}).out;
  EXPECT_NE(status.find("16 of 24 done"), std::string::npos) << status;
  EXPECT_NE(status.find("updated   1s ago (2019-07-02T08:29:59.000Z)"), std::string::npos)
      << status;
  const fs::path out = scratch_ / "export";
  EXPECT_EQ(Query({"export", "--db", db, "--out", out}).code, 0);
  EXPECT_EQ(Rows(out / "jobs.csv"), 24u);

  // A reader inside one snapshot does not hold the writer up, and does not see its writes
  // until it starts a new read.
  const RunStore reader = RunStore::Open(db, RunStore::Mode::kReadOnly);
  reader.ReadConsistently([&] {
    const int64_t done = reader.CountJobsByState().done;
    writer.SetTime("08:30:01.000");
    writer.Done(18, 2, "w3, rack 2", 0, 1, 600.0);  // would wait 5 s and throw if blocked
    writer.store().SaveTest(
        {3, 1, DesignPoint({2, 3, 4}), {-0.75, 0.5, 1.0, 6}, {}, {}, "", "insert 4 at rank 3", ""});
    EXPECT_EQ(reader.CountJobsByState().done, done);
    EXPECT_EQ(reader.LoadTests().size(), 2u);
  });
  EXPECT_EQ(reader.LoadTests().size(), 3u);
  EXPECT_EQ(
      JobIds(
          Query({"matches", "--db", db, "--status", "done", "--test", "2", "--format", "csv"}).out),
      (std::vector<std::string>{"13", "14", "15", "16", "18"}));
}

TEST_F(QueryCommandsTest, RatesOfAYoungRunCoverOnlyItsLife) {
  // Created at 08:00:00, ten games by 08:00:20, asked at 08:00:30: every window is 30 s.
  const fs::path db = scratch_ / "young.db";
  {
    FixtureWriter writer(db);
    writer.store().SaveConfig(testing::FixtureConfig().effective);
    writer.SetTime("08:00:05.000");
    const std::vector<int64_t> jobs = writer.Jobs(0, {4, 2, 3}, 4);
    for (size_t i = 0; i < 10; ++i) {
      writer.Lease(jobs[i], 1, "w1");
    }
    writer.SetTime("08:00:20.000");
    for (size_t i = 0; i < 10; ++i) {
      writer.Done(jobs[i], 1, "w1", 1, 0, 15.0);
    }
    writer.store().PutInfo(
        "progress",
        {{"test", 0}, {"phase", 1}, {"design", "4 2 3"}, {"games_done", 10}, {"games_asked", 12}});
  }
  CLI::App app;
  std::function<int()> action;
  std::ostringstream out, err;
  AddQueryCommands(app, action, {&out, &err, [] { return testing::At("08:00:30.000"); }});
  app.parse(std::vector<std::string>{"json", "--format", db.string(), "--db", "status"});
  ASSERT_EQ(action(), 0) << err.str();
  const nlohmann::json status = nlohmann::json::parse(out.str());
  EXPECT_EQ(status["window_s"], nlohmann::json::parse(R"({"1m": 30.0, "5m": 30.0, "15m": 30.0})"));
  EXPECT_EQ(status["games_per_s"]["5m"].get<double>(), 10.0 / 30.0);
  // The 2 games left of test 0 (4 per opponent), then at most 6 tests of 6 games: 38 games
  // at 1/3 games/s.
  EXPECT_EQ(status["eta"]["games"], 38);
  EXPECT_EQ(status["eta"]["seconds"].get<double>(), 114.0);
}

}  // namespace
}  // namespace dca
