// A search with a game budget on real workers, budgeted and model-guided: with speculation on,
// and through a kill -9 of the master and a resume, the games its tests own (the jobs the
// database counts for them) never pass the budget, and the run is the in-process run of the
// same seed and budget. `model` fits the stored games of such a run.
#include <signal.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/integration/run_checks.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::CommandResult;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WaitFor;

constexpr int64_t kBudget = 6000;

// The budgeted search, or with `model` the model-guided one.
std::string WriteBudgetedConfig(const TempDir& dir, bool model) {
  const std::string path = integration::WriteSmallSequentialConfig(dir, 0.002);
  std::ifstream in(path);
  nlohmann::json config = nlohmann::json::parse(in);
  config["search"]["budget"] = {{"games", kBudget}};
  if (model) {
    config["search"]["model"] = {{"enabled", true}};
  }
  testing::WriteFile(path, config.dump(2));
  return path;
}

class Budget : public ::testing::TestWithParam<bool> {};

INSTANTIATE_TEST_SUITE_P(Searches, Budget, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& param) {
                           return param.param ? "ModelGuided" : "Budgeted";
                         });

TEST_P(Budget, WorkersWithSpeculationStayWithinItAndPlayTheInProcessRun) {
  TempDir dir;
  const std::string config = WriteBudgetedConfig(dir, GetParam());
  const std::string reference = integration::ReferenceCsv(dir, config);
  ASSERT_NE(reference.find("confirmation of test"), std::string::npos) << reference;
  EXPECT_EQ(reference.find("model proposal") != std::string::npos, GetParam()) << reference;
  EXPECT_LE(integration::CountOwnGamesDone(dir.File("reference.db")), kBudget);
  // The same seed and budget in process again: the same run.
  const std::string again = dir.File("again.db");
  ASSERT_EQ(
      RunCommand(integration::kMaster + " run --in-process --config " + config + " --db " + again)
          .exit_code,
      0);
  EXPECT_EQ(integration::TestsCsv(again), reference);

  const std::string db = dir.File("workers.db");
  const CommandResult run = RunCommand(integration::kMaster + " run --config " + config + " --db " +
                                       db + " --local-workers 1 --worker-slots 16");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find(" games of " + std::to_string(kBudget) + " ("), std::string::npos)
      << "the progress lines show the budget's use: " << run.err;
  EXPECT_NE(run.err.find("the rest in about"), std::string::npos) << run.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  const int64_t own = integration::CountOwnGamesDone(db);
  EXPECT_LE(own, kBudget);
  EXPECT_GE(own, kBudget * 8 / 10) << "a budget is there to be used";
  const nlohmann::json status = integration::StatusJson(db);
  EXPECT_GT(status["broker"]["speculative"].get<int64_t>(), 0) << status.dump();
  ASSERT_TRUE(status["budget"].is_object()) << status.dump();
  EXPECT_EQ(status["budget"]["games"].get<int64_t>(), kBudget);
  EXPECT_EQ(status["budget"]["used"].get<int64_t>(), own);
  const CommandResult text = RunCommand(integration::kMaster + " status --db " + db);
  EXPECT_NE(text.out.find("budget"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("of " + std::to_string(kBudget) + " games"), std::string::npos)
      << text.out;
  EXPECT_NE(text.out.find("3 (confirmation)"), std::string::npos) << text.out;

  // The model of the stored games, whichever search played them.
  const CommandResult model =
      RunCommand(integration::kMaster + " model --db " + db + " --format json");
  ASSERT_EQ(model.exit_code, 0) << model.err;
  const nlohmann::json fitted = nlohmann::json::parse(model.out);
  EXPECT_TRUE(fitted["identified"].get<bool>()) << model.out;
  EXPECT_EQ(fitted["effects"].size(), 100u) << "10 elements x 10 ranks";
  EXPECT_EQ(fitted["games"].get<int64_t>() * 3, own)
      << "every game the tests own, one per opponent";
  EXPECT_EQ(fitted["best"]["design"].size(), 10u);
  EXPECT_GT(fitted["forecasts"].size(), 0u);
  const CommandResult csv =
      RunCommand(integration::kMaster + " model --db " + db + " --format csv");
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), 101) << csv.out;
  // An --in-process run keeps no games to fit.
  const CommandResult none = RunCommand(integration::kMaster + " model --db " + again);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find("keeps no games"), std::string::npos) << none.err;
}

TEST_P(Budget, AKillMinus9AndAResumeStayWithinIt) {
  TempDir dir;
  const std::string config = WriteBudgetedConfig(dir, GetParam());
  const std::string reference = integration::ReferenceCsv(dir, config);
  const std::string db = dir.File("run.db");
  // The model-guided search races its proposals in its last tenth of the budget but the
  // confirmation's twentieth: killed there too.
  std::vector<std::string> kill_points = {"test   4 phase 1", "test  15 phase 1"};
  if (GetParam()) {
    kill_points.push_back(" games of " + std::to_string(kBudget) + " (8");
    kill_points.push_back(" games of " + std::to_string(kBudget) + " (9");
  }
  const int kills = integration::KillMasterAt(dir, config, db, kill_points, [&] {
    EXPECT_LE(integration::CountOwnGamesDone(db), kBudget);
  });
  EXPECT_GE(kills, GetParam() ? 3 : 1) << "the run was too short to be killed";
  const CommandResult last = RunCommand(integration::kMaster + " run --config " + config +
                                        " --db " + db + " --local-workers 1");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  EXPECT_LE(integration::CountOwnGamesDone(db), kBudget);
}

// The fields of each line of `csv`, which has no quoted fields.
std::vector<std::vector<std::string>> CsvRows(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(csv);
  for (std::string line; std::getline(lines, line);) {
    std::vector<std::string> fields;
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) {
      fields.push_back(cell);
    }
    rows.push_back(std::move(fields));
  }
  return rows;
}

// A model-guided run that finished is given a larger budget: it goes on from its games (its
// tests and their games stay as they were), spends no more than the new budget, says in the
// tests table where the budget grew, and through a kill -9 in the growth ends as the same
// growth in process does. A smaller budget, or a budgeted run's growth, is refused.
TEST(Budget, AModelGuidedRunGivenALargerBudgetGoesOnFromItsGames) {
  TempDir dir;
  const std::string config = WriteBudgetedConfig(dir, true);
  const std::string grown_config = dir.File("grown.json");
  {
    std::ifstream in(config);
    nlohmann::json grown = nlohmann::json::parse(in);
    grown["search"]["budget"]["games"] = kBudget * 3 / 2;
    testing::WriteFile(grown_config, grown.dump(2));
  }
  auto run = [&](const std::string& file, const std::string& db, const std::string& how) {
    return RunCommand(integration::kMaster + " run --config " + file + " --db " + db + " " + how);
  };
  // The reference: in process, to the first budget and then grown.
  const std::string reference_db = dir.File("reference.db");
  ASSERT_EQ(run(config, reference_db, "--in-process").exit_code, 0);
  const std::string first = integration::TestsCsv(reference_db);
  const CommandResult growth = run(grown_config, reference_db, "--in-process");
  ASSERT_EQ(growth.exit_code, 0) << growth.err;
  EXPECT_NE(growth.err.find("the budget grows from 6000 to 9000 games"), std::string::npos)
      << growth.err;
  const std::string reference = integration::TestsCsv(reference_db);
  // The first budget's tests stay, each with its games or more (the answer plays on against
  // the new proposals); new tests follow.
  const std::vector<std::vector<std::string>> before = CsvRows(first), after = CsvRows(reference);
  ASSERT_GT(after.size(), before.size());
  for (size_t i = 1; i < before.size(); ++i) {
    SCOPED_TRACE("test " + before[i][0]);
    for (int column : {0, 1, 2, 9, 10}) {  // test, phase, assignment, mark, note
      EXPECT_EQ(after[i][column], before[i][column]) << column;
    }
    EXPECT_GE(std::stoll(after[i][3]), std::stoll(before[i][3])) << "games";
  }
  const size_t last_line = reference.rfind('\n', reference.size() - 2);
  EXPECT_NE(reference.substr(last_line).find("confirmation of test"), std::string::npos)
      << reference;
  const CommandResult table = RunCommand(integration::kMaster + " tests --db " + reference_db);
  EXPECT_NE(table.out.find("budget: 6000 games from test 0, grown to 9000 from test "),
            std::string::npos)
      << table.out;

  // On workers, killed in the growth: the same tests, every game once, within the new budget.
  const std::string db = dir.File("workers.db");
  ASSERT_EQ(run(config, db, "--local-workers 1").exit_code, 0);
  const int64_t games_before = integration::CountOwnGamesDone(db);
  const std::string log = dir.File("grow.log");
  {
    ChildProcess master({integration::kMaster, "run", "--config", grown_config, "--db", db,
                         "--local-workers", "1", "--worker-slots", "8"},
                        log);
    ASSERT_TRUE(
        WaitFor([&] { return ReadFile(log).find(" games of 9000 (7") != std::string::npos; }, 60s))
        << "the growth ended before it could be killed: " << ReadFile(log);
    master.Signal(SIGKILL);
    master.Wait(10s);
  }
  const CommandResult resumed = run(grown_config, db, "--local-workers 1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  EXPECT_GT(integration::CountOwnGamesDone(db), games_before);
  EXPECT_LE(integration::CountOwnGamesDone(db), kBudget * 3 / 2);

  // Never smaller; and a budgeted run's budget stays what it was.
  const CommandResult shrink = run(config, db, "--in-process");
  EXPECT_NE(shrink.exit_code, 0);
  EXPECT_NE(shrink.err.find("search.budget.games (the run's budget is 9000 games; it may grow, "
                            "never shrink)"),
            std::string::npos)
      << shrink.err;
  const std::string plain_db = dir.File("budgeted.db");
  const std::string plain = WriteBudgetedConfig(dir, false);
  ASSERT_EQ(run(plain, plain_db, "--in-process").exit_code, 0);
  {
    std::ifstream in(plain);
    nlohmann::json more = nlohmann::json::parse(in);
    more["search"]["budget"]["games"] = kBudget * 2;
    testing::WriteFile(plain, more.dump(2));
  }
  const CommandResult refused = run(plain, plain_db, "--in-process");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.err.find("only a model-guided run's budget may change"), std::string::npos)
      << refused.err;
}

}  // namespace
}  // namespace dca
