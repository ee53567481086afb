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
            results.push_back(
                wire::Result{it->first, it->second.attempt, GameOutcome{1, 0, 0.0}, std::nullopt});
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
      held.emplace(job->job, *job);
      most_in_flight_ = std::max(most_in_flight_, static_cast<int>(held.size()));
    } else if (const auto* cancel = std::get_if<wire::Cancel>(&message)) {
      for (int64_t id : cancel->jobs) {
        if (auto it = held.find(id); it != held.end()) {
          cancelled_.insert(id);
          Send(wire::Result{id, it->second.attempt, std::nullopt,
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
  LoopbackBroker(int heartbeat_ms, int liveness)
      : store(RunStore::Open(dir.File("run.db"), RunStore::Mode::kReadWrite)),
        broker(context, Options(heartbeat_ms, liveness), store) {
    broker.Bind();
  }
  static BrokerOptions Options(int heartbeat_ms, int liveness) {
    BrokerOptions options;
    options.heartbeat_ms = heartbeat_ms;
    options.liveness = liveness;
    options.runner = {{"kind", "surrogate"}};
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
