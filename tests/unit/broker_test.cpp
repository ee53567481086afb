// The broker against scripted workers on a real ROUTER/DEALER pair and a real run database: its
// counts of connections, slots and leases as connections come and go, and its speculative
// games, which take idle slots only and carry over to the next Play, which adopts one if it asks
// for its job and cancels it otherwise.
#include "master/broker/broker.h"

#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;

MatchJob Game(int game_index) {
  MatchJob job;
  job.test = 0;
  job.opponent = 0;
  job.game_index = game_index;
  job.seed = 100 + static_cast<uint64_t>(game_index);
  job.design = DesignPoint({1, 2, 3});
  return job;
}

// A worker (by default with two slots and two jobs of prefetch) that finishes a game only when
// the test releases it, answers a cancel as dca-worker does and sends a heartbeat every 50 ms.
// With `batches` it says it reads batch frames and sends the results it has together in one.
class ScriptedWorker {
 public:
  ScriptedWorker(zmq::context_t& context, const std::string& endpoint, int slots = 2,
                 int prefetch = 2, std::string name = "scripted", bool batches = false)
      : socket_(context, zmq::socket_type::dealer),
        slots_(slots),
        prefetch_(prefetch),
        name_(std::move(name)),
        batches_(batches) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.connect(endpoint);
    thread_ = std::thread([this] { Serve(); });
  }
  ~ScriptedWorker() {
    done_ = true;
    thread_.join();
  }

  // Lets the game of this index end with a result.
  void Release(int game_index) {
    std::lock_guard lock(mutex_);
    released_.insert(game_index);
  }
  void SayBye() { bye_ = true; }
  // From now on every game it gets fails at once, as on a node without rcssserver.
  void FailEverything() { fail_ = true; }
  std::vector<int> Received() {
    std::lock_guard lock(mutex_);
    return received_;
  }
  std::set<int64_t> Cancelled() {
    std::lock_guard lock(mutex_);
    return cancelled_;
  }
  int MostInFlight() {
    std::lock_guard lock(mutex_);
    return most_in_flight_;
  }
  // The most messages one frame from the master held, and the frames that held an ack and a
  // job together.
  size_t LargestFrame() {
    std::lock_guard lock(mutex_);
    return largest_frame_;
  }
  int AcksWithJobs() {
    std::lock_guard lock(mutex_);
    return acks_with_jobs_;
  }

 private:
  void Send(const wire::Message& message) {
    const std::string frame = wire::Encode(message);
    socket_.send(zmq::buffer(frame), zmq::send_flags::none);
  }
  void SendResults(const std::vector<wire::Message>& results) {
    if (results.empty()) {
      return;
    }
    if (!batches_) {
      for (const wire::Message& result : results) {
        Send(result);
      }
      return;
    }
    const std::string frame = wire::EncodeFrame(results);
    socket_.send(zmq::buffer(frame), zmq::send_flags::none);
  }

  void Serve() {
    wire::Hello hello{wire::kProtocolVersion, name_, "localhost", 1, {"surrogate"}};
    hello.batches = batches_;
    Send(hello);
    std::map<int64_t, wire::Job> held;  // by job id
    auto last_heartbeat = std::chrono::steady_clock::now();
    while (!done_) {
      if (bye_.exchange(false)) {
        Send(wire::Bye{});
      }
      if (std::chrono::steady_clock::now() - last_heartbeat > 50ms) {
        Send(wire::Heartbeat{});
        last_heartbeat = std::chrono::steady_clock::now();
      }
      zmq::message_t frame;
      if (socket_.recv(frame, zmq::recv_flags::dontwait)) {
        const std::vector<wire::Message> messages = wire::DecodeFrame(frame.to_string_view());
        std::lock_guard lock(mutex_);
        largest_frame_ = std::max(largest_frame_, messages.size());
        bool ack = false;
        bool job = false;
        for (const wire::Message& message : messages) {
          ack |= std::holds_alternative<wire::Ack>(message);
          job |= std::holds_alternative<wire::Job>(message);
          Handle(message, held);
        }
        acks_with_jobs_ += ack && job;
        continue;
      }
      {
        std::lock_guard lock(mutex_);
        std::vector<wire::Message> results;
        for (auto it = held.begin(); it != held.end();) {
          if (released_.contains(it->second.match.game_index)) {
            results.push_back(wire::Result{it->first, it->second.attempt, it->second.lease,
                                           GameOutcome{1, 0, 0.0}, std::nullopt});
            it = held.erase(it);
          } else {
            ++it;
          }
        }
        SendResults(results);
      }
      std::this_thread::sleep_for(1ms);
    }
  }

  void Handle(const wire::Message& message, std::map<int64_t, wire::Job>& held) {
    if (std::holds_alternative<wire::Welcome>(message)) {
      Send(wire::Ready{slots_, prefetch_});
    } else if (const auto* job = std::get_if<wire::Job>(&message)) {
      received_.push_back(job->match.game_index);
      if (fail_) {
        Send(wire::Result{job->job, job->attempt, job->lease, std::nullopt,
                          wire::Failure{"server_failed_to_start", "rcssserver: not found"}});
        return;
      }
      held.emplace(job->job, *job);
      most_in_flight_ = std::max(most_in_flight_, static_cast<int>(held.size()));
    } else if (const auto* cancel = std::get_if<wire::Cancel>(&message)) {
      for (int64_t id : cancel->jobs) {
        if (auto it = held.find(id); it != held.end()) {
          cancelled_.insert(id);
          Send(wire::Result{id, it->second.attempt, it->second.lease, std::nullopt,
                            wire::Failure{"cancelled", "cancelled by the master"}});
          held.erase(it);
        }
      }
    }
  }

  zmq::socket_t socket_;
  const int slots_, prefetch_;
  const std::string name_;
  const bool batches_;
  std::atomic<bool> done_{false};
  std::atomic<bool> bye_{false};
  std::atomic<bool> fail_{false};
  std::mutex mutex_;
  std::set<int> released_;
  std::vector<int> received_;  // game indices, in the order their jobs came
  std::set<int64_t> cancelled_;
  int most_in_flight_ = 0;
  size_t largest_frame_ = 0;
  int acks_with_jobs_ = 0;
  std::thread thread_;
};

// A broker bound on loopback over a fresh run database.
struct LoopbackBroker {
  LoopbackBroker(int heartbeat_ms, int liveness, std::chrono::milliseconds drain = {})
      : store(RunStore::Open(dir.File("run.db"), RunStore::Mode::kReadWrite)),
        broker(context, Options(heartbeat_ms, liveness, drain), store) {
    broker.Bind();
  }
  static BrokerOptions Options(int heartbeat_ms, int liveness, std::chrono::milliseconds drain) {
    BrokerOptions options;
    options.insecure = true;  // plain TCP on loopback, the test's own workers
    options.heartbeat_ms = heartbeat_ms;
    options.liveness = liveness;
    options.runner = {{"kind", "surrogate"}};
    options.drain = drain;
    return options;
  }

  testing::TempDir dir;
  RunStore store;
  zmq::context_t context;
  Broker broker;
};

TEST(BrokerBookkeeping, ConnectionsSlotsAndLeasesAreCountedAsTheyComeAndGo) {
  LoopbackBroker loopback(100, 3);
  Broker& broker = loopback.broker;
  RunStore& store = loopback.store;
  zmq::context_t& context = loopback.context;
  std::vector<std::unique_ptr<ScriptedWorker>> workers;
  for (int slots = 1; slots <= 3; ++slots) {
    workers.push_back(std::make_unique<ScriptedWorker>(context, broker.endpoint(), slots, 0,
                                                       "w" + std::to_string(slots)));
  }
  broker.Idle(300ms);  // hello, welcome, ready
  EXPECT_EQ(broker.stats().workers, 3);
  EXPECT_EQ(broker.stats().slots, 6);
  EXPECT_EQ(broker.stats().busy, 0);

  // Twelve games for six slots; the workers hold them until the first progress report, which
  // comes while every slot has a game.
  std::vector<MatchJob> games;
  for (int g = 0; g < 12; ++g) {
    games.push_back(Game(g));
  }
  std::vector<BrokerStats> seen;
  const std::atomic<bool> stop{false};
  std::vector<JobRecord> done = broker.Play(store.EnsureJobs(games), {}, stop,
                                            [&](const BrokerStats& stats, int64_t, int64_t) {
                                              seen.push_back(stats);
                                              for (auto& worker : workers) {
                                                for (int g = 0; g < 12; ++g) {
                                                  worker->Release(g);
                                                }
                                              }
                                            });
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front().busy, 6) << "every slot has a game while games are queued";
  EXPECT_EQ(seen.front().slots, 6);
  EXPECT_TRUE(
      std::all_of(done.begin(), done.end(), [](const JobRecord& j) { return j.state == "done"; }));
  EXPECT_EQ(broker.stats().busy, 0);
  for (size_t w = 0; w < workers.size(); ++w) {
    EXPECT_GE(workers[w]->Received().size(), 1u) << "every worker gets work";
    EXPECT_LE(workers[w]->MostInFlight(), static_cast<int>(w) + 1) << "never beyond its slots";
  }

  // The 3-slot worker says bye: its slots no longer count, the connection still does.
  workers[2]->SayBye();
  broker.Idle(200ms);
  EXPECT_EQ(broker.stats().workers, 3);
  EXPECT_EQ(broker.stats().slots, 3);
  // The 1-slot worker falls silent: after liveness x heartbeat_ms it is gone.
  workers[0].reset();
  broker.Idle(600ms);
  EXPECT_EQ(broker.stats().workers, 2);
  EXPECT_EQ(broker.stats().slots, 2);
  EXPECT_EQ(broker.stats().busy, 0);
}

TEST(BrokerBatches, AWorkerThatReadsBatchesGetsAcksAndJobsTogetherAndOthersOneByOne) {
  LoopbackBroker loopback(100, 3);
  zmq::context_t& context = loopback.context;
  ScriptedWorker batching(context, loopback.broker.endpoint(), 4, 0, "batching", true);
  ScriptedWorker single(context, loopback.broker.endpoint(), 4, 0, "single", false);
  std::vector<MatchJob> games;
  for (int g = 0; g < 40; ++g) {
    games.push_back(Game(g));
    batching.Release(g);
    single.Release(g);
  }
  loopback.broker.Idle(300ms);  // hello, welcome, ready
  const std::atomic<bool> stop{false};
  const std::vector<JobRecord> done =
      loopback.broker.Play(loopback.store.EnsureJobs(games), {}, stop, nullptr);
  EXPECT_TRUE(
      std::all_of(done.begin(), done.end(), [](const JobRecord& j) { return j.state == "done"; }));
  EXPECT_EQ(loopback.broker.stats().results, 40) << "every result of a batch counts";
  EXPECT_EQ(loopback.broker.stats().malformed, 0);
  EXPECT_GE(batching.Received().size(), 4u);
  EXPECT_GE(single.Received().size(), 4u);
  // The first round leases all four slots at once, so they come in one frame; an answer to
  // results carries their ack and the next jobs together.
  EXPECT_GE(batching.LargestFrame(), 4u);
  EXPECT_GE(batching.AcksWithJobs(), 1);
  EXPECT_EQ(single.LargestFrame(), 1u) << "a worker that did not say it reads batches gets none";
  EXPECT_LE(batching.MostInFlight(), 4);
}

TEST(BrokerSpeculation, IdleSlotsOnlyThenAdoptedIfAskedForAndCancelledIfNot) {
  LoopbackBroker loopback(200, 5);
  Broker& broker = loopback.broker;
  RunStore& store = loopback.store;
  zmq::context_t& context = loopback.context;
  ScriptedWorker worker(context, broker.endpoint());
  const std::atomic<bool> stop{false};

  // Releases `game` once the worker holds `other` too, so that one is surely running when the
  // Play that waits for `game` ends.
  auto release_once_out = [&](int game, int other) {
    return std::thread([&worker, game, other] {
      for (;;) {
        const std::vector<int> received = worker.Received();
        if (std::find(received.begin(), received.end(), other) != received.end()) {
          break;
        }
        std::this_thread::sleep_for(1ms);
      }
      worker.Release(game);
    });
  };
  auto count = [&](int game) {
    const std::vector<int> received = worker.Received();
    return std::count(received.begin(), received.end(), game);
  };

  // Play 1 asks for game 0; games 1, 2 and 3 are speculative, likeliest first.
  std::thread release = release_once_out(0, 1);
  std::vector<JobRecord> first =
      broker.Play(store.EnsureJobs({Game(0)}), {Game(1), Game(2), Game(3)}, stop, {});
  release.join();
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].state, "done");
  ASSERT_GE(worker.Received().size(), 2u);
  EXPECT_EQ(worker.Received()[0], 0) << "the game asked for goes first";
  EXPECT_EQ(worker.Received()[1], 1) << "then the likeliest speculative one";
  // Two slots: a speculative game never takes the prefetch credit.
  EXPECT_LE(worker.MostInFlight(), 2);

  // Play 2 asks for game 1, which is running: adopted, not leased again. Game 2, speculative
  // again, is out (or goes out) and still runs when game 1 ends.
  release = release_once_out(1, 2);
  std::vector<JobRecord> second =
      broker.Play(store.EnsureJobs({Game(1)}), {Game(2), Game(3)}, stop, {});
  release.join();
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].state, "done");
  EXPECT_EQ(second[0].attempts, 1) << "game 1 was leased again instead of adopted";
  EXPECT_EQ(count(1), 1);
  EXPECT_EQ(count(2), 1);

  // Play 3 asks for game 4 only: game 2 (and game 3, if it went out) is cancelled.
  worker.Release(4);
  std::vector<JobRecord> third = broker.Play(store.EnsureJobs({Game(4)}), {}, stop, {});
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].state, "done");
  broker.StopWorkers("the test is over", 1s);
  EXPECT_GE(broker.stats().speculative, 2);

  // The worker was told, and the leases ended so; a speculative game never leased is not in the
  // store at all.
  const std::set<int> cancelled = count(3) ? std::set<int>{2, 3} : std::set<int>{2};
  EXPECT_EQ(worker.Cancelled().size(), cancelled.size());
  std::set<int> stored_cancelled;
  for (const JobRecord& job : store.LoadJobs({})) {
    if (job.match.game_index == 2 || job.match.game_index == 3) {
      stored_cancelled.insert(job.match.game_index);
      EXPECT_EQ(job.state, "queued") << "game " << job.match.game_index;
      EXPECT_EQ(job.attempts, 1) << "game " << job.match.game_index;
      EXPECT_EQ(job.failures, 0) << "a cancel is not the job's failure";
    }
  }
  EXPECT_EQ(stored_cancelled, cancelled);
  const std::map<std::string, int64_t> ended = store.CountFailedAttempts();
  EXPECT_EQ(ended.contains("cancelled") ? ended.at("cancelled") : 0,
            static_cast<int64_t>(cancelled.size()));
  EXPECT_EQ(broker.stats().cancelled, static_cast<int64_t>(cancelled.size()));
}

}  // namespace
}  // namespace dca

namespace dca {
namespace {

std::vector<MatchJob> Games(int count) {
  std::vector<MatchJob> games;
  for (int g = 0; g < count; ++g) {
    games.push_back(Game(g));
  }
  return games;
}

// A peer with a valid connection (and, with keys, a valid key) that knows the job ids and the
// name of the worker holding them, but not the leases' tokens.
TEST(BrokerLeases, AResultWithoutItsLeaseTokenIsDroppedWhateverNameItGives) {
  LoopbackBroker loopback(100, 20);
  ScriptedWorker worker(loopback.context, loopback.broker.endpoint(), 2, 0, "w1");
  std::atomic<int> acks_to_forger{0};
  std::thread forger([&] {
    zmq::socket_t socket(loopback.context, zmq::socket_type::dealer);
    socket.set(zmq::sockopt::linger, 0);
    socket.connect(loopback.broker.endpoint());
    auto send = [&](const wire::Message& m) {
      socket.send(zmq::buffer(wire::Encode(m)), zmq::send_flags::none);
    };
    send(wire::Hello{wire::kProtocolVersion, "w1", "localhost", 1, {"surrogate"}});
    testing::WaitFor([&] { return worker.Received().size() >= 2; }, 10s);
    for (int64_t job : {1, 2}) {
      for (const std::string& lease : {std::string(32, '0'), std::string("guess")}) {
        send(wire::Result{job, 1, lease, GameOutcome{16, 0, 1.0}, std::nullopt});
      }
    }
    const auto until = std::chrono::steady_clock::now() + 500ms;
    while (std::chrono::steady_clock::now() < until) {
      zmq::message_t frame;
      if (socket.recv(frame, zmq::recv_flags::dontwait)) {
        for (const wire::Message& m : wire::DecodeFrame(frame.to_string_view())) {
          acks_to_forger += std::holds_alternative<wire::Ack>(m);
        }
      }
      std::this_thread::sleep_for(5ms);
    }
    worker.Release(0);
    worker.Release(1);
  });
  const std::atomic<bool> stop{false};
  const std::vector<JobRecord> done =
      loopback.broker.Play(loopback.store.EnsureJobs(Games(2)), {}, stop, nullptr);
  forger.join();
  for (const JobRecord& job : done) {
    ASSERT_TRUE(job.outcome) << "job " << job.id;
    EXPECT_EQ(job.outcome->goals_for, 1) << "the lease holder's result, not the forged 16-0";
  }
  EXPECT_EQ(loopback.broker.stats().forged, 4);
  EXPECT_EQ(loopback.broker.stats().results, 2);
  EXPECT_EQ(acks_to_forger.load(), 0) << "a forged result is not acknowledged";
  for (const JobRecord& job : loopback.store.LoadJobs({})) {
    EXPECT_EQ(job.attempts, 1);
    EXPECT_EQ(job.lease_tokens.at(1).size(), 32u) << "the token is kept with the lease";
  }
}

TEST(BrokerLeases, TokensAreFreshForEveryLease) {
  LoopbackBroker loopback(100, 20);
  ScriptedWorker worker(loopback.context, loopback.broker.endpoint(), 4, 0, "w1");
  for (int g = 0; g < 64; ++g) {
    worker.Release(g);
  }
  const std::atomic<bool> stop{false};
  loopback.broker.Play(loopback.store.EnsureJobs(Games(64)), {}, stop, nullptr);
  std::set<std::string> tokens;
  for (const JobRecord& job : loopback.store.LoadJobs({})) {
    for (const auto& [attempt, token] : job.lease_tokens) {
      EXPECT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos) << token;
      tokens.insert(token);
    }
  }
  EXPECT_EQ(tokens.size(), 64u);
}

// With a drain, a stop leases nothing more and waits for the games in progress; without one it
// stops at once.
TEST(BrokerDrain, AStopLeasesNothingMoreAndWaitsForTheGamesInProgress) {
  LoopbackBroker loopback(100, 20, 1500ms);
  ScriptedWorker worker(loopback.context, loopback.broker.endpoint(), 2, 0, "w1");
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    testing::WaitFor([&] { return worker.Received().size() >= 2; }, 10s);
    stop = true;
    std::this_thread::sleep_for(300ms);
    worker.Release(0);  // ends within the drain; game 1 never does
  });
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(loopback.broker.Play(loopback.store.EnsureJobs(Games(6)), {}, stop, nullptr),
               Interrupted);
  const auto took = std::chrono::steady_clock::now() - start;
  stopper.join();
  EXPECT_EQ(worker.Received(), (std::vector<int>{0, 1})) << "nothing leased after the stop";
  EXPECT_EQ(loopback.store.CountJobs("done"), 1) << "the game that ended in the drain is stored";
  EXPECT_GE(took, 1500ms) << "the drain waited for the game still in progress";
  EXPECT_LT(took, 10s);
}

TEST(BrokerDrain, WithoutADrainAStopEndsAtOnce) {
  LoopbackBroker loopback(100, 20);
  ScriptedWorker worker(loopback.context, loopback.broker.endpoint(), 2, 0, "w1");
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    testing::WaitFor([&] { return worker.Received().size() >= 2; }, 10s);
    stop = true;
  });
  EXPECT_THROW(loopback.broker.Play(loopback.store.EnsureJobs(Games(6)), {}, stop, nullptr),
               Interrupted);
  stopper.join();
  EXPECT_EQ(loopback.store.CountJobs("done"), 0);
}

// A worker whose every game fails while the others' succeed: quarantined, its failures cost no
// job more than one attempt, no job fails, and it stays quarantined when it comes back until the
// user releases it.
TEST(BrokerQuarantine, AWorkerWhoseGamesAllFailIsQuarantinedAndCostsNoJobMoreThanOneAttempt) {
  LoopbackBroker loopback(100, 20);
  Broker& broker = loopback.broker;
  RunStore& store = loopback.store;
  auto bad = std::make_unique<ScriptedWorker>(loopback.context, broker.endpoint(), 2, 0, "bad");
  bad->FailEverything();
  ScriptedWorker good1(loopback.context, broker.endpoint(), 2, 0, "good1");
  ScriptedWorker good2(loopback.context, broker.endpoint(), 2, 0, "good2");
  broker.Idle(300ms);
  for (int g = 0; g < 40; ++g) {
    good1.Release(g);
    good2.Release(g);
  }
  const std::atomic<bool> stop{false};
  const std::vector<JobRecord> done = broker.Play(store.EnsureJobs(Games(40)), {}, stop, nullptr);
  EXPECT_TRUE(std::all_of(done.begin(), done.end(), [](const JobRecord& j) {
    return j.state == "done";
  })) << "no job failed";
  EXPECT_EQ(broker.stats().quarantined, 1);
  const std::vector<WorkerRecord> workers = store.LoadWorkers();
  ASSERT_EQ(workers.size(), 3u);
  EXPECT_EQ(workers[0].worker, "bad");
  EXPECT_TRUE(workers[0].quarantined());
  EXPECT_NE(workers[0].quarantine_reason.find("server_failed_to_start: rcssserver: not found"),
            std::string::npos)
      << workers[0].quarantine_reason;
  EXPECT_FALSE(workers[1].quarantined());
  EXPECT_FALSE(workers[2].quarantined());
  for (const JobRecord& job : store.LoadJobs({})) {
    EXPECT_LE(job.failures, 1) << "job " << job.id << ": a bad worker costs a job one attempt";
    EXPECT_NE(job.worker, "bad");
  }
  const size_t played_by_bad = bad->Received().size();
  EXPECT_LT(played_by_bad, 40u);

  // It comes back under the same name: welcomed, but no games.
  bad = std::make_unique<ScriptedWorker>(loopback.context, broker.endpoint(), 2, 0, "bad");
  broker.Idle(300ms);
  for (int g = 40; g < 60; ++g) {
    good1.Release(g);
    good2.Release(g);
    bad->Release(g);
  }
  std::vector<MatchJob> more;
  for (int g = 40; g < 60; ++g) {
    more.push_back(Game(g));
  }
  broker.Play(store.EnsureJobs(more), {}, stop, nullptr);
  EXPECT_TRUE(bad->Received().empty()) << "a quarantined worker that reconnects gets no games";
  EXPECT_EQ(broker.stats().slots, 4) << "its slots are not the run's";

  // The user releases it (dca-master release, beside the running master): games again.
  RunStore side = RunStore::Open(store.path(), RunStore::Mode::kSideWrite);
  EXPECT_TRUE(side.ReleaseWorker("bad"));
  EXPECT_FALSE(side.ReleaseWorker("bad")) << "nothing left to release";
  broker.Idle(2500ms);
  EXPECT_EQ(broker.stats().quarantined, 0);
  EXPECT_EQ(broker.stats().slots, 6);
  std::vector<MatchJob> last;
  for (int g = 60; g < 80; ++g) {
    last.push_back(Game(g));
    good1.Release(g);
    good2.Release(g);
    bad->Release(g);
  }
  broker.Play(store.EnsureJobs(last), {}, stop, nullptr);
  EXPECT_FALSE(bad->Received().empty()) << "a released worker gets games again";
}

// When every worker fails alike, the run's games are at fault (a config, an opponent), not a
// node: nobody is quarantined and the jobs fail as they always did.
TEST(BrokerQuarantine, NobodyIsQuarantinedWhenEveryWorkerFails) {
  LoopbackBroker loopback(100, 20);
  Broker& broker = loopback.broker;
  ScriptedWorker a(loopback.context, broker.endpoint(), 2, 0, "a");
  ScriptedWorker b(loopback.context, broker.endpoint(), 2, 0, "b");
  a.FailEverything();
  b.FailEverything();
  broker.Idle(300ms);
  const std::atomic<bool> stop{false};
  EXPECT_THROW(broker.Play(loopback.store.EnsureJobs(Games(4)), {}, stop, nullptr), BrokerError);
  EXPECT_EQ(broker.stats().quarantined, 0);
  EXPECT_EQ(loopback.store.CountJobs("failed"), 4);
}

}  // namespace
}  // namespace dca

namespace dca {
namespace {

// Workers that die holding a job are the normal weather of a cluster, not the job's failure: a
// game lost with three workers in a row goes back to the queue every time and is played by the
// fourth, its losses in the books and none of its attempts counted against it.
TEST(BrokerLeases, AJobLostOnThreeWorkersInARowIsRequeuedNotFailed) {
  LoopbackBroker loopback(100, 3);
  Broker& broker = loopback.broker;
  RunStore& store = loopback.store;
  std::atomic<bool> stop{false};
  std::atomic<bool> played{false};
  // Each of three workers takes the game and dies with it; a fourth one plays it.
  std::thread cluster([&] {
    for (int life = 1; life <= 3 && !played; ++life) {
      auto doomed = std::make_unique<ScriptedWorker>(loopback.context, broker.endpoint(), 1, 0,
                                                     "doomed" + std::to_string(life));
      ASSERT_TRUE(testing::WaitFor([&] { return !doomed->Received().empty(); }, 10s));
      doomed.reset();                      // silent from now on: it died
      std::this_thread::sleep_for(500ms);  // more than liveness x heartbeat_ms
    }
    ScriptedWorker survivor(loopback.context, broker.endpoint(), 1, 0, "survivor");
    survivor.Release(0);
    testing::WaitFor([&] { return played.load(); }, 20s);
  });
  const std::vector<JobRecord> done = broker.Play(store.EnsureJobs(Games(1)), {}, stop, nullptr);
  played = true;
  cluster.join();
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0].state, "done");
  EXPECT_EQ(broker.stats().lost_leases, 3);
  const JobRecord stored = store.LoadJobs({}).at(0);
  EXPECT_EQ(stored.state, "done");
  EXPECT_EQ(stored.worker, "survivor");
  EXPECT_EQ(stored.failures, 0) << "a lost lease never counts against the job";
  ASSERT_EQ(stored.losses.size(), 3u);
  for (int life = 1; life <= 3; ++life) {
    EXPECT_EQ(stored.losses[static_cast<size_t>(life - 1)].worker, "doomed" + std::to_string(life));
  }
  EXPECT_EQ(stored.leases_after_first_loss, 3) << "two more losses and the survivor's result";
}

}  // namespace
}  // namespace dca
