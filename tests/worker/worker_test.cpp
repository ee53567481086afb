// The real dca-worker binary, started as a child process, against a fake master: a ROUTER
// socket on tcp://127.0.0.1 that the test drives message by message (docs/protocol.md).
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/surrogate.h"
#include "common/wire/messages.h"
#include "tests/rcss/rcss_test_support.h"
#include "tests/support/jobs.h"
#include "tests/support/process.h"
#include "tests/worker/fake_master.h"
#include "worker/cores.h"

namespace dca {
namespace {

using std::chrono::milliseconds;
using testing::ChildProcess;
using testing::FakeMaster;
using testing::FromWorker;

const std::string kWorker = DCA_WORKER_BINARY;
const std::string kSource = DCA_SOURCE_DIR;
constexpr milliseconds kWait{3000};  // for anything the worker should do at once

class WorkerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = LoadConfig(kSource + "/configs/demo.json");
    model_ = std::make_unique<SurrogateModel>(config_.surrogate, config_.opponents);
    // Unique per test process, so no test reads a log an earlier run left behind.
    log_ = ::testing::TempDir() + "dca-worker-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + "-" +
           std::to_string(getpid()) + ".log";
  }

  void TearDown() override {
    if (HasFailure() && worker_) {
      std::cerr << "---- dca-worker log ----\n" << worker_->Log() << "------------------------\n";
    }
    worker_.reset();  // kills it if still running
    std::remove(log_.c_str());
  }

  void StartWorker(const std::string& endpoint, std::vector<std::string> args) {
    args.insert(args.begin(), {"--connect", endpoint});
    args.insert(args.begin(), kWorker);
    worker_ = std::make_unique<ChildProcess>(args, log_);
  }

  nlohmann::json Runner(double game_seconds = 0.0, double cores_per_game = 1.0) const {
    nlohmann::json effective = config_.effective;
    effective["surrogate"]["game_seconds"] = game_seconds;
    return {{"kind", "surrogate"}, {"cores_per_game", cores_per_game}, {"config", effective}};
  }

  // heartbeat 100 ms; liveness 50 keeps a worker patient unless a test wants it to give up.
  wire::Welcome Welcome(int liveness = 50, double game_seconds = 0.0) const {
    return wire::Welcome{wire::kProtocolVersion, "demo", Runner(game_seconds), 100, liveness};
  }

  wire::Job Job(int64_t id, int game, int opponent = 0) const {
    wire::Job job;
    job.job = id;
    job.attempt = 1;
    job.lease = "lease" + std::to_string(id);
    job.match.test = 7;
    job.match.opponent = opponent;
    job.match.game_index = game;
    job.match.seed = GameSeed(config_.seed, opponent, game);
    job.match.side = game % 2 == 0 ? Side::kLeft : Side::kRight;
    job.match.design = config_.initial;
    return job;
  }

  // hello -> welcome -> ready; returns the connection's routing id.
  std::string Handshake(FakeMaster& master, const wire::Welcome& welcome, int slots) {
    const FromWorker hello = master.Expect("hello", kWait);
    master.Send(hello.id, welcome);
    const FromWorker ready = master.Expect("ready", kWait);
    EXPECT_EQ(ready.id, hello.id);
    EXPECT_EQ(std::get<wire::Ready>(ready.message).slots, slots);
    return hello.id;
  }

  wire::Result ExpectResult(FakeMaster& master, milliseconds timeout = kWait) {
    return std::get<wire::Result>(master.Expect("result", timeout).message);
  }

  // The results of `count` jobs, in the order they come, and the worker's bye among them (a
  // stopping worker says bye while its cancelled games are still ending).
  std::vector<wire::Result> ExpectResultsAndBye(FakeMaster& master, int count) {
    std::vector<wire::Result> results;
    bool bye = false;
    const auto deadline = std::chrono::steady_clock::now() + kWait;
    while ((static_cast<int>(results.size()) < count || !bye) &&
           std::chrono::steady_clock::now() < deadline) {
      const std::optional<FromWorker> got = master.Receive(milliseconds(100));
      if (!got) {
        continue;
      }
      if (const auto* result = std::get_if<wire::Result>(&got->message)) {
        results.push_back(*result);
      } else {
        bye = bye || std::holds_alternative<wire::Bye>(got->message);
      }
    }
    EXPECT_TRUE(bye);
    EXPECT_EQ(static_cast<int>(results.size()), count);
    return results;
  }

  // The model's outcome; a paced game reports the game_seconds it lasted.
  void ExpectPlayed(const wire::Result& result, const wire::Job& job,
                    double game_seconds = 0.0) const {
    EXPECT_EQ(result.job, job.job);
    EXPECT_EQ(result.attempt, job.attempt);
    EXPECT_EQ(result.lease, job.lease) << "the result carries its lease's token back";
    ASSERT_TRUE(result.outcome.has_value()) << wire::Encode(result);
    const GameOutcome expected = model_->Play(job.match);
    EXPECT_EQ(result.outcome->goals_for, expected.goals_for);
    EXPECT_EQ(result.outcome->goals_against, expected.goals_against);
    EXPECT_DOUBLE_EQ(result.outcome->duration_s, game_seconds);
  }

  Config config_;
  std::unique_ptr<SurrogateModel> model_;
  std::string log_;
  std::unique_ptr<ChildProcess> worker_;
};

std::string HostName() {
  char name[HOST_NAME_MAX + 1] = {};
  gethostname(name, sizeof(name) - 1);
  return name;
}

// One process of /proc, as far as it could be read (it may have gone meanwhile).
struct ProcessEntry {
  pid_t pid = 0;
  pid_t parent = 0;
  char state = '?';
  std::map<std::string, std::string> env;  // empty for a zombie
};

std::vector<ProcessEntry> ListProcesses() {
  std::vector<ProcessEntry> processes;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", error)) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    ProcessEntry process;
    process.pid = std::stoi(name);
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const size_t close = line.rfind(')');  // the command may hold spaces and parentheses
    if (close == std::string::npos || close + 4 >= line.size()) {
      continue;
    }
    std::istringstream fields(line.substr(close + 2));
    fields >> process.state >> process.parent;
    std::ifstream environ(entry.path() / "environ", std::ios::binary);
    for (std::string item; std::getline(environ, item, '\0');) {
      const size_t equals = item.find('=');
      if (equals != std::string::npos) {
        process.env[item.substr(0, equals)] = item.substr(equals + 1);
      }
    }
    processes.push_back(std::move(process));
  }
  return processes;
}

// The live processes of the rcss games a test started (DCA_TEST_TAG=tag), by the seed of
// their game: every process of a game carries its marker (DCA_GAME), the teams its seed too.
std::map<uint64_t, std::set<pid_t>> GamesBySeed(const std::string& tag) {
  std::map<std::string, std::set<pid_t>> by_marker;
  std::map<std::string, uint64_t> seed_of_marker;
  for (const ProcessEntry& process : ListProcesses()) {
    const auto test_tag = process.env.find("DCA_TEST_TAG");
    const auto marker = process.env.find("DCA_GAME");
    if (test_tag == process.env.end() || test_tag->second != tag || marker == process.env.end()) {
      continue;
    }
    by_marker[marker->second].insert(process.pid);
    if (const auto seed = process.env.find("DCA_SEED"); seed != process.env.end()) {
      seed_of_marker[marker->second] = std::stoull(seed->second);
    }
  }
  std::map<uint64_t, std::set<pid_t>> games;
  for (const auto& [marker, pids] : by_marker) {
    // A game whose teams are not started yet has no seed to show: 0 stands for it.
    const auto seed = seed_of_marker.find(marker);
    games[seed == seed_of_marker.end() ? 0 : seed->second].insert(pids.begin(), pids.end());
  }
  return games;
}

// The children of `parent`, zombies included, as "pid state".
std::vector<std::string> ChildrenOf(pid_t parent) {
  std::vector<std::string> children;
  for (const ProcessEntry& process : ListProcesses()) {
    if (process.parent == parent) {
      children.push_back(std::to_string(process.pid) + " " + process.state);
    }
  }
  return children;
}

TEST_F(WorkerTest, SaysHelloTakesWelcomeAndPlaysJobsLikeTheModel) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "3", "--name", "w1"});

  const FromWorker hello = master.Expect("hello", kWait);
  const auto& h = std::get<wire::Hello>(hello.message);
  EXPECT_EQ(h.protocol, wire::kProtocolVersion);
  EXPECT_EQ(h.worker, "w1");
  EXPECT_EQ(h.host, HostName());
  EXPECT_EQ(h.pid, worker_->pid());
  EXPECT_EQ(h.runners, (std::vector<std::string>{"surrogate", "rcss", "process"}));

  master.KeepAlive(hello.id);
  master.Send(hello.id, Welcome());
  const FromWorker ready = master.Expect("ready", kWait);
  EXPECT_EQ(ready.id, hello.id);
  EXPECT_EQ(std::get<wire::Ready>(ready.message).slots, 3);

  std::map<int64_t, wire::Job> jobs;
  for (int i = 0; i < 3; ++i) {
    jobs[100 + i] = Job(100 + i, i, i);
    master.Send(hello.id, jobs[100 + i]);
  }
  for (int i = 0; i < 3; ++i) {
    const wire::Result result = ExpectResult(master);
    ASSERT_TRUE(jobs.contains(result.job));
    ExpectPlayed(result, jobs[result.job]);
    jobs.erase(result.job);
  }

  // A design that is not a permutation of the run's elements fails the game, not the worker.
  wire::Job bad = Job(200, 3);
  bad.match.design = DesignPoint({2, 2, 3});
  master.Send(hello.id, bad);
  const wire::Result failed = ExpectResult(master);
  EXPECT_EQ(failed.job, 200);
  ASSERT_TRUE(failed.failure.has_value());
  EXPECT_EQ(failed.failure->kind, "runner_error");
  EXPECT_TRUE(worker_->Running());
}

TEST_F(WorkerTest, DefaultSlotsComeFromCoresPerGame) {
  FakeMaster master;
  StartWorker(master.endpoint(), {});
  wire::Welcome welcome = Welcome();
  welcome.runner = Runner(0.0, 0.5);
  const FromWorker hello = master.Expect("hello", kWait);
  master.Send(hello.id, welcome);
  const FromWorker ready = master.Expect("ready", kWait);
  EXPECT_EQ(std::get<wire::Ready>(ready.message).slots, worker::AvailableCores() * 2);
  EXPECT_EQ(worker::DefaultSlots(4, 1.0), 4);
  EXPECT_EQ(worker::DefaultSlots(4, 3.0), 1);
  EXPECT_EQ(worker::DefaultSlots(1, 2.0), 1);
  EXPECT_EQ(worker::DefaultSlots(3, 0.3), 10);
}

TEST_F(WorkerTest, RefusedWorkerExitsWithCode3) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1"});
  const FromWorker hello = master.Expect("hello", kWait);
  master.Send(hello.id, wire::Refuse{"worker speaks protocol 1, this master speaks protocol 2"});
  EXPECT_EQ(worker_->Wait(kWait), 3);
  EXPECT_NE(worker_->Log().find("this master speaks protocol 2"), std::string::npos);
}

TEST_F(WorkerTest, UnplayableRunnerExitsWithCode3) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1"});
  const FromWorker hello = master.Expect("hello", kWait);
  wire::Welcome welcome = Welcome();
  welcome.runner = {{"kind", "rcss"}, {"cores_per_game", 3.0}, {"config", {}}};
  master.Send(hello.id, welcome);
  EXPECT_EQ(worker_->Wait(kWait), 3);
}

TEST_F(WorkerTest, ReconnectsWhenTheMasterFallsSilentAndResendsWhatIsUnacknowledged) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "2"});
  // liveness 3 x 100 ms: the worker gives up on a silent master after 0.3 s.
  const std::string first = Handshake(master, Welcome(3), 2);
  master.KeepAlive(first);
  const wire::Job a = Job(1, 0), b = Job(2, 1);
  master.Send(first, a);
  master.Send(first, b);
  std::set<int64_t> done;
  done.insert(ExpectResult(master).job);
  done.insert(ExpectResult(master).job);
  EXPECT_EQ(done, (std::set<int64_t>{1, 2}));
  master.Send(first, wire::Ack{{1}});

  // Silence: no heartbeats. The worker closes its socket and, after 1 s, says hello anew.
  master.StopKeepingAlive();
  const FromWorker hello = master.Expect("hello", milliseconds(4000));
  EXPECT_NE(hello.id, first);
  master.KeepAlive(hello.id);
  master.Send(hello.id, Welcome(3));
  EXPECT_EQ(std::get<wire::Ready>(master.Expect("ready", kWait).message).slots, 2);
  const wire::Result resent = ExpectResult(master);
  ExpectPlayed(resent, b);
  // Nothing else is resent: job 1 was acknowledged.
  master.Send(hello.id, wire::Ack{{2}});

  // Once more: with everything acknowledged, the next connection gets no results at all.
  master.StopKeepingAlive();
  const FromWorker third = master.Expect("hello", milliseconds(4000));
  EXPECT_NE(third.id, hello.id);
  master.KeepAlive(third.id);
  master.Send(third.id, Welcome(3));
  EXPECT_EQ(std::get<wire::Ready>(master.Expect("ready", kWait).message).slots, 2);
  const auto deadline = std::chrono::steady_clock::now() + milliseconds(500);
  while (std::chrono::steady_clock::now() < deadline) {
    const std::optional<FromWorker> got = master.Receive(milliseconds(100));
    if (got) {
      EXPECT_EQ(wire::TypeName(got->message), "heartbeat") << wire::Encode(got->message);
    }
  }
}

TEST_F(WorkerTest, ReadsBatchesAndSendsThemOnlyToAMasterThatReadsThem) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "4"});
  // A master from before batches: it gets one message per frame, whatever the worker reads.
  const FromWorker hello = master.Expect("hello", kWait);
  EXPECT_TRUE(std::get<wire::Hello>(hello.message).batches);
  master.KeepAlive(hello.id);
  master.Send(hello.id, Welcome(3));
  master.Expect("ready", kWait);
  std::map<int64_t, wire::Job> jobs;
  std::vector<wire::Message> batch;
  for (int i = 0; i < 4; ++i) {
    jobs[10 + i] = Job(10 + i, i);
    batch.push_back(jobs[10 + i]);
  }
  master.SendBatch(hello.id, batch);
  for (int i = 0; i < 4; ++i) {
    const wire::Result result = ExpectResult(master);
    ASSERT_TRUE(jobs.contains(result.job));
    ExpectPlayed(result, jobs[result.job]);
  }
  EXPECT_EQ(master.LargestFrame(), 1u);

  // Unacknowledged, the four results go to the next connection, whose master reads batches:
  // with the ready in one frame.
  master.StopKeepingAlive();
  const FromWorker again = master.Expect("hello", milliseconds(4000));
  master.KeepAlive(again.id);
  wire::Welcome welcome = Welcome(3);
  welcome.batches = true;
  master.Send(again.id, welcome);
  master.Expect("ready", kWait);
  std::set<int64_t> resent;
  for (int i = 0; i < 4; ++i) {
    resent.insert(ExpectResult(master).job);
  }
  EXPECT_EQ(resent, (std::set<int64_t>{10, 11, 12, 13}));
  EXPECT_EQ(master.LargestFrame(), 5u);
}

TEST_F(WorkerTest, GameInProgressSurvivesAReconnectAndItsResultGoesToTheNewConnection) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "2"});
  const wire::Welcome welcome = Welcome(3, 2.5);  // games of 2.5 s
  const std::string first = Handshake(master, welcome, 2);
  const wire::Job job = Job(5, 0);
  master.Send(first, job);  // and then silence

  const FromWorker hello = master.Expect("hello", milliseconds(4000));
  EXPECT_NE(hello.id, first);
  master.KeepAlive(hello.id);
  master.Send(hello.id, welcome);
  // One slot is still busy with the game of the old connection.
  EXPECT_EQ(std::get<wire::Ready>(master.Expect("ready", kWait).message).slots, 1);
  const FromWorker result = master.Expect("result", kWait);
  EXPECT_EQ(result.id, hello.id);
  ExpectPlayed(std::get<wire::Result>(result.message), job, 2.5);
  // That slot is free again: the worker announces it.
  EXPECT_EQ(std::get<wire::Ready>(master.Expect("ready", kWait).message).slots, 2);
}

TEST_F(WorkerTest, WorkerStartedBeforeTheMasterJoinsOnceItBinds) {
  const int port = FakeMaster::FreePort();
  StartWorker("tcp://127.0.0.1:" + std::to_string(port), {"--slots", "1"});
  std::this_thread::sleep_for(milliseconds(700));
  ASSERT_TRUE(worker_->Running());
  FakeMaster master(port);
  const std::string id = Handshake(master, Welcome(), 1);
  master.KeepAlive(id);
  const wire::Job job = Job(9, 4);
  master.Send(id, job);
  ExpectPlayed(ExpectResult(master), job);
}

TEST_F(WorkerTest, WorkerThatReachesNoMasterExitsWithCode4NamingAddressAndPort) {
  const int port = FakeMaster::FreePort();
  StartWorker("tcp://127.0.0.1:" + std::to_string(port), {"--connect-timeout-s", "1"});
  EXPECT_EQ(worker_->Wait(kWait), 4);
  EXPECT_NE(worker_->Log().find("cannot reach the master at address 127.0.0.1 port " +
                                std::to_string(port)),
            std::string::npos)
      << worker_->Log();
}

TEST_F(WorkerTest, ConnectTimeoutEndsNothingOnceAMasterWelcomedTheWorker) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1", "--connect-timeout-s", "1"});
  const std::string id = Handshake(master, Welcome(), 1);
  master.KeepAlive(id);
  std::this_thread::sleep_for(milliseconds(1500));
  ASSERT_TRUE(worker_->Running());
  const wire::Job job = Job(9, 4);
  master.Send(id, job);
  ExpectPlayed(ExpectResult(master), job);
}

TEST_F(WorkerTest, WorkerThatLosesItsMasterExitsWithCode4AfterTheConnectTimeout) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1", "--connect-timeout-s", "1"});
  // Liveness 5 x 100 ms: silent for half a second, the master is lost; a second later, given up.
  Handshake(master, Welcome(5), 1);
  EXPECT_EQ(worker_->Wait(kWait), 4);
  EXPECT_NE(worker_->Log().find("cannot reach the master at address 127.0.0.1"), std::string::npos)
      << worker_->Log();
  EXPECT_NE(worker_->Log().find("it was lost after 1 connection(s)"), std::string::npos)
      << worker_->Log();
}

TEST_F(WorkerTest, RunsNoMoreGamesAtOnceThanSlotsAndLosesNone) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "2"});
  const std::string id = Handshake(master, Welcome(50, 0.3), 2);
  master.KeepAlive(id);
  std::map<int64_t, wire::Job> jobs;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 5; ++i) {
    jobs[10 + i] = Job(10 + i, i);
    master.Send(id, jobs[10 + i]);
  }
  for (int i = 0; i < 5; ++i) {
    const wire::Result result = ExpectResult(master);
    ASSERT_TRUE(jobs.contains(result.job)) << "job " << result.job << " twice or unknown";
    ExpectPlayed(result, jobs[result.job], 0.3);
    jobs.erase(result.job);
  }
  // Five games of 0.3 s on two slots take three rounds; three slots or more would take two.
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(850));
}

TEST_F(WorkerTest, PrefetchAsksForJobsBeyondTheSlotsAndPlaysThemInTurn) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "2", "--prefetch", "3"});
  const FromWorker hello = master.Expect("hello", kWait);
  master.Send(hello.id, Welcome(50, 0.2));
  const wire::Ready ready = std::get<wire::Ready>(master.Expect("ready", kWait).message);
  EXPECT_EQ(ready.slots, 2);
  EXPECT_EQ(ready.prefetch, 3);
  master.KeepAlive(hello.id);
  // The whole credit at once: two games start, three wait in the queue for a slot.
  std::map<int64_t, wire::Job> jobs;
  for (int i = 0; i < 5; ++i) {
    jobs[20 + i] = Job(20 + i, i);
    master.Send(hello.id, jobs[20 + i]);
  }
  for (int i = 0; i < 5; ++i) {
    const wire::Result result = ExpectResult(master);
    ASSERT_TRUE(jobs.contains(result.job)) << "job " << result.job << " twice or unknown";
    ExpectPlayed(result, jobs[result.job], 0.2);
    jobs.erase(result.job);
  }
  // Jobs within the credit are expected, so the worker does not warn about them.
  EXPECT_EQ(worker_->Log().find("beyond the credit"), std::string::npos) << worker_->Log();
}

TEST_F(WorkerTest, DropsMalformedAndUnexpectedMessagesAndGoesOn) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1"});
  const std::string id = Handshake(master, Welcome(), 1);
  master.KeepAlive(id);
  master.SendFrames(id, {"this is not JSON"});
  master.SendFrames(id, {R"({"type": "nonsense"})"});
  master.SendFrames(id, {R"({"type": "job", "job": 1})"});
  master.SendFrames(id, {R"({"type": "job", "job": 1, "attempt": 0, "test": 0, "opponent": 0,
                            "game": 0, "seed": 1, "side": "up", "design": []})"});
  master.SendFrames(id, {R"([1, 2, 3])"});
  master.SendFrames(id, {R"({"type": "heartbeat"})", R"({"type": "heartbeat"})"});
  master.Send(id, wire::Hello{1, "m", "h", 1, {"surrogate"}});
  master.Send(id, wire::Result{3, 1, "aa", GameOutcome{}, std::nullopt});
  master.Send(id, wire::Ack{{424242}});
  master.Send(id, Welcome());  // a second welcome on one connection
  const wire::Job job = Job(11, 2, 1);
  master.Send(id, job);
  ExpectPlayed(ExpectResult(master), job);
  EXPECT_TRUE(worker_->Running());
  const std::string log = worker_->Log();
  EXPECT_NE(log.find("not JSON"), std::string::npos);
  EXPECT_NE(log.find("unknown type"), std::string::npos);
  EXPECT_NE(log.find("missing"), std::string::npos);
  EXPECT_NE(log.find("unexpected hello"), std::string::npos);
}

TEST_F(WorkerTest, SigtermFinishesGamesSendsByeAndExitsZero) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "2"});
  const std::string id = Handshake(master, Welcome(50, 1.0), 2);
  master.KeepAlive(id);
  const wire::Job running = Job(20, 0);
  master.Send(id, running);
  std::this_thread::sleep_for(milliseconds(200));
  worker_->Signal(SIGTERM);
  master.Expect("bye", kWait);
  // A job that crosses the bye is given back at once.
  master.Send(id, Job(21, 1));
  const wire::Result abandoned = ExpectResult(master);
  EXPECT_EQ(abandoned.job, 21);
  ASSERT_TRUE(abandoned.failure.has_value());
  EXPECT_EQ(abandoned.failure->kind, "abandoned");
  // The game in progress ends and reports; the worker exits once all is acknowledged.
  const wire::Result finished = ExpectResult(master);
  ExpectPlayed(finished, running, 1.0);
  EXPECT_TRUE(worker_->Running());
  master.Send(id, wire::Ack{{20, 21}});
  EXPECT_EQ(worker_->Wait(kWait), 0);
}

TEST_F(WorkerTest, SigtermWithAbandonReportsQueuedJobsAndCancelsTheGameInProgress) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1", "--on-term", "abandon"});
  const std::string id = Handshake(master, Welcome(50, 30.0), 1);
  master.KeepAlive(id);
  master.Send(id, Job(30, 0));
  master.Send(id, Job(31, 1));
  master.Send(id, Job(32, 2));
  std::this_thread::sleep_for(milliseconds(300));
  const auto signalled = std::chrono::steady_clock::now();
  worker_->Signal(SIGTERM);
  std::set<int64_t> abandoned;
  for (const wire::Result& result : ExpectResultsAndBye(master, 3)) {
    ASSERT_TRUE(result.failure.has_value()) << wire::Encode(result);
    EXPECT_EQ(result.failure->kind, "abandoned");
    abandoned.insert(result.job);
  }
  EXPECT_EQ(abandoned, (std::set<int64_t>{30, 31, 32}));
  EXPECT_EQ(worker_->Wait(kWait), 0);  // no ack needed
  // The 30 s game did not run out.
  EXPECT_LT(std::chrono::steady_clock::now() - signalled, std::chrono::seconds(10));
  EXPECT_NE(worker_->Log().find("cancelling 1 games in progress"), std::string::npos)
      << worker_->Log();
}

TEST_F(WorkerTest, SecondSigtermAbandonsTheQueueAndCancelsTheGame) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1"});
  const std::string id = Handshake(master, Welcome(50, 30.0), 1);
  master.KeepAlive(id);
  master.Send(id, Job(40, 0));
  master.Send(id, Job(41, 1));
  std::this_thread::sleep_for(milliseconds(300));
  worker_->Signal(SIGTERM);
  master.Expect("bye", kWait);
  worker_->Signal(SIGTERM);
  std::set<int64_t> abandoned;
  for (int i = 0; i < 2; ++i) {
    const wire::Result result = ExpectResult(master);
    ASSERT_TRUE(result.failure.has_value()) << wire::Encode(result);
    EXPECT_EQ(result.failure->kind, "abandoned");
    abandoned.insert(result.job);
  }
  EXPECT_EQ(abandoned, (std::set<int64_t>{40, 41}));
  EXPECT_EQ(worker_->Wait(kWait), 0);
}

TEST_F(WorkerTest, StopFromTheMasterCancelsTheGamesInProgress) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "2"});
  const std::string id = Handshake(master, Welcome(50, 30.0), 2);
  master.KeepAlive(id);
  master.Send(id, Job(50, 0));
  master.Send(id, Job(51, 1));
  std::this_thread::sleep_for(milliseconds(300));
  master.Send(id, wire::Stop{"the master was asked to stop"});
  for (const wire::Result& result : ExpectResultsAndBye(master, 2)) {
    ASSERT_TRUE(result.failure.has_value()) << wire::Encode(result);
    EXPECT_EQ(result.failure->kind, "abandoned");
  }
  EXPECT_EQ(worker_->Wait(kWait), 0);
}

TEST_F(WorkerTest, StopFromTheMasterEndsTheWorker) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1"});
  const std::string id = Handshake(master, Welcome(), 1);
  master.KeepAlive(id);
  master.Send(id, wire::Stop{"run finished"});
  master.Expect("bye", kWait);
  EXPECT_EQ(worker_->Wait(kWait), 0);
  EXPECT_NE(worker_->Log().find("run finished"), std::string::npos);
}

TEST_F(WorkerTest, CancelEndsTheGameInProgressAndTheSlotPlaysTheNextJobWithAFreshRunner) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1"});
  constexpr double kGame = 6.0;
  const std::string id = Handshake(master, Welcome(50, kGame), 1);
  master.KeepAlive(id);
  master.Send(id, Job(60, 0));
  std::this_thread::sleep_for(milliseconds(300));
  master.Send(id, wire::Cancel{{60}});
  // Well before the game's 6 s: the cancel ended it.
  const wire::Result cancelled = ExpectResult(master, milliseconds(3000));
  EXPECT_EQ(cancelled.job, 60);
  EXPECT_EQ(cancelled.attempt, 1);
  ASSERT_TRUE(cancelled.failure.has_value()) << wire::Encode(cancelled);
  EXPECT_EQ(cancelled.failure->kind, "cancelled");
  master.Send(id, wire::Ack{{60}});
  // The cancelled runner would refuse this game ("abandoned"); a fresh one plays it in full.
  const wire::Job next = Job(61, 1);
  master.Send(id, next);
  ExpectPlayed(ExpectResult(master, milliseconds(static_cast<int>(kGame * 1000)) + kWait), next,
               kGame);
  EXPECT_TRUE(worker_->Running());
  EXPECT_NE(worker_->Log().find("0 dropped from the queue, 1 games ending"), std::string::npos)
      << worker_->Log();
}

TEST_F(WorkerTest, CancelOfAQueuedJobReportsItUnplayedAndTheOthersPlayOn) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1", "--prefetch", "2"});
  constexpr double kGame = 3.0;
  const std::string id = Handshake(master, Welcome(50, kGame), 1);
  master.KeepAlive(id);
  const wire::Job first = Job(70, 0), queued = Job(71, 1), last = Job(72, 2);
  master.Send(id, first);
  master.Send(id, queued);
  master.Send(id, last);
  master.Send(id, wire::Cancel{{71}});
  // Job 71 waits behind the 3 s game of job 70: its result comes first, unplayed.
  const wire::Result cancelled = ExpectResult(master);
  EXPECT_EQ(cancelled.job, 71);
  ASSERT_TRUE(cancelled.failure.has_value()) << wire::Encode(cancelled);
  EXPECT_EQ(cancelled.failure->kind, "cancelled");
  // The game in progress and the other queued job are played as if nothing happened.
  const milliseconds game_and_more = milliseconds(static_cast<int>(kGame * 1000)) + kWait;
  ExpectPlayed(ExpectResult(master, game_and_more), first, kGame);
  ExpectPlayed(ExpectResult(master, game_and_more), last, kGame);
  // The cancelled result is kept like any other until acknowledged: asked again, it is resent.
  master.Send(id, queued);
  const wire::Result resent = ExpectResult(master);
  EXPECT_EQ(resent.job, 71);
  ASSERT_TRUE(resent.failure.has_value()) << wire::Encode(resent);
  EXPECT_EQ(resent.failure->kind, "cancelled");
  EXPECT_NE(worker_->Log().find("1 dropped from the queue, 0 games ending"), std::string::npos)
      << worker_->Log();
}

TEST_F(WorkerTest, CancelOfAnUnknownOrFinishedJobChangesNothing) {
  FakeMaster master;
  StartWorker(master.endpoint(), {"--slots", "1", "--log-level", "debug"});
  const std::string id = Handshake(master, Welcome(), 1);
  master.KeepAlive(id);
  const wire::Job acked = Job(80, 0), unacked = Job(81, 1), after = Job(82, 2);
  master.Send(id, acked);
  ExpectPlayed(ExpectResult(master), acked);
  master.Send(id, wire::Ack{{80}});
  master.Send(id, unacked);
  ExpectPlayed(ExpectResult(master), unacked);
  // 80 is acknowledged, 81's result waits for its ack, 999 was never leased here.
  master.Send(id, wire::Cancel{{80, 81, 999}});
  // Nothing comes of it: the next result is the next job's, played by the same runner.
  master.Send(id, after);
  ExpectPlayed(ExpectResult(master), after);
  // 81's kept result is still its outcome.
  master.Send(id, unacked);
  ExpectPlayed(ExpectResult(master), unacked);
  const auto deadline = std::chrono::steady_clock::now() + milliseconds(300);
  while (std::chrono::steady_clock::now() < deadline) {
    const std::optional<FromWorker> got = master.Receive(milliseconds(100));
    if (got) {
      EXPECT_EQ(wire::TypeName(got->message), "heartbeat") << wire::Encode(got->message);
    }
  }
  EXPECT_TRUE(worker_->Running());
  const std::string log = worker_->Log();
  EXPECT_NE(log.find("cancel of 3 jobs not held here, ignored: 80 81 999"), std::string::npos)
      << log;
  EXPECT_EQ(log.find("the master cancelled"), std::string::npos) << log;
}

// Real games against the fakes of tests/fakes (tests/rcss): the processes of a cancelled game.
class WorkerRcssCancelTest : public WorkerTest {
 protected:
  void SetUp() override {
    WorkerTest::SetUp();
    tag_ = testing::UniqueTag();
    doc_ = testing::FakeRcssConfig(dir_.path(), tag_);
    // A game that only a cancel (or game_s) ends: the server stops mid-match.
    doc_["rcss"]["server"]["env"]["FAKE_RCSS_FAULT"] = "hang";
    doc_["rcss"]["timeouts"]["game_s"] = 120;
  }

  void TearDown() override {
    if (worker_ && worker_->Running()) {
      worker_->Signal(SIGTERM);  // --on-term abandon: it cancels what it still plays
      worker_->Wait(milliseconds(20000));
    }
    WorkerTest::TearDown();
    const std::vector<std::string> left = testing::ProcessesTagged(tag_);
    EXPECT_TRUE(left.empty()) << left.size() << " game processes left, e.g. " << left.front();
    for (const ProcessEntry& process : ListProcesses()) {  // so that a failure leaves none
      const auto test_tag = process.env.find("DCA_TEST_TAG");
      if (test_tag != process.env.end() && test_tag->second == tag_) {
        kill(process.pid, SIGKILL);
      }
    }
  }

  void StartRcssWorker(const std::string& endpoint, int slots) {
    StartWorker(endpoint, {"--slots", std::to_string(slots), "--on-term", "abandon"});
  }

  wire::Welcome RcssWelcome() {
    rcss_config_ = ParseConfig(doc_, dir_.path());
    const nlohmann::json runner = {
        {"kind", "rcss"}, {"cores_per_game", 1.0}, {"config", rcss_config_.effective}};
    return wire::Welcome{wire::kProtocolVersion, "rcss-test", runner, 100, 50};
  }

  wire::Job RcssJob(int64_t id, int game) const {
    return testing::InitialDesignJob(rcss_config_, id, game, "lease" + std::to_string(id));
  }

  // True once the game of `job` runs with its server and both teams.
  bool GameUnderWay(const wire::Job& job) const {
    const auto games = GamesBySeed(tag_);
    const auto game = games.find(job.match.seed);
    return game != games.end() && game->second.size() >= 3;
  }

  testing::TempDir dir_;
  std::string tag_;
  nlohmann::json doc_;
  Config rcss_config_;
};

TEST_F(WorkerRcssCancelTest, CancelEndsOneGameWithAllItsProcessesAndLeavesTheOtherPlaying) {
  // Teams of the opponent that stop answering and ignore SIGTERM: only SIGKILL ends them.
  for (const char* arg : {"--fault", "hang", "--at", "5"}) {
    doc_["rcss"]["opponents"]["Opp"]["command"].push_back(arg);
  }
  FakeMaster master;
  StartRcssWorker(master.endpoint(), 2);
  const std::string id = Handshake(master, RcssWelcome(), 2);
  master.KeepAlive(id);
  const wire::Job cancelled = RcssJob(90, 0), kept = RcssJob(91, 1);
  master.Send(id, cancelled);
  master.Send(id, kept);
  ASSERT_TRUE(testing::WaitFor([&] { return GameUnderWay(cancelled) && GameUnderWay(kept); },
                               std::chrono::seconds(20)))
      << testing::ProcessesTagged(tag_).size() << " game processes";
  const std::set<pid_t> kept_processes = GamesBySeed(tag_).at(kept.match.seed);

  master.Send(id, wire::Cancel{{90}});
  // Well within the 120 s the game could last.
  const wire::Result result = ExpectResult(master, milliseconds(20000));
  EXPECT_EQ(result.job, 90);
  ASSERT_TRUE(result.failure.has_value()) << wire::Encode(result);
  EXPECT_EQ(result.failure->kind, "cancelled");
  // Its result comes once every process of the game is gone; the other game is untouched.
  const auto games = GamesBySeed(tag_);
  EXPECT_FALSE(games.contains(cancelled.match.seed));
  ASSERT_TRUE(games.contains(kept.match.seed));
  EXPECT_EQ(games.at(kept.match.seed), kept_processes);

  master.Send(id, wire::Cancel{{91}});
  const wire::Result second = ExpectResult(master, milliseconds(20000));
  EXPECT_EQ(second.job, 91);
  ASSERT_TRUE(second.failure.has_value()) << wire::Encode(second);
  EXPECT_EQ(second.failure->kind, "cancelled");
  // No game left: no process of any, and nothing the worker would still have to reap.
  EXPECT_TRUE(testing::ProcessesTagged(tag_).empty());
  EXPECT_TRUE(ChildrenOf(worker_->pid()).empty()) << ChildrenOf(worker_->pid()).front();
  EXPECT_TRUE(worker_->Running());
}

TEST_F(WorkerRcssCancelTest, CancelledGameLeavesNoProcessAndTheSlotPlaysTheNextGame) {
  // The server hangs in the first game only.
  doc_["rcss"]["server"]["env"]["FAKE_RCSS_MARKER"] = dir_.File("hung-once");
  FakeMaster master;
  StartRcssWorker(master.endpoint(), 1);
  const std::string id = Handshake(master, RcssWelcome(), 1);
  master.KeepAlive(id);
  const wire::Job hung = RcssJob(95, 0);
  master.Send(id, hung);
  ASSERT_TRUE(testing::WaitFor([&] { return GameUnderWay(hung); }, std::chrono::seconds(20)))
      << testing::ProcessesTagged(tag_).size() << " game processes";
  master.Send(id, wire::Cancel{{95}});
  const wire::Result cancelled = ExpectResult(master, milliseconds(20000));
  EXPECT_EQ(cancelled.job, 95);
  ASSERT_TRUE(cancelled.failure.has_value()) << wire::Encode(cancelled);
  EXPECT_EQ(cancelled.failure->kind, "cancelled");
  EXPECT_TRUE(testing::ProcessesTagged(tag_).empty());
  EXPECT_TRUE(ChildrenOf(worker_->pid()).empty()) << ChildrenOf(worker_->pid()).front();
  master.Send(id, wire::Ack{{95}});

  // The slot's next game, with a fresh runner (the cancelled one refuses every game).
  const wire::Job next = RcssJob(96, 1);
  master.Send(id, next);
  const wire::Result played = ExpectResult(master, milliseconds(30000));
  EXPECT_EQ(played.job, 96);
  ASSERT_TRUE(played.outcome.has_value()) << wire::Encode(played);
  EXPECT_EQ(played.outcome->goals_for, testing::FakeRightGoals(next.match.seed));  // right side
  EXPECT_EQ(played.outcome->goals_against, testing::FakeLeftGoals(next.match.seed));
  EXPECT_TRUE(testing::ProcessesTagged(tag_).empty());
}

TEST_F(WorkerTest, UnreadableKeysAreACommandLineError) {
  StartWorker("tcp://127.0.0.1:1", {"--keys", ::testing::TempDir()});
  EXPECT_EQ(worker_->Wait(kWait), 2);
  EXPECT_NE(worker_->Log().find("--keys"), std::string::npos);
}

TEST_F(WorkerTest, SigtermBeforeAnyMasterExitsAtOnce) {
  StartWorker("tcp://127.0.0.1:" + std::to_string(FakeMaster::FreePort()), {});
  // Signal only once it runs its loop: before it installs its handler, SIGTERM just kills it.
  const auto deadline = std::chrono::steady_clock::now() + kWait;
  while (worker_->Log().find("connecting to") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  worker_->Signal(SIGTERM);
  EXPECT_EQ(worker_->Wait(kWait), 0);
}

}  // namespace
}  // namespace dca
