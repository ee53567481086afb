// The distributed run as users run it: dca-master and dca-worker processes on loopback, with
// workers killed, stopped, duplicated, started early, and a master killed and restarted. In
// every case the run must end exactly as the in-process run of the same config: the outcome
// of a game depends only on its job, and no game is lost or counted twice.
#include <signal.h>

#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "common/config.h"
#include "common/surrogate.h"
#include "common/transport/curve.h"
#include "common/wire/messages.h"
#include "tests/integration/run_checks.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::CommandResult;
using testing::FreeTcpPort;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WaitFor;
using testing::WriteFile;

using integration::ExpectEveryTestHasExactlyItsGames;
using integration::kMaster;
using integration::kSource;
using integration::kWorker;
using integration::ReferenceCsv;
using integration::TestsCsv;

std::string WriteConfig(const TempDir& dir, double game_seconds) {
  return integration::WriteSmallConfig(dir, game_seconds);
}

std::vector<std::string> MasterArgs(const std::string& config, const std::string& db,
                                    const std::vector<std::string>& extra) {
  std::vector<std::string> args = {kMaster, "run", "--config", config, "--db", db};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

std::vector<std::string> WorkerArgs(int port, const std::string& name, int slots,
                                    const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {
      kWorker,   "--connect",          "tcp://127.0.0.1:" + std::to_string(port), "--name", name,
      "--slots", std::to_string(slots)};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

bool LogHas(const std::string& file, const std::string& text) {
  return ReadFile(file).find(text) != std::string::npos;
}

TEST(Distributed, ThreeLocalWorkersGiveTheInProcessResult) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const std::string db = dir.File("run.db");
  const CommandResult run =
      RunCommand(kMaster + " run --config " + config + " --db " + db + " --local-workers 3");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("started 3 local workers"), std::string::npos) << run.err;
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  ExpectEveryTestHasExactlyItsGames(db);
}

TEST(Distributed, AWorkerKilledMidTestLosesNoGame) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.01);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
                      master_log);
  ChildProcess victim(WorkerArgs(port, "victim", 2), dir.File("victim.log"));
  ChildProcess survivor(WorkerArgs(port, "survivor", 2), dir.File("survivor.log"));
  ASSERT_TRUE(WaitFor([&] { return LogHas(master_log, "test   5"); }, 60s)) << ReadFile(master_log);
  victim.Signal(SIGKILL);
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "silent for more than")) << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  ExpectEveryTestHasExactlyItsGames(db);
}

TEST(Distributed, AStoppedWorkerLosesItsLeasesAndItsLateResultsAreDropped) {
  TempDir dir;
  // Long games on many slots: when the worker is stopped, some of its games are surely running.
  const std::string config = WriteConfig(dir, 0.05);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
                      master_log);
  ChildProcess sleeper(WorkerArgs(port, "sleeper", 8), dir.File("sleeper.log"));
  ChildProcess steady(WorkerArgs(port, "steady", 2), dir.File("steady.log"));
  ASSERT_TRUE(WaitFor([&] { return LogHas(master_log, "test   3"); }, 60s));
  sleeper.Signal(SIGSTOP);
  ASSERT_TRUE(WaitFor([&] { return LogHas(master_log, "silent for more than"); }, 30s));
  sleeper.Signal(SIGCONT);
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  // The stopped worker's games were re-leased; whichever copy of each ended second is dropped.
  EXPECT_TRUE(LogHas(master_log, "dropped a late result")) << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  ExpectEveryTestHasExactlyItsGames(db);
}

TEST(Distributed, TwoWorkersWithOneNameKeepTheirOwnLeases) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.002);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
                      master_log);
  ChildProcess a(WorkerArgs(port, "twin", 2), dir.File("a.log"));
  ChildProcess b(WorkerArgs(port, "twin", 2), dir.File("b.log"));
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_FALSE(LogHas(master_log, "never leased")) << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  ExpectEveryTestHasExactlyItsGames(db);
}

TEST(Distributed, AWorkerStartedBeforeTheMasterJoins) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  ChildProcess early(WorkerArgs(port, "early", 2), dir.File("early.log"));
  std::this_thread::sleep_for(1500ms);
  const std::string master_log = dir.File("master.log");
  ChildProcess master(MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
                      master_log);
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "worker early")) << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
}

TEST(Distributed, AMasterKilledAndRestartedGetsTheGamesFinishedMeanwhile) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.01);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(port);
  ChildProcess worker_a(WorkerArgs(port, "a", 2), dir.File("a.log"));
  ChildProcess worker_b(WorkerArgs(port, "b", 2), dir.File("b.log"));
  const std::string first_log = dir.File("master1.log");
  {
    ChildProcess first(MasterArgs(config, db, {"--bind", endpoint}), first_log);
    ASSERT_TRUE(WaitFor([&] { return LogHas(first_log, "test  10"); }, 60s));
    first.Signal(SIGKILL);
    first.Wait(10s);
  }
  const std::string second_log = dir.File("master2.log");
  ChildProcess second(MasterArgs(config, db, {"--bind", endpoint}), second_log);
  ASSERT_EQ(second.Wait(120s), 0) << ReadFile(second_log);
  EXPECT_TRUE(LogHas(second_log, "resuming")) << ReadFile(second_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  ExpectEveryTestHasExactlyItsGames(db);
}

TEST(Distributed, MalformedMessagesAreDroppedAndTheRunGoesOn) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.002);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
                      master_log);
  zmq::context_t context;
  zmq::socket_t raw(context, zmq::socket_type::dealer);
  raw.set(zmq::sockopt::linger, 0);
  raw.connect("tcp://127.0.0.1:" + std::to_string(port));
  for (const std::string& junk :
       {std::string("not json"), std::string(R"({"type": "launch"})"),
        std::string(R"({"type": "result", "job": 1, "attempt": 1, "outcome": {"goals_for": 9,
         "goals_against": 0, "duration_s": 0}})"),
        std::string(R"({"type": "hello", "protocol": 99, "worker": "future", "host": "h",
         "pid": 1, "runners": ["surrogate"]})")}) {
    raw.send(zmq::buffer(junk), zmq::send_flags::none);
  }
  zmq::message_t reply;
  raw.set(zmq::sockopt::rcvtimeo, 5000);
  ASSERT_TRUE(raw.recv(reply));
  EXPECT_NE(reply.to_string().find("this master speaks protocol 1"), std::string::npos)
      << reply.to_string();
  ChildProcess worker(WorkerArgs(port, "honest", 2), dir.File("worker.log"));
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "dropped a message")) << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
}

TEST(Distributed, CurveAdmitsListedWorkersOnly) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const std::string db = dir.File("run.db");
  const std::string keys = dir.File("keys"), other = dir.File("other");
  ASSERT_EQ(RunCommand(kMaster + " keygen --out " + keys).exit_code, 0);
  ASSERT_EQ(RunCommand(kMaster + " keygen --out " + other).exit_code, 0);
  // The stranger has a key pair of its own but the master's public key.
  std::filesystem::copy_file(keys + "/master.public", other + "/master.public",
                             std::filesystem::copy_options::overwrite_existing);
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(
      MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port), "--keys", keys}),
      master_log);
  ChildProcess stranger(WorkerArgs(port, "stranger", 2, {"--keys", other}),
                        dir.File("stranger.log"));
  ChildProcess keyless(WorkerArgs(port, "keyless", 2), dir.File("keyless.log"));
  std::this_thread::sleep_for(2s);
  EXPECT_FALSE(LogHas(master_log, "worker stranger")) << ReadFile(master_log);
  EXPECT_FALSE(LogHas(master_log, "worker keyless")) << ReadFile(master_log);
  ChildProcess listed(WorkerArgs(port, "listed", 2, {"--keys", keys}), dir.File("listed.log"));
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "worker listed")) << ReadFile(master_log);
  EXPECT_FALSE(LogHas(master_log, "worker stranger"));
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
}

TEST(Distributed, BindingBeyondLoopbackWithoutKeysIsRefused) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const CommandResult r =
      RunCommand(kMaster + " run --config " + config + " --db " + dir.File("run.db") +
                 " --bind tcp://0.0.0.0:" + std::to_string(FreeTcpPort()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--insecure"), std::string::npos) << r.err;
}

TEST(Distributed, SigtermStopsTheMasterCleanlyAndTheSameCommandResumes) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.01);
  const std::string db = dir.File("run.db");
  const std::string log = dir.File("master.log");
  {
    ChildProcess master(MasterArgs(config, db, {"--local-workers", "2"}), log);
    ASSERT_TRUE(WaitFor([&] { return LogHas(log, "test   8"); }, 60s));
    master.Signal(SIGTERM);
    ASSERT_EQ(master.Wait(30s), 0) << ReadFile(log);
  }
  EXPECT_TRUE(LogHas(log, "Resume with")) << ReadFile(log);
  const CommandResult resumed =
      RunCommand(kMaster + " run --config " + config + " --db " + db + " --local-workers 2");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  ExpectEveryTestHasExactlyItsGames(db);
}

}  // namespace
}  // namespace dca

namespace dca {
namespace {

// A worker of the test's own: plays jobs with the surrogate, except that it fails every
// attempt of the jobs `fails` picks.
class ScriptedWorker {
 public:
  ScriptedWorker(int port, std::function<bool(const wire::Job&)> fails)
      : socket_(context_, zmq::socket_type::dealer), fails_(std::move(fails)) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::rcvtimeo, 100);
    socket_.connect("tcp://127.0.0.1:" + std::to_string(port));
    Send(wire::Hello{wire::kProtocolVersion, "scripted", "test", 1, {"surrogate"}});
  }

  // Serves until the master says stop or `timeout` passes; returns the failures it sent.
  int Serve(std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int failures = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      zmq::message_t frame;
      if (!socket_.recv(frame)) {
        Send(wire::Heartbeat{});
        continue;
      }
      const wire::Message message = wire::Decode(frame.to_string_view());
      if (const auto* welcome = std::get_if<wire::Welcome>(&message)) {
        config_ = std::make_unique<Config>(ParseConfig(welcome->runner["config"], "."));
        model_ = std::make_unique<SurrogateModel>(config_->surrogate, config_->opponents);
        Send(wire::Ready{2});
      } else if (const auto* job = std::get_if<wire::Job>(&message)) {
        if (fails_(*job)) {
          ++failures;
          Send(wire::Result{job->job, job->attempt, std::nullopt,
                            wire::Failure{"runner_error", "scripted failure"}});
        } else {
          Send(wire::Result{job->job, job->attempt, model_->Play(job->match), std::nullopt});
        }
      } else if (std::holds_alternative<wire::Stop>(message)) {
        break;
      }
    }
    return failures;
  }

 private:
  void Send(const wire::Message& message) {
    socket_.send(zmq::buffer(wire::Encode(message)), zmq::send_flags::none);
  }

  zmq::context_t context_;
  zmq::socket_t socket_;
  std::function<bool(const wire::Job&)> fails_;
  std::unique_ptr<Config> config_;
  std::unique_ptr<SurrogateModel> model_;
};

TEST(Distributed, AJobFailingMaxAttemptsStopsTheRunWithItsReasons) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(
      MasterArgs(config, dir.File("run.db"), {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
      master_log);
  ScriptedWorker worker(port, [](const wire::Job& job) {
    return job.match.opponent == 0 && job.match.game_index == 7;
  });
  const int failures = worker.Serve(60s);
  EXPECT_EQ(master.Wait(30s), 1) << ReadFile(master_log);
  EXPECT_EQ(failures, 3);  // transport.max_attempts
  EXPECT_TRUE(LogHas(master_log, "games failed 3 times each")) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "game 7)")) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "allow_failed_games")) << ReadFile(master_log);
}

TEST(Distributed, FailedGamesAreLeftOutWhenTheConfigAllowsIt) {
  TempDir dir;
  std::string config = WriteConfig(dir, 0.0);
  nlohmann::json document = nlohmann::json::parse(ReadFile(config));
  document["transport"]["allow_failed_games"] = true;
  WriteFile(config, document.dump());
  const int port = FreeTcpPort();
  const std::string db = dir.File("run.db");
  const std::string master_log = dir.File("master.log");
  ChildProcess master(MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port)}),
                      master_log);
  ScriptedWorker worker(port, [](const wire::Job& job) {
    return job.match.test == 0 && job.match.opponent == 0 && job.match.game_index == 7;
  });
  worker.Serve(60s);
  ASSERT_EQ(master.Wait(30s), 0) << ReadFile(master_log);
  const CommandResult tests = RunCommand(kMaster + " tests --db " + db + " --format json");
  const nlohmann::json rows = nlohmann::json::parse(tests.out);
  EXPECT_EQ(rows[0]["games"].get<int>(), 3 * 40 - 1);  // three opponents, one game failed
  EXPECT_EQ(rows[1]["games"].get<int>(), 3 * 20);
}

}  // namespace
}  // namespace dca
