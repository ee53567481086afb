// dca-master as a user runs it: the paper replay, the demo, config errors and queries.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "master/store/run_store.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using testing::CommandResult;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WriteFile;

const std::string kMaster = DCA_MASTER_BINARY;
const std::string kWorker = DCA_WORKER_BINARY;
const std::string kSource = DCA_SOURCE_DIR;

CommandResult Master(const std::string& args) {
  return RunCommand(kMaster + " " + args);
}

std::vector<std::vector<std::string>> ParseCsv(const std::string& text) {
  // Enough for dca's CSV: fields with commas or quotes are quoted, quotes doubled.
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::vector<std::string> row;
    std::string field;
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quoted) {
        if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          ++i;
        } else if (c == '"') {
          quoted = false;
        } else {
          field += c;
        }
      } else if (c == '"') {
        quoted = true;
      } else if (c == ',') {
        row.push_back(field);
        field.clear();
      } else {
        field += c;
      }
    }
    row.push_back(field);
    rows.push_back(row);
  }
  return rows;
}

TEST(Cli, PaperReplayAsksForThePapersTestsAndInducesItsConstraints) {
  TempDir dir;
  const std::string db = dir.File("paper.db");
  const CommandResult run =
      Master("run --config " + kSource + "/configs/paper-replay.json --db " + db);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("best 2 3 5 4 8 10 11 9 6 7"), std::string::npos) << run.out;

  std::ifstream in(kSource + "/configs/paper_tables.json");
  const nlohmann::json paper = nlohmann::json::parse(in);

  const CommandResult tests = Master("tests --db " + db + " --format csv");
  ASSERT_EQ(tests.exit_code, 0) << tests.err;
  const auto rows = ParseCsv(tests.out);
  ASSERT_EQ(rows.size(), 1 + paper["phase1"]["tests"].size());
  const std::vector<std::string>& header = rows[0];
  const std::vector<std::string> required = {"test",        "phase",      "assignment",
                                             "games",       "goal_diff",  "std_error",
                                             "temperature", "acceptance", "mark"};
  for (const std::string& column : required) {
    EXPECT_NE(std::find(header.begin(), header.end(), column), header.end()) << column;
  }
  auto column = [&](const std::string& name) {
    return std::find(header.begin(), header.end(), name) - header.begin();
  };
  for (size_t i = 0; i < paper["phase1"]["tests"].size(); ++i) {
    const nlohmann::json& expected = paper["phase1"]["tests"][i];
    std::string assignment;
    for (const auto& e : expected["assignment"]) {
      assignment += (assignment.empty() ? "" : " ") + std::to_string(e.get<int>());
    }
    EXPECT_EQ(rows[i + 1][column("test")], std::to_string(expected["test"].get<int>()));
    EXPECT_EQ(rows[i + 1][column("assignment")], assignment);
    EXPECT_EQ(std::stod(rows[i + 1][column("goal_diff")]), expected["goal_diff"].get<double>());
  }

  const CommandResult constraints = Master("constraints --db " + db + " --format csv");
  ASSERT_EQ(constraints.exit_code, 0) << constraints.err;
  const auto crows = ParseCsv(constraints.out);
  ASSERT_EQ(crows.size(), 13u) << constraints.out;
  EXPECT_EQ(crows[0][0], "before");
  EXPECT_EQ(crows[0][1], "after");
  EXPECT_EQ(crows[0][2], "test_a");
  EXPECT_EQ(crows[0][3], "test_b");
  for (size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(crows[i + 1][0],
              std::to_string(paper["phase1"]["induced_constraints"][i][0].get<int>()));
    EXPECT_EQ(crows[i + 1][1],
              std::to_string(paper["phase1"]["induced_constraints"][i][1].get<int>()));
  }

  const CommandResult dot = Master("constraints --db " + db + " --format dot");
  ASSERT_EQ(dot.exit_code, 0);
  EXPECT_NE(dot.out.find("digraph"), std::string::npos);
  // 5 -> 4 -> 10 would make 5 -> 10 redundant; rho(2) < rho(3) stays.
  EXPECT_NE(dot.out.find("2 -> 3"), std::string::npos) << dot.out;
}

TEST(Cli, ASecondRunOfAFinishedRunChangesNothing) {
  TempDir dir;
  const std::string db = dir.File("paper.db");
  const std::string config = kSource + "/configs/paper-replay.json";
  ASSERT_EQ(Master("run --config " + config + " --db " + db).exit_code, 0);
  const std::string before = Master("tests --db " + db + " --format csv").out;
  const CommandResult again = Master("run --config " + config + " --db " + db);
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("already finished"), std::string::npos) << again.out;
  EXPECT_EQ(Master("tests --db " + db + " --format csv").out, before);
}

// A finished run is never played again, so its stored results stand even where playing them
// again would give others (real games are not reproducible; here a stored result is altered
// to stand for that).
TEST(Cli, AFinishedSequentialRunIsNotPlayedAgain) {
  TempDir dir;
  std::ifstream in(kSource + "/configs/demo.json");
  nlohmann::json config = nlohmann::json::parse(in);
  config["search"] = {{"phase1", {{"initial_games", 60}, {"games", 60}}},
                      {"phase2", {{"reevaluate_games", 60}, {"games", 60}, {"tests", 2}}},
                      {"sequential", {{"enabled", true}, {"first_stage", 20}, {"stage", 20}}}};
  const std::string config_file = dir.File("config.json");
  WriteFile(config_file, config.dump(2));
  const std::string db = dir.File("run.db");
  ASSERT_EQ(Master("run --in-process --config " + config_file + " --db " + db).exit_code, 0);
  {
    RunStore store = RunStore::Open(db, RunStore::Mode::kReadWrite);
    TestRecord last = store.LoadTests().back();
    ASSERT_FALSE(last.stopped.empty());
    last.fitness.goal_diff += 1.0;  // what another play of its games might have given
    store.SaveTest(last);
  }
  const std::string before = Master("tests --db " + db + " --format csv").out;
  const CommandResult again = Master("run --in-process --config " + config_file + " --db " + db);
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("run already finished"), std::string::npos) << again.out;
  EXPECT_EQ(Master("tests --db " + db + " --format csv").out, before);
}

// A resumed run must be the same run: what it computes may not change, how it is carried out
// (transport, store, logging) may.
TEST(Cli, AChangedConfigIsRefusedUnlessOnlyOperationalKeysDiffer) {
  TempDir dir;
  const std::string db = dir.File("run.db");
  nlohmann::json config = nlohmann::json::parse(ReadFile(kSource + "/configs/paper-replay.json"));
  config["evaluation"]["table"] = kSource + "/configs/paper_tables.json";
  WriteFile(dir.File("a.json"), config.dump());
  ASSERT_EQ(Master("run --config " + dir.File("a.json") + " --db " + db).exit_code, 0);
  const std::string tests = Master("tests --db " + db + " --format csv").out;
  const std::string constraints = Master("constraints --db " + db + " --format csv").out;

  nlohmann::json changed = config;
  changed["search"]["phase1"]["threshold_se"] = 2.0;
  changed["run"]["seed"] = 99;
  changed["transport"]["heartbeat_ms"] = 250;  // operational, but the others are not
  WriteFile(dir.File("b.json"), changed.dump());
  const CommandResult refused = Master("run --config " + dir.File("b.json") + " --db " + db);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("search.phase1.threshold_se"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("run.seed"), std::string::npos) << refused.err;
  EXPECT_EQ(refused.err.find("transport.heartbeat_ms"), std::string::npos) << refused.err;
  EXPECT_EQ(Master("tests --db " + db + " --format csv").out, tests);
  EXPECT_EQ(Master("constraints --db " + db + " --format csv").out, constraints);

  nlohmann::json operational = config;
  operational["transport"]["heartbeat_ms"] = 250;
  operational["store"]["synchronous"] = "full";
  operational["logging"]["level"] = "info";
  WriteFile(dir.File("c.json"), operational.dump());
  const CommandResult allowed = Master("run --config " + dir.File("c.json") + " --db " + db);
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_NE(allowed.err.find("resuming with changed operational settings"), std::string::npos)
      << allowed.err;
  EXPECT_NE(allowed.err.find("store.synchronous"), std::string::npos) << allowed.err;
  EXPECT_EQ(Master("tests --db " + db + " --format csv").out, tests);
}

TEST(Cli, ConfigErrorsExitWithCode2AndWriteNothing) {
  TempDir dir;
  const std::string config = dir.File("bad.json");
  const std::string db = dir.File("run.db");
  WriteFile(config, R"({"run": {"name": "x"}, "design": {"initial": [2,3,4,5,6,7,8,9,10,11]},
    "opponents": [{"name": "A", "surrogate": {"goals_for": [0, 1], "goals_against": [5, 1]}}],
    "evaluation": {"kind": "surrogate"},
    "search": {"phase2": {"t_step": -0.01}}})");
  const CommandResult run = Master("run --config " + config + " --db " + db);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("search.phase2.t_step"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(db));
  // A budget of the wrong type, and one out of range.
  for (const char* games : {"\"lots\"", "0"}) {
    WriteFile(config,
              std::string(R"({"run": {"name": "x"}, "design": {"initial": [2,3,4,5,6,7,8,9,10,11]},
    "opponents": [{"name": "A", "surrogate": {"goals_for": [0, 1], "goals_against": [5, 1]}}],
    "evaluation": {"kind": "surrogate"},
    "search": {"sequential": {"enabled": true}, "budget": {"games": )") +
                  games + "}}}");
    const CommandResult budget = Master("run --config " + config + " --db " + db);
    EXPECT_EQ(budget.exit_code, 2) << games;
    EXPECT_NE(budget.err.find("search.budget.games"), std::string::npos) << budget.err;
    EXPECT_FALSE(std::filesystem::exists(db));
  }
}

// Both binaries read their command line alike (common/command_line.h): --help prints and exits
// 0, an unknown or missing option is named on stderr with exit code 2, and nothing runs.
TEST(Cli, BothBinariesNameABadOptionAndExitWithCode2) {
  TempDir dir;
  const std::string db = dir.File("run.db");
  // Each binary with its required options, so that only the unknown one is wrong.
  for (const std::string& binary :
       {kMaster + " run --config " + kSource + "/configs/demo.json --db " + db,
        kWorker + " --connect tcp://127.0.0.1:1"}) {
    SCOPED_TRACE(binary);
    const CommandResult help = RunCommand(binary + " --help");
    EXPECT_EQ(help.exit_code, 0) << help.err;
    EXPECT_NE(help.out.find("--help"), std::string::npos) << help.out;
    const CommandResult unknown = RunCommand(binary + " --no-such-option");
    EXPECT_EQ(unknown.exit_code, 2);
    EXPECT_NE(unknown.err.find("not expected: --no-such-option"), std::string::npos) << unknown.err;
    EXPECT_EQ(unknown.out, "");
  }
  const CommandResult no_config = Master("run --db " + db);
  EXPECT_EQ(no_config.exit_code, 2);
  EXPECT_NE(no_config.err.find("--config is required"), std::string::npos) << no_config.err;
  const CommandResult no_master = RunCommand(kWorker + " --slots 1");
  EXPECT_EQ(no_master.exit_code, 2);
  EXPECT_NE(no_master.err.find("--connect is required"), std::string::npos) << no_master.err;
  EXPECT_FALSE(std::filesystem::exists(db)) << "nothing ran";
}

TEST(Cli, UnknownFormatIsAUsageError) {
  TempDir dir;
  const std::string db = dir.File("paper.db");
  ASSERT_EQ(Master("run --config " + kSource + "/configs/paper-replay.json --db " + db).exit_code,
            0);
  const CommandResult bad = Master("tests --db " + db + " --format xml");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--format"), std::string::npos) << bad.err;
  EXPECT_EQ(Master("tests --db " + dir.File("missing.db")).exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir.File("missing.db")));
}

TEST(Cli, TruthOfADesignPointAndTheOptimum) {
  const std::string config = kSource + "/configs/demo.json";
  const CommandResult truth =
      Master("truth --config " + config + " --design \"5 4 2 3 7 6 8 10 11 9\"");
  ASSERT_EQ(truth.exit_code, 0) << truth.err;
  EXPECT_NE(truth.out.find("true fitness"), std::string::npos);
  const CommandResult optimum = Master("truth --config " + config + " --optimum");
  ASSERT_EQ(optimum.exit_code, 0) << optimum.err;
  EXPECT_NE(optimum.out.find("design point"), std::string::npos);
  const CommandResult bad = Master("truth --config " + config + " --design \"5 4 2\"");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--design"), std::string::npos);
}

TEST(Cli, DemoRunsEndToEnd) {
  TempDir dir;
  const std::string db = dir.File("demo.db");
  const CommandResult run = Master("run --config " + kSource + "/configs/demo.json --db " + db);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const CommandResult tests = Master("tests --db " + db + " --format markdown");
  ASSERT_EQ(tests.exit_code, 0);
  EXPECT_NE(tests.out.find("| Test"), std::string::npos) << tests.out;
  const auto rows = ParseCsv(Master("tests --db " + db + " --format csv").out);
  EXPECT_GT(rows.size(), 30u);
  EXPECT_NE(run.err.find("finished: best"), std::string::npos);
}

}  // namespace
}  // namespace dca
