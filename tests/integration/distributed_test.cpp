// The distributed run as users run it: dca-master and dca-worker processes on loopback, with
// workers killed, stopped, duplicated, started early, and a master killed and restarted. In
// every case the run must end exactly as the in-process run of the same config: the outcome
// of a game depends only on its job, and no game is lost or counted twice.
#include <signal.h>

#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <spdlog/fmt/fmt.h>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "common/config.h"
#include "common/surrogate.h"
#include "common/transport/curve.h"
#include "common/wire/messages.h"
#include "master/store/run_store.h"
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

// A run of the small config whose master binds a fixed loopback port and waits for the
// test's own workers.
class BoundRun {
 public:
  explicit BoundRun(double game_seconds, const std::vector<std::string>& extra = {})
      : config_(WriteConfig(dir_, game_seconds)), db_(dir_.File("run.db")), port_(FreeTcpPort()) {
    Start(extra);
  }

  // Starts a master (again) with the same command; the previous one must have ended.
  void Start(const std::vector<std::string>& extra = {}) {
    log_ = dir_.File("master" + std::to_string(++starts_) + ".log");
    std::vector<std::string> args = {"--bind", endpoint()};
    args.insert(args.end(), extra.begin(), extra.end());
    // Plain TCP on loopback lets every user of the machine in: only with keys or --insecure.
    if (std::find(extra.begin(), extra.end(), "--keys") == extra.end()) {
      args.push_back("--insecure");
    }
    master_ = std::make_unique<ChildProcess>(MasterArgs(config_, db_, args), log_);
  }
  std::unique_ptr<ChildProcess> Worker(const std::string& name, int slots,
                                       const std::vector<std::string>& extra = {}) const {
    return std::make_unique<ChildProcess>(WorkerArgs(port_, name, slots, extra),
                                          dir_.File(name + ".log"));
  }

  bool LogSays(const std::string& text) const { return LogHas(log_, text); }
  bool WaitForLog(const std::string& text) const {
    return WaitFor([&] { return LogSays(text); }, 60s);
  }
  ChildProcess& master() { return *master_; }
  std::string log() const { return ReadFile(log_); }
  std::string endpoint() const { return "tcp://127.0.0.1:" + std::to_string(port_); }
  const TempDir& dir() const { return dir_; }
  int port() const { return port_; }

  // The master ends by itself with exit 0, and the run equals the in-process run.
  void ExpectTheInProcessResult() {
    ASSERT_EQ(master_->Wait(120s), 0) << log();
    EXPECT_EQ(TestsCsv(db_), ReferenceCsv(dir_, config_));
    ExpectEveryTestHasExactlyItsGames(db_);
  }

 private:
  TempDir dir_;
  std::string config_, db_;
  int port_;
  int starts_ = 0;
  std::string log_;
  std::unique_ptr<ChildProcess> master_;
};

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
  // The master measured how busy the slots were: some share, never more than all of them.
  const CommandResult status = RunCommand(kMaster + " status --db " + db + " --format json");
  ASSERT_EQ(status.exit_code, 0) << status.err;
  const nlohmann::json broker = nlohmann::json::parse(status.out)["broker"];
  ASSERT_TRUE(broker["slot_utilisation"].is_number()) << broker.dump();
  EXPECT_GT(broker["slot_utilisation"].get<double>(), 0.0);
  EXPECT_LE(broker["slot_utilisation"].get<double>(), 1.0);
  EXPECT_GT(broker["slot_seconds"].get<double>(), 0.0);
}

// With sequential stopping, idle slots play the next stages of the tests being compared: the
// run plays speculative games, cancels those the search did not ask for, leaves none running,
// and ends with the in-process result, as it does without speculation.
TEST(Distributed, SpeculativeGamesChangeNoResultAndNoneIsLeftRunning) {
  TempDir dir;
  const std::string config = integration::WriteSmallSequentialConfig(dir, 0.005);
  const std::string reference = ReferenceCsv(dir, config);
  auto counters = [](const std::string& db) {
    const CommandResult status = RunCommand(kMaster + " status --db " + db + " --format json");
    EXPECT_EQ(status.exit_code, 0) << status.err;
    return nlohmann::json::parse(status.out)["broker"];
  };
  for (const bool speculate : {true, false}) {
    SCOPED_TRACE(speculate ? "speculating" : "--no-speculation");
    const std::string db = dir.File(speculate ? "speculating.db" : "not-speculating.db");
    const CommandResult run =
        RunCommand(kMaster + " run --config " + config + " --db " + db +
                   " --local-workers 1 --worker-slots 16" + (speculate ? "" : " --no-speculation"));
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(TestsCsv(db), reference);
    ExpectEveryTestHasExactlyItsGames(db);
    integration::ExpectNoGameLeftRunning(db);
    const nlohmann::json broker = counters(db);
    if (speculate) {
      EXPECT_GT(broker["speculative"].get<int64_t>(), 0) << broker.dump();
      EXPECT_LE(broker["cancelled"].get<int64_t>(), broker["speculative"].get<int64_t>());
    } else {
      EXPECT_EQ(broker["speculative"].get<int64_t>(), 0) << broker.dump();
    }
  }
}

TEST(Distributed, AWorkerKilledMidTestLosesNoGame) {
  BoundRun run(0.01);
  auto victim = run.Worker("victim", 2);
  auto survivor = run.Worker("survivor", 2);
  ASSERT_TRUE(run.WaitForLog("test   5")) << run.log();
  victim->Signal(SIGKILL);
  run.ExpectTheInProcessResult();
  EXPECT_TRUE(run.LogSays("silent for more than")) << run.log();
}

TEST(Distributed, TwoWorkersWithOneNameKeepTheirOwnLeases) {
  BoundRun run(0.002);
  auto a = run.Worker("twin", 2);
  auto b = run.Worker("twin", 2);
  run.ExpectTheInProcessResult();
  EXPECT_FALSE(run.LogSays("never leased")) << run.log();
}

// Plain TCP with --insecure: the log and `status` say that anyone who can reach it can join.
TEST(Distributed, AnInsecureRunSaysSoInItsLogAndItsStatus) {
  BoundRun run(0.0);
  auto worker = run.Worker("w", 2);
  run.ExpectTheInProcessResult();
  EXPECT_TRUE(run.LogSays("insecure: listening for workers on " + run.endpoint() +
                          " without keys: anyone who can reach it can join this run"))
      << run.log();
  const CommandResult status = RunCommand(kMaster + " status --db " + run.dir().File("run.db"));
  EXPECT_NE(status.out.find("link      " + run.endpoint() +
                            " INSECURE (no keys): anyone who can reach it can join and send "
                            "results"),
            std::string::npos)
      << status.out;
}

TEST(Distributed, AWorkerStartedBeforeTheMasterJoins) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const std::string db = dir.File("run.db");
  const int port = FreeTcpPort();
  ChildProcess early(WorkerArgs(port, "early", 2), dir.File("early.log"));
  std::this_thread::sleep_for(1500ms);
  const std::string master_log = dir.File("master.log");
  ChildProcess master(
      MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port), "--insecure"}),
      master_log);
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "worker early")) << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
}

TEST(Distributed, AMasterKilledAndRestartedGetsTheGamesFinishedMeanwhile) {
  BoundRun run(0.01);
  auto a = run.Worker("a", 2);
  auto b = run.Worker("b", 2);
  ASSERT_TRUE(run.WaitForLog("test  10"));
  run.master().Signal(SIGKILL);
  run.master().Wait(60s);
  run.Start();
  run.ExpectTheInProcessResult();
  EXPECT_TRUE(run.LogSays("resuming")) << run.log();
}

TEST(Distributed, MalformedMessagesAreDroppedAndTheRunGoesOn) {
  BoundRun run(0.002);
  zmq::context_t context;
  zmq::socket_t raw(context, zmq::socket_type::dealer);
  raw.set(zmq::sockopt::linger, 0);
  raw.connect(run.endpoint());
  for (const std::string& junk :
       {std::string("not json"), std::string(R"({"type": "launch"})"),
        std::string(R"({"type": "result", "job": 1, "attempt": 1, "outcome": {"goals_for": 9,
         "goals_against": 0, "duration_s": 0}})"),
        std::string(R"({"type": "hello", "protocol": 1, "worker": "old", "host": "h",
         "pid": 1, "runners": ["surrogate"]})")}) {
    raw.send(zmq::buffer(junk), zmq::send_flags::none);
  }
  zmq::message_t reply;
  raw.set(zmq::sockopt::rcvtimeo, 5000);
  ASSERT_TRUE(raw.recv(reply));
  // A worker from before lease tokens is refused, naming both versions.
  EXPECT_NE(reply.to_string().find("worker speaks protocol 1, this master speaks protocol 2"),
            std::string::npos)
      << reply.to_string();
  auto honest = run.Worker("honest", 2);
  run.ExpectTheInProcessResult();
  EXPECT_TRUE(run.LogSays("dropped a message")) << run.log();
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

// Keys of their own (keygen --worker): the books name each worker by its key, whatever it calls
// itself; taking a key off authorized_workers ends its connection, re-queues its games and
// refuses it, without a restart of the master, and SIGHUP reloads the file at once.
TEST(Distributed, WorkersAreKnownByTheirKeysAndARemovedKeyIsRevokedWhileTheRunGoesOn) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.02);
  const std::string db = dir.File("run.db");
  const std::string keys = dir.File("keys");
  for (const char* name : {"node-a", "node-b"}) {
    const CommandResult made = RunCommand(kMaster + " keygen --out " + keys + " --worker " + name);
    ASSERT_EQ(made.exit_code, 0) << made.err;
    EXPECT_NE(made.out.find("--keys " + keys + "/" + name), std::string::npos) << made.out;
  }
  const int port = FreeTcpPort();
  const std::string master_log = dir.File("master.log");
  ChildProcess master(
      MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port), "--keys", keys}),
      master_log);
  // Both call themselves "impostor": the master goes by their keys.
  ChildProcess a(WorkerArgs(port, "impostor", 2, {"--keys", keys + "/node-a"}), dir.File("a.log"));
  ChildProcess b(WorkerArgs(port, "impostor", 2, {"--keys", keys + "/node-b"}), dir.File("b.log"));
  ASSERT_TRUE(WaitFor([&] { return LogHas(master_log, "test   2 phase 1"); }, 60s))
      << ReadFile(master_log);
  // node-b's line goes; a SIGHUP makes the master read the file at once.
  const std::string file = keys + "/authorized_workers";
  std::string text = ReadFile(file), kept;
  for (size_t at = 0; at < text.size();) {
    const size_t end = std::min(text.find('\n', at), text.size());
    const std::string line = text.substr(at, end - at);
    if (line.rfind("node-b ", 0) != 0) {
      kept += line + "\n";
    }
    at = end + 1;
  }
  WriteFile(file, kept);
  master.Signal(SIGHUP);
  EXPECT_EQ(b.Wait(30s), 3) << "a revoked worker is refused and exits with code 3\n" << b.Log();
  EXPECT_NE(b.Log().find("key was removed from the master's authorized_workers"), std::string::npos)
      << b.Log();
  ASSERT_EQ(master.Wait(120s), 0) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "worker node-b (impostor on ")) << ReadFile(master_log);
  EXPECT_TRUE(LogHas(master_log, "its key was removed from authorized_workers"))
      << ReadFile(master_log);
  EXPECT_EQ(TestsCsv(db), ReferenceCsv(dir, config));
  integration::ExpectNoGameLeftRunning(db);
  const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
  EXPECT_EQ(store.WorkerNames(), (std::vector<std::string>{"node-a", "node-b"}))
      << "the books name the keys, not the hello";
  const std::vector<WorkerRecord> workers = store.LoadWorkers();
  ASSERT_EQ(workers.size(), 2u);
  EXPECT_TRUE(workers[0].authenticated && workers[1].authenticated);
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

// Every user of the machine can connect to its loopback: plain TCP there needs --insecure too.
TEST(Distributed, LoopbackTcpWithoutKeysIsRefused) {
  TempDir dir;
  const std::string config = WriteConfig(dir, 0.0);
  const CommandResult r =
      RunCommand(kMaster + " run --config " + config + " --db " + dir.File("run.db") +
                 " --bind tcp://127.0.0.1:" + std::to_string(FreeTcpPort()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("every user of this machine"), std::string::npos) << r.err;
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
  ScriptedWorker(int port, std::function<bool(const wire::Job&)> fails,
                 std::string failure_kind = "runner_error", std::string name = "scripted")
      : socket_(context_, zmq::socket_type::dealer),
        fails_(std::move(fails)),
        failure_kind_(std::move(failure_kind)) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::rcvtimeo, 100);
    socket_.connect("tcp://127.0.0.1:" + std::to_string(port));
    Send(wire::Hello{wire::kProtocolVersion, std::move(name), "test", 1, {"surrogate"}});
  }

  // Serves until the master says stop or `timeout` passes; returns the failures it sent.
  int Serve(std::chrono::seconds timeout) { return Serve(timeout, nullptr); }

  // Serves as Serve does until it is given a job that `kills` picks: then it dies on the spot,
  // as a worker whose game brings its node down (no result, no heartbeat, and its socket closes
  // with the object). Returns whether it died.
  bool ServeUntilKilledBy(const std::function<bool(const wire::Job&)>& kills,
                          std::chrono::seconds timeout) {
    bool died = false;
    Serve(timeout, [&](const wire::Job& job) { return died = kills(job); });
    return died;
  }

 private:
  int Serve(std::chrono::seconds timeout, const std::function<bool(const wire::Job&)>& kills) {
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
        Welcomed(*welcome, 2);
      } else if (const auto* job = std::get_if<wire::Job>(&message)) {
        if (kills && kills(*job)) {
          break;
        }
        if (fails_(*job)) {
          ++failures;
          Send(wire::Result{job->job, job->attempt, job->lease, std::nullopt,
                            wire::Failure{failure_kind_, "scripted failure"}});
        } else {
          Send(wire::Result{job->job, job->attempt, job->lease, model_->Play(job->match),
                            std::nullopt});
        }
      } else if (std::holds_alternative<wire::Stop>(message)) {
        break;
      }
    }
    return failures;
  }

 public:
  // Takes `slots` + `prefetch` games and then falls silent, as a worker stopped by SIGSTOP does:
  // no result, no heartbeat. Returns the jobs it holds.
  std::vector<wire::Job> TakeJobsAndFallSilent(int slots, int prefetch = 0) {
    std::vector<wire::Job> held;
    while (static_cast<int>(held.size()) < slots + prefetch) {
      zmq::message_t frame;
      if (!socket_.recv(frame)) {
        Send(wire::Heartbeat{});
        continue;
      }
      const wire::Message message = wire::Decode(frame.to_string_view());
      if (const auto* welcome = std::get_if<wire::Welcome>(&message)) {
        Welcomed(*welcome, slots, prefetch);
      } else if (const auto* job = std::get_if<wire::Job>(&message)) {
        held.push_back(*job);
      }
    }
    return held;
  }

  // Wakes up as a stopped worker does when continued: says hello again on its connection and
  // sends the results of the games it held.
  void WakeUpAndAnswer(const std::vector<wire::Job>& held) {
    Send(wire::Hello{wire::kProtocolVersion, "scripted", "test", 1, {"surrogate"}});
    for (const wire::Job& job : held) {
      Send(wire::Result{job.job, job.attempt, job.lease, model_->Play(job.match), std::nullopt});
    }
  }

 private:
  // Plays the run's games from here on, and says how many it takes at once.
  void Welcomed(const wire::Welcome& welcome, int slots, int prefetch = 0) {
    config_ = std::make_unique<Config>(ParseConfig(welcome.runner["config"], "."));
    model_ = std::make_unique<SurrogateModel>(config_->surrogate, config_->opponents);
    Send(wire::Ready{slots, prefetch});
  }

  void Send(const wire::Message& message) {
    socket_.send(zmq::buffer(wire::Encode(message)), zmq::send_flags::none);
  }

  zmq::context_t context_;
  zmq::socket_t socket_;
  std::function<bool(const wire::Job&)> fails_;
  std::string failure_kind_;
  std::unique_ptr<Config> config_;
  std::unique_ptr<SurrogateModel> model_;
};

TEST(Distributed, AStoppedWorkerLosesItsLeasesAndItsLateResultsAreDropped) {
  BoundRun run(0.02);
  auto steady = run.Worker("steady", 2);
  ScriptedWorker stopped(run.port(), [](const wire::Job&) { return false; });
  const std::vector<wire::Job> held = stopped.TakeJobsAndFallSilent(4);
  ASSERT_TRUE(run.WaitForLog("scripted (test:1) silent for more than")) << run.log();
  // By the time the held games' test is over, the other worker has played them again.
  ASSERT_TRUE(run.WaitForLog(fmt::format("test {:>3} phase", held.back().match.test))) << run.log();
  stopped.WakeUpAndAnswer(held);
  run.ExpectTheInProcessResult();
  for (const wire::Job& job : held) {
    EXPECT_TRUE(run.LogSays(fmt::format("dropped a late result of job {} from scripted", job.job)))
        << run.log();
  }
}

TEST(Distributed, APrefetchingWorkerIsLeasedItsSlotsAndPrefetchAndNoMore) {
  BoundRun run(0.02);
  ScriptedWorker stopped(run.port(), [](const wire::Job&) { return false; });
  const std::vector<wire::Job> held = stopped.TakeJobsAndFallSilent(1, 2);
  EXPECT_EQ(held.size(), 3u);
  ASSERT_TRUE(run.WaitForLog("offers 1 slots and 2 jobs of prefetch")) << run.log();
  // What the master re-queues when the worker goes silent is everything it had leased to it.
  ASSERT_TRUE(run.WaitForLog("silent for more than")) << run.log();
  EXPECT_TRUE(run.LogSays("re-queueing its 3 games")) << run.log();
  auto steady = run.Worker("steady", 2, {"--prefetch", "2"});
  run.ExpectTheInProcessResult();
}

// A job that fails max_attempts times stops the run, and so does every start of the same
// command; once the cause is fixed, --retry-failed gives it new attempts and the run ends as if
// it had never failed.
TEST(Distributed, AJobFailingMaxAttemptsStopsTheRunUntilRetryFailedGivesItNewAttempts) {
  BoundRun run(0.0);
  {
    ScriptedWorker broken(run.port(), [](const wire::Job& job) {
      return job.match.opponent == 0 && job.match.game_index == 7;
    });
    EXPECT_EQ(broken.Serve(60s), 3);  // transport.max_attempts
  }
  EXPECT_EQ(run.master().Wait(30s), 1) << run.log();
  EXPECT_TRUE(run.LogSays("games failed for good")) << run.log();
  EXPECT_TRUE(run.LogSays("game 7): failed 3 times; last: runner_error: scripted failure"))
      << run.log();
  EXPECT_TRUE(run.LogSays("--retry-failed")) << run.log();
  EXPECT_TRUE(run.LogSays("allow_failed_games")) << run.log();

  run.Start();
  EXPECT_EQ(run.master().Wait(30s), 1) << "the job stays failed without --retry-failed\n"
                                       << run.log();
  EXPECT_TRUE(run.LogSays("game 7): failed before")) << run.log();

  run.Start({"--retry-failed"});
  auto fixed = run.Worker("fixed", 2);
  run.ExpectTheInProcessResult();
  EXPECT_TRUE(run.LogSays("--retry-failed: 1 jobs that had failed for good get new attempts"))
      << run.log();
}

// A game that brings down every worker it goes to is caught by the poison rule alone, after as
// many deaths as docs/protocol.md says a calm run needs, and the run's other games are played.
TEST(Distributed, AGameThatKillsItsWorkersIsFailedByThePoisonRule) {
  BoundRun run(0.0);
  const auto poison = [](const wire::Job& job) {
    return job.match.test == 0 && job.match.opponent == 1 && job.match.game_index == 5;
  };
  int deaths = 0;
  while (deaths < 20 && run.master().Wait(0ms) == -1) {
    ScriptedWorker node(
        run.port(), [](const wire::Job&) { return false; }, "runner_error",
        "node" + std::to_string(deaths));
    if (!node.ServeUntilKilledBy(poison, 60s)) {
      break;
    }
    ++deaths;
  }
  EXPECT_EQ(run.master().Wait(30s), 1) << run.log();
  EXPECT_GE(deaths, 3) << "never before three distinct workers died";
  EXPECT_LE(deaths, 10) << "the start of a calm run needs 3 to 10 deaths (docs/protocol.md)";
  EXPECT_TRUE(run.LogSays("game 5): poison: " + std::to_string(deaths) + " distinct workers"))
      << run.log();
  const RunStore store = RunStore::Open(run.dir().File("run.db"), RunStore::Mode::kReadOnly);
  const std::vector<JobRecord> jobs = store.LoadJobs({});
  int failed = 0;
  for (const JobRecord& job : jobs) {
    failed += job.state == "failed";
    EXPECT_EQ(job.failures, 0) << "job " << job.id << ": a death is nobody's failed attempt";
    if (job.state == "failed") {
      EXPECT_EQ(job.match.game_index, 5);
      EXPECT_EQ(static_cast<int>(job.losses.size()), deaths);
    }
  }
  EXPECT_EQ(failed, 1) << "the other games of the test were played";
  EXPECT_EQ(store.CountJobs("done"), static_cast<int64_t>(jobs.size()) - 1);
}

TEST(Distributed, AConfigurationErrorOnAWorkerStopsTheRunAtOnce) {
  BoundRun run(0.0);
  ScriptedWorker worker(
      run.port(), [](const wire::Job& job) { return job.match.game_index == 3; },
      "bad_server_parameter");
  EXPECT_EQ(worker.Serve(60s), 1);  // no retry: the first one stops the run
  EXPECT_EQ(run.master().Wait(30s), 1) << run.log();
  EXPECT_TRUE(run.LogSays("bad_server_parameter, which would fail every game")) << run.log();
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
  ChildProcess master(
      MasterArgs(config, db, {"--bind", "tcp://127.0.0.1:" + std::to_string(port), "--insecure"}),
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
