// One master per run database: two masters started on one database, in every order, leave
// exactly one running, the other refused at once naming it, and the run ends with the table of
// an in-process run and no lease left open. A master killed with kill -9 lets the lock go, and
// the next one ends the leases it left before it leases anything.
#include <signal.h>

#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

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

std::vector<std::string> RunArgs(const std::string& config, const std::string& db) {
  return {integration::kMaster, "run", "--config",       config, "--db", db,
          "--local-workers",    "1",   "--worker-slots", "8"};
}

// The one that lost: exit 1 at once, naming the holder and what to do.
void ExpectRefusedNaming(ChildProcess& loser, const ChildProcess& holder) {
  EXPECT_EQ(loser.Wait(20s), 1) << loser.Log();
  const std::string log = loser.Log();
  EXPECT_NE(log.find("is in use by another master"), std::string::npos) << log;
  EXPECT_NE(log.find("pid " + std::to_string(holder.pid())), std::string::npos) << log;
  EXPECT_NE(log.find("since 20"), std::string::npos) << log;
  EXPECT_EQ(log.find("started 1 local workers"), std::string::npos) << "it started workers";
}

TEST(OneMaster, TwoMastersStartedTogetherLeaveOneRunningAndTheInProcessTable) {
  TempDir dir;
  const std::string config = integration::WriteSmallConfig(dir, 0.002);
  const std::string reference = integration::ReferenceCsv(dir, config);
  for (int order = 0; order < 2; ++order) {
    SCOPED_TRACE(order == 0 ? "first, then second" : "second, then first");
    const std::string run = std::to_string(order);
    const std::string db = dir.File("together-" + run + ".db");
    std::unique_ptr<ChildProcess> a, b;
    auto start = [&](std::unique_ptr<ChildProcess>& master, const char* name) {
      master = std::make_unique<ChildProcess>(RunArgs(config, db), dir.File(name + run + ".log"));
    };
    if (order == 0) {
      start(a, "a");
      start(b, "b");
    } else {
      start(b, "b");
      start(a, "a");
    }
    // Whichever won, the other is refused within seconds; the winner finishes the run.
    ASSERT_TRUE(WaitFor([&] { return !a->Running() || !b->Running(); }, 30s));
    ChildProcess& loser = a->Running() ? *b : *a;
    ChildProcess& winner = a->Running() ? *a : *b;
    ExpectRefusedNaming(loser, winner);
    EXPECT_EQ(winner.Wait(120s), 0) << winner.Log();
    EXPECT_EQ(integration::TestsCsv(db), reference);
    integration::ExpectEveryTestHasExactlyItsGames(db);
    integration::ExpectNoGameLeftRunning(db);
  }
}

TEST(OneMaster, ASecondMasterOnALiveRunIsRefusedAndWaitsWhenAskedTo) {
  TempDir dir;
  const std::string config = integration::WriteSmallConfig(dir, 0.002);
  const std::string reference = integration::ReferenceCsv(dir, config);
  const std::string db = dir.File("run.db");
  ChildProcess first(RunArgs(config, db), dir.File("first.log"));
  ASSERT_TRUE(
      WaitFor([&] { return first.Log().find("test   3 phase 1") != std::string::npos; }, 60s))
      << first.Log();
  {
    ChildProcess second(RunArgs(config, db), dir.File("second.log"));
    ExpectRefusedNaming(second, first);
    // A batch evaluation or a tournament is a master too.
    ChildProcess evaluate({integration::kMaster, "evaluate", "--config", config, "--db", db},
                          dir.File("evaluate.log"));
    ExpectRefusedNaming(evaluate, first);
  }
  // A query reads meanwhile.
  const CommandResult status =
      RunCommand(integration::kMaster + " status --db " + db + " --format json");
  EXPECT_EQ(status.exit_code, 0) << status.err;
  // With --lock-wait-s it waits for the first to finish and then finds the run finished.
  std::vector<std::string> waiting = RunArgs(config, db);
  waiting.insert(waiting.end(), {"--lock-wait-s", "120"});
  ChildProcess patient(waiting, dir.File("patient.log"));
  ASSERT_TRUE(
      WaitFor([&] { return patient.Log().find("waiting up to 120 s") != std::string::npos; }, 20s))
      << patient.Log();
  EXPECT_EQ(first.Wait(120s), 0) << first.Log();
  EXPECT_EQ(patient.Wait(60s), 0) << patient.Log();
  EXPECT_NE(patient.Log().find("run already finished"), std::string::npos) << patient.Log();
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectNoGameLeftRunning(db);
}

TEST(OneMaster, AMasterKilledWithKillMinus9LetsTheLockGoAndItsLeasesAreEndedFirst) {
  TempDir dir;
  const std::string config = integration::WriteSmallConfig(dir, 0.01);
  const std::string reference = integration::ReferenceCsv(dir, config);
  const std::string db = dir.File("run.db");
  {
    ChildProcess first(RunArgs(config, db), dir.File("first.log"));
    ASSERT_TRUE(
        WaitFor([&] { return first.Log().find("test   2 phase 1") != std::string::npos; }, 60s))
        << first.Log();
    // The kill lands while leases are out: on a loaded machine the log line can come before
    // the next test's first leases are in the store.
    ASSERT_TRUE(WaitFor(
        [&] {
          return integration::QueryInt(db, "SELECT COUNT(*) FROM attempts WHERE ended_at IS NULL") >
                 0;
        },
        30s))
        << first.Log();
    first.Signal(SIGKILL);
    first.Wait(60s);
  }
  const int64_t left_open =
      integration::QueryInt(db, "SELECT COUNT(*) FROM attempts WHERE ended_at IS NULL");
  EXPECT_GT(left_open, 0) << "the kill should land while games are out";
  ChildProcess next(RunArgs(config, db), dir.File("next.log"));
  EXPECT_EQ(next.Wait(120s), 0) << next.Log();
  EXPECT_NE(
      next.Log().find("ended " + std::to_string(left_open) + " leases the last master left open"),
      std::string::npos)
      << next.Log();
  EXPECT_EQ(
      integration::QueryInt(db,
                            "SELECT COUNT(*) FROM attempts WHERE detail = 'the master stopped' AND "
                            "result = 'lost' AND counts = 0"),
      left_open);
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectNoGameLeftRunning(db);
}

// A file system whose flock(2) does not work (here: a preloaded flock that says ENOLCK, as NFS
// without a lock daemon does): the master refuses to start, saying why, and writes nothing.
TEST(OneMaster, WithoutWorkingLocksTheMasterRefusesToStart) {
  TempDir dir;
  const std::string config = integration::WriteSmallConfig(dir, 0.0);
  const std::string db = dir.File("run.db");
  const CommandResult r =
      RunCommand("LD_PRELOAD=" + std::string(DCA_NO_FLOCK_LIBRARY) + " " + integration::kMaster +
                 " run --in-process --config " + config + " --db " + db);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("this file system cannot lock files"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(db)) << "it wrote the database";
}

}  // namespace
}  // namespace dca
