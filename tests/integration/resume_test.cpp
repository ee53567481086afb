// Kill -9 of the master at many points of a run: each time the same command finishes the run,
// and it ends exactly as an uninterrupted run with the same seed, with every test holding
// exactly its games and no job stored twice.
#include <signal.h>

#include <fstream>
#include <thread>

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

// Where to kill: after the master logs a line containing this text (the line of a stored
// test, so the kill lands while the next test's games are being played and written).
struct KillPoint {
  std::string after;
  std::string where;
};

TEST(Resume, KillMinus9AtTenPointsThenTheSameCommandFinishesTheSameRun) {
  TempDir dir;
  const std::string config = integration::WriteSmallConfig(dir, 0.0005);
  const std::string reference = integration::ReferenceCsv(dir, config);
  const std::string db = dir.File("run.db");
  const std::vector<KillPoint> points = {
      {"started 1 local workers", "first test, during its batched writes"},
      {"test   1 phase 1", "phase 1, early"},
      {"test   6 phase 1", "phase 1"},
      {"test  12 phase 1", "phase 1"},
      {"test  18 phase 1", "phase 1"},
      {"test  24 phase 1", "phase 1, late"},
      {"phase 2", "phase boundary: the re-evaluation of the phase-1 best"},
      {"T=0.10", "phase 2, first annealing test"},
      {"T=0.07", "phase 2, second annealing test"},
      {"resuming", "right after a resume started"},
  };
  int kills = 0;
  for (const KillPoint& point : points) {
    const std::string log = dir.File("master-" + std::to_string(kills) + ".log");
    ChildProcess master({integration::kMaster, "run", "--config", config, "--db", db,
                         "--local-workers", "1", "--worker-slots", "8"},
                        log);
    const bool reached =
        WaitFor([&] { return ReadFile(log).find(point.after) != std::string::npos; }, 60s);
    if (!reached) {
      // The run ended before this point (it got further on an earlier life): nothing to kill.
      EXPECT_EQ(master.Wait(60s), 0) << ReadFile(log);
      continue;
    }
    master.Signal(SIGKILL);
    master.Wait(60s);  // a loaded machine can take seconds to end it
    ++kills;
    std::printf("killed the master after \"%s\" (%s)\n", point.after.c_str(), point.where.c_str());
    SCOPED_TRACE("killed at: " + point.where);
    integration::ExpectEveryTestHasExactlyItsGames(db);
  }
  EXPECT_GE(kills, 8) << "the run was too short to be killed at most points";
  const CommandResult last = RunCommand(integration::kMaster + " run --config " + config +
                                        " --db " + db + " --local-workers 1");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  integration::ExpectNoGameLeftRunning(db);
  integration::ExpectLeasesOfKilledMastersEnded(db);
  const CommandResult constraints =
      RunCommand(integration::kMaster + " constraints --db " + db + " --format csv");
  const CommandResult reference_constraints = RunCommand(
      integration::kMaster + " constraints --db " + dir.File("reference.db") + " --format csv");
  EXPECT_EQ(constraints.out, reference_constraints.out);
}

// A staged test is stored at each stage, so a kill lands in the middle of one: the resumed run
// plays only its missing games, reaches the same verdicts from the stored ones, and ends as an
// uninterrupted run. No finished game is ever lost.
TEST(Resume, KillMinus9InTheMiddleOfStagedTestsThenTheSameCommandFinishesTheSameRun) {
  TempDir dir;
  const std::string config = integration::WriteSmallSequentialConfig(dir, 0.002);
  const std::string reference = integration::ReferenceCsv(dir, config);
  ASSERT_NE(reference.find("(sprt)"), std::string::npos) << reference;
  const std::string db = dir.File("run.db");
  const auto done_games = [&] {
    const CommandResult r =
        RunCommand(integration::kMaster + " status --db " + db + " --format json");
    return r.exit_code == 0 ? nlohmann::json::parse(r.out)["games"]["done"].get<int64_t>() : 0;
  };
  int kills = 0;
  int64_t done_before = 0;
  for (const char* after : {"test   2 phase 1", "test   9 phase 1", "test  17 phase 1",
                            "test  25 phase 1", "phase 2", "T=0.07"}) {
    const std::string log = dir.File("master-" + std::to_string(kills) + ".log");
    ChildProcess master({integration::kMaster, "run", "--config", config, "--db", db,
                         "--local-workers", "1", "--worker-slots", "8"},
                        log);
    if (!WaitFor([&] { return ReadFile(log).find(after) != std::string::npos; }, 60s)) {
      EXPECT_EQ(master.Wait(60s), 0) << ReadFile(log);
      continue;
    }
    std::this_thread::sleep_for(100ms);  // into the stage that follows
    master.Signal(SIGKILL);
    master.Wait(60s);  // a loaded machine can take seconds to end it
    ++kills;
    const int64_t done = done_games();
    EXPECT_GE(done, done_before) << "killed after \"" << after << "\": finished games were lost";
    done_before = done;
  }
  EXPECT_GE(kills, 4) << "the run was too short to be killed at most points";
  const CommandResult last = RunCommand(integration::kMaster + " run --config " + config +
                                        " --db " + db + " --local-workers 1");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
  integration::ExpectNoGameLeftRunning(db);
  integration::ExpectLeasesOfKilledMastersEnded(db);
}

}  // namespace
}  // namespace dca
