// A search with a game budget on real workers, budgeted and model-guided: with speculation on,
// and through a kill -9 of the master and a resume, the games its tests own (the jobs the
// database counts for them) never pass the budget, and the run is the in-process run of the
// same seed and budget. `model` fits the stored games of such a run.
#include <signal.h>

#include <algorithm>
#include <fstream>
#include <string>
#include <thread>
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

nlohmann::json StatusJson(const std::string& db) {
  const CommandResult status =
      RunCommand(integration::kMaster + " status --db " + db + " --format json");
  EXPECT_EQ(status.exit_code, 0) << status.err;
  return nlohmann::json::parse(status.out);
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
  const nlohmann::json status = StatusJson(db);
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
  int kills = 0;
  // The model-guided search races its proposals in its last tenth of the budget but the
  // confirmation's twentieth: killed there too.
  std::vector<std::string> kill_points = {"test   4 phase 1", "test  15 phase 1"};
  if (GetParam()) {
    kill_points.push_back(" games of " + std::to_string(kBudget) + " (8");
    kill_points.push_back(" games of " + std::to_string(kBudget) + " (9");
  }
  for (const std::string& after : kill_points) {
    const std::string log = dir.File("master-" + std::to_string(kills) + ".log");
    ChildProcess master({integration::kMaster, "run", "--config", config, "--db", db,
                         "--local-workers", "1", "--worker-slots", "8"},
                        log);
    if (!WaitFor([&] { return ReadFile(log).find(after) != std::string::npos; }, 60s)) {
      EXPECT_EQ(master.Wait(60s), 0) << ReadFile(log);
      continue;
    }
    std::this_thread::sleep_for(100ms);
    master.Signal(SIGKILL);
    master.Wait(10s);
    ++kills;
    EXPECT_LE(integration::CountOwnGamesDone(db), kBudget);
  }
  EXPECT_GE(kills, GetParam() ? 3 : 1) << "the run was too short to be killed";
  const CommandResult last = RunCommand(integration::kMaster + " run --config " + config +
                                        " --db " + db + " --local-workers 1");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  EXPECT_LE(integration::CountOwnGamesDone(db), kBudget);
}

}  // namespace
}  // namespace dca
