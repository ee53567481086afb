// Runs of the real dca-master and dca-worker through game programs: the Python example makes the
// built-in surrogate's decisions and tables; a failing program fails only its game; a worker or
// master killed with -9 leaves no program, and the master's run resumes to the same table.
#include <signal.h>
#include <sqlite3.h>

#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/process/process_checks.h"
#include "tests/support/configs.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using process_testing::FakeCommand;
using process_testing::kSource;
using process_testing::kSurrogateGame;
using process_testing::RunningFakes;
using process_testing::StartedPrograms;
using testing::ChildProcess;
using testing::CommandResult;
using testing::RunCommand;
using testing::TempDir;
using testing::WaitFor;

const std::string kMaster = DCA_MASTER_BINARY;
const std::string kWorker = DCA_WORKER_BINARY;

nlohmann::json ReadJson(const std::string& path) {
  return nlohmann::json::parse(testing::ReadFile(path));
}

// The example's config with few games, as kind `kind`: the process kind plays the example's
// Python surrogate on this very file.
std::string WriteExampleConfig(const TempDir& dir, const std::string& name,
                               const std::string& kind) {
  nlohmann::json config = ReadJson(kSource + "/examples/process/config.json");
  const std::string path = dir.File(name);
  config["search"] = testing::SmallSearch();
  config["evaluate"]["games"] = 30;
  config["tournament"]["games"] = 20;
  config["transport"] = {{"heartbeat_ms", 200}};
  config["evaluation"] = {{"kind", kind}};
  if (kind == "process") {
    config["process"] = {{"command", {"python3", kSurrogateGame, path}}, {"timeout_s", 10}};
  } else {
    config.erase("process");
  }
  testing::WriteFile(path, config.dump(2));
  return path;
}

// A config of one opponent and a short phase 1 whose games are the fake's.
std::string WriteFakeConfig(const TempDir& dir, const std::string& mode, double timeout_s = 5) {
  nlohmann::json config = {
      {"run", {{"name", "fake"}, {"seed", 3}}},
      {"design", {{"elements", {2, 3, 4}}, {"initial", {2, 3, 4}}}},
      {"opponents", {{{"name", "Opp"}}}},
      {"evaluation", {{"kind", "process"}}},
      {"process", {{"command", FakeCommand(mode, dir.path())}, {"timeout_s", timeout_s}}},
      {"search",
       {{"phase1", {{"initial_games", 6}, {"games", 6}}}, {"phase2", {{"enabled", false}}}}},
      {"transport", {{"heartbeat_ms", 200}, {"quarantine_after", 0}, {"max_attempts", 5}}}};
  const std::string path = dir.File("config-" + mode + ".json");
  testing::WriteFile(path, config.dump(2));
  return path;
}

std::string TestsCsv(const std::string& db) {
  const CommandResult r = RunCommand(kMaster + " tests --db " + db + " --format csv");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

std::string RunAndList(const std::string& config, const std::string& db, const std::string& where) {
  const CommandResult r = RunCommand(kMaster + " run --config " + config + " --db " + db + " " +
                                     where + " --log-level warn");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return TestsCsv(db);
}

// result -> count of the run's attempts.
std::map<std::string, int> AttemptResults(const std::string& db_path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  std::map<std::string, int> results;
  sqlite3_stmt* statement = nullptr;
  sqlite3_prepare_v2(db, "SELECT COALESCE(result, 'none'), COUNT(*) FROM attempts GROUP BY 1", -1,
                     &statement, nullptr);
  while (sqlite3_step(statement) == SQLITE_ROW) {
    results[reinterpret_cast<const char*>(sqlite3_column_text(statement, 0))] =
        sqlite3_column_int(statement, 1);
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return results;
}

std::string FailureDetail(const std::string& db_path, const std::string& kind) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* statement = nullptr;
  sqlite3_prepare_v2(db, "SELECT detail FROM attempts WHERE result = ?1 LIMIT 1", -1, &statement,
                     nullptr);
  sqlite3_bind_text(statement, 1, kind.c_str(), -1, SQLITE_TRANSIENT);
  std::string detail;
  if (sqlite3_step(statement) == SQLITE_ROW && sqlite3_column_text(statement, 0) != nullptr) {
    detail = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return detail;
}

TEST(ProcessRuns, ThePythonExampleMakesTheSurrogatesDecisionsInProcessAndOnWorkers) {
  TempDir dir;
  const std::string surrogate = WriteExampleConfig(dir, "surrogate.json", "surrogate");
  const std::string process = WriteExampleConfig(dir, "process.json", "process");
  const std::string reference = RunAndList(surrogate, dir.File("surrogate.db"), "--in-process");
  ASSERT_NE(reference.find('\n'), std::string::npos);
  EXPECT_EQ(RunAndList(process, dir.File("in-process.db"), "--in-process"), reference);
  EXPECT_EQ(RunAndList(process, dir.File("workers.db"), "--local-workers 1 --worker-slots 2"),
            reference);
}

TEST(ProcessRuns, EvaluateAndTournamentGiveTheSurrogatesTables) {
  TempDir dir;
  const std::string surrogate = WriteExampleConfig(dir, "surrogate.json", "surrogate");
  const std::string process = WriteExampleConfig(dir, "process.json", "process");
  for (const std::string command : {"evaluate", "tournament"}) {
    SCOPED_TRACE(command);
    std::string tables[2];
    int i = 0;
    for (const std::string& config : {surrogate, process}) {
      const CommandResult r = RunCommand(kMaster + " " + command + " --config " + config +
                                         " --db " + dir.File(command + std::to_string(i) + ".db") +
                                         " --format csv --worker-slots 2 --log-level warn");
      ASSERT_EQ(r.exit_code, 0) << r.err;
      tables[i++] = r.out;
    }
    EXPECT_NE(tables[0].find('\n'), std::string::npos);
    EXPECT_EQ(tables[1], tables[0]);
  }
}

struct FailureCase {
  std::string mode;
  std::string kind;
};

class ProcessRunFailure : public ::testing::TestWithParam<FailureCase> {};

// Game 1 of every test fails once in the mode's way: each such attempt is stored with its class
// and the program's stderr, the game is played again, the run ends as a run without failures,
// and no program is left running.
TEST_P(ProcessRunFailure, FailsOnlyTheGameAndTheRunEndsAsOneWithoutFailures) {
  const FailureCase& c = GetParam();
  TempDir dir;
  TempDir clean;
  const std::string reference =
      RunAndList(WriteFakeConfig(clean, "ok"), clean.File("ok.db"), "--in-process");
  const std::string db = dir.File("run.db");
  // Two workers: the broker gives a failed job to another worker at once (to the same one only
  // after a while).
  // A short timeout for the hang only: a loaded machine may take seconds to start Python.
  const double timeout_s = c.mode == "hang" ? 1.5 : 20;
  const std::string tests =
      RunAndList(WriteFakeConfig(dir, c.mode, timeout_s), db, "--local-workers 2 --worker-slots 1");
  EXPECT_EQ(tests, reference);
  const std::map<std::string, int> results = AttemptResults(db);
  ASSERT_TRUE(results.contains(c.kind)) << "no attempt failed with " << c.kind;
  EXPECT_GE(results.at(c.kind), 2);
  for (const auto& [result, count] : results) {
    EXPECT_TRUE(result == "ok" || result == c.kind) << count << " attempts ended " << result;
  }
  EXPECT_NE(FailureDetail(db, c.kind).find("fake_game: misbehaving (" + c.mode + ")"),
            std::string::npos)
      << FailureDetail(db, c.kind);
  EXPECT_GT(StartedPrograms(dir.path()).size(), 2u) << "a failed program is started again";
  EXPECT_TRUE(WaitFor([&] { return RunningFakes(dir.path()) == 0; }, 5s));
}

INSTANTIATE_TEST_SUITE_P(EachWay, ProcessRunFailure,
                         ::testing::Values(FailureCase{"exit", "program_exited"},
                                           FailureCase{"hang", "program_timeout"},
                                           FailureCase{"not_json", "program_not_json"},
                                           FailureCase{"wrong_id", "program_wrong_id"},
                                           FailureCase{"negative", "program_bad_goals"},
                                           FailureCase{"fraction", "program_bad_goals"},
                                           FailureCase{"error", "program_error"}),
                         [](const ::testing::TestParamInfo<FailureCase>& param) {
                           return param.param.mode;
                         });

TEST(ProcessRuns, AProgramThatFailsEveryGameStopsTheRunWithItsFailure) {
  TempDir dir;
  nlohmann::json config = ReadJson(WriteFakeConfig(dir, "ok"));
  config["process"]["command"] = {"sh", "-c", "echo broken >&2; exit 4"};
  testing::WriteFile(dir.File("broken.json"), config.dump());
  const CommandResult r = RunCommand(kMaster + " run --config " + dir.File("broken.json") +
                                     " --db " + dir.File("run.db") + " --local-workers 1");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_GE(AttemptResults(dir.File("run.db"))["program_exited"], 3);
  EXPECT_NE(FailureDetail(dir.File("run.db"), "program_exited").find("broken"), std::string::npos);
}

TEST(ProcessRuns, KillMinus9OfAWorkerLeavesNoProgram) {
  TempDir dir;
  nlohmann::json config = ReadJson(WriteFakeConfig(dir, "hang", 60));
  config["search"]["phase1"] = {{"initial_games", 4000}, {"games", 4000}};
  testing::WriteFile(dir.File("slow.json"), config.dump());
  const std::string endpoint = "ipc://" + dir.File("link");  // a worker of its own, privately
  ChildProcess master({kMaster, "run", "--config", dir.File("slow.json"), "--db",
                       dir.File("run.db"), "--bind", endpoint},
                      dir.File("master.log"));
  ChildProcess worker({kWorker, "--connect", endpoint, "--slots", "2"}, dir.File("worker.log"));
  // Both slots play: one program hangs in game 1, the other plays on.
  ASSERT_TRUE(WaitFor([&] { return RunningFakes(dir.path()) == 2; }, 20s))
      << worker.Log() << master.Log();
  worker.Signal(SIGKILL);
  EXPECT_EQ(worker.Wait(5s), 128 + SIGKILL);
  EXPECT_TRUE(WaitFor([&] { return RunningFakes(dir.path()) == 0; }, 5s))
      << RunningFakes(dir.path()) << " programs outlived their worker";
  master.Signal(SIGTERM);
  master.Wait(10s);
}

TEST(ProcessRuns, KillMinus9OfTheMasterThenTheSameCommandFinishesTheSameRun) {
  TempDir dir;
  nlohmann::json config = ReadJson(WriteFakeConfig(dir, "ok"));
  config["search"] = {{"phase1", {{"initial_games", 300}, {"games", 300}}},
                      {"phase2", {{"reevaluate_games", 300}, {"games", 300}, {"tests", 3}}}};
  testing::WriteFile(dir.File("run.json"), config.dump());
  TempDir clean;
  config["process"]["command"] = FakeCommand("ok", clean.path());
  testing::WriteFile(clean.File("run.json"), config.dump());
  const std::string reference =
      RunAndList(clean.File("run.json"), clean.File("ok.db"), "--in-process");

  const std::string db = dir.File("run.db");
  const std::vector<std::string> command = {kMaster, "run", "--config",        dir.File("run.json"),
                                            "--db",  db,    "--local-workers", "1"};
  {
    ChildProcess master(command, dir.File("master-1.log"));
    ASSERT_TRUE(WaitFor([&] { return master.Log().find("test   2") != std::string::npos; }, 60s))
        << master.Log();
    master.Signal(SIGKILL);
    master.Wait(5s);
  }
  // Its local worker, and with it the programs, end when the master is gone.
  EXPECT_TRUE(WaitFor([&] { return RunningFakes(dir.path()) == 0; }, 20s));
  ChildProcess resumed(command, dir.File("master-2.log"));
  ASSERT_EQ(resumed.Wait(120s), 0) << resumed.Log();
  EXPECT_NE(resumed.Log().find("resuming"), std::string::npos) << resumed.Log();
  EXPECT_EQ(TestsCsv(db), reference);
  EXPECT_TRUE(WaitFor([&] { return RunningFakes(dir.path()) == 0; }, 5s));
}

struct ConfigCase {
  nlohmann::json process;
  std::string path;
  std::string message;
};

TEST(ProcessRuns, ConfigErrorsExit2NamingTheirPath) {
  TempDir dir;
  const nlohmann::json good = ReadJson(WriteFakeConfig(dir, "ok"));
  const std::vector<ConfigCase> cases = {
      {{{"timeout_s", 5}}, "process.command", "missing"},
      {{{"command", nlohmann::json::array()}}, "process.command", "non-empty array"},
      {{{"command", "python3 game.py"}}, "process.command", "array of strings"},
      {{{"command", {"python3", 7}}}, "process.command[1]", "a string"},
      {{{"command", {""}}}, "process.command[0]", "must name a program"},
      {{{"command", {"game", "{slott}"}}}, "process.command[1]", "slott"},
      {{{"command", {"game"}}, {"timeout_s", 0}}, "process.timeout_s", "must be > 0"},
      {{{"command", {"game"}}, {"timeout_s", -1}}, "process.timeout_s", "must be > 0"},
      {{{"command", {"game"}}, {"timeout_s", "10"}}, "process.timeout_s", "number"},
      {{{"command", {"game"}}, {"timeot_s", 1}}, "process.timeot_s", "unknown key"},
  };
  for (const ConfigCase& c : cases) {
    nlohmann::json config = good;
    config["process"] = c.process;
    const std::string file = dir.File("bad.json");
    testing::WriteFile(file, config.dump());
    const CommandResult r =
        RunCommand(kMaster + " run --in-process --config " + file + " --db " + dir.File("bad.db"));
    EXPECT_EQ(r.exit_code, 2) << c.process.dump();
    EXPECT_NE(r.err.find(c.path + ": "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.File("bad.db"))) << "nothing is written";
  }
  nlohmann::json without = good;
  without.erase("process");
  testing::WriteFile(dir.File("without.json"), without.dump());
  const CommandResult missing =
      RunCommand(kMaster + " run --in-process --config " + dir.File("without.json") + " --db " +
                 dir.File("bad.db"));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("process: missing"), std::string::npos) << missing.err;
  nlohmann::json surrogate = good;
  surrogate["evaluation"]["kind"] = "surrogate";
  surrogate["opponents"][0]["surrogate"] = {{"goals_for", {0, 1}}, {"goals_against", {1, 0}}};
  surrogate["surrogate"] = {{"role_weights", {{"2", 1}, {"3", 1}, {"4", 1}}}};
  testing::WriteFile(dir.File("surrogate.json"), surrogate.dump());
  const CommandResult stray =
      RunCommand(kMaster + " run --in-process --config " + dir.File("surrogate.json") + " --db " +
                 dir.File("bad.db"));
  EXPECT_EQ(stray.exit_code, 2);
  EXPECT_NE(stray.err.find("process: only allowed when evaluation.kind is \"process\""),
            std::string::npos)
      << stray.err;
}

}  // namespace
}  // namespace dca
