// The slot threads: N threads take jobs from a queue and play them, one game per thread at a
// time. Each result comes back as an encoded wire::Result frame on results(), a PULL socket the
// owner polls alongside its connection to the master.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <zmq.hpp>

#include "common/wire/messages.h"
#include "worker/runner_factory.h"

namespace dca::worker {

class SlotPool {
 public:
  using JobKey = std::pair<int64_t, int>;  // job id, attempt

  // Binds the results socket and starts `slots` threads. Only the constructing thread may use
  // results().
  SlotPool(zmq::context_t& context, int slots);
  // Drops jobs not yet started and waits for the games in progress to end.
  ~SlotPool();
  SlotPool(const SlotPool&) = delete;
  SlotPool& operator=(const SlotPool&) = delete;

  int slots() const { return static_cast<int>(threads_.size()); }

  // Queues a job; the next free thread plays it with a runner from `factory`. A runner that
  // throws GameFailure gives a failure {kind: its kind, detail: what()}; any other exception
  // a failure {kind "runner_error", detail what()}.
  void Submit(wire::Job job, std::shared_ptr<const RunnerFactory> factory);

  // Removes and returns the jobs no thread has started yet.
  std::vector<wire::Job> TakeQueued();
  // Cancels the games in progress (MatchRunner::Cancel) and every later one: each reports a
  // failure of kind "abandoned" once its processes are gone. Returns how many were running.
  // For a worker that stops: the pool plays nothing more.
  int CancelGames();

  // What CancelJobs found of the jobs it was given; a job it did not find is in neither.
  struct Cancellation {
    // Jobs taken out of the queue unplayed, each as its result: failure {kind "cancelled"}.
    // They never come on results(), so the caller reports them.
    std::vector<wire::Result> dequeued;
    // Jobs a thread had taken (playing, or about to start): each game ends as soon as it can
    // end cleanly, and its one result, failure {kind "cancelled"}, comes on results() once
    // every process of the game is gone.
    std::vector<JobKey> ending;
  };
  // Drops single jobs, each a (job id, attempt) given to Submit, while the pool goes on
  // playing the others: for leases the master no longer wants. Their kind is "cancelled", not
  // "abandoned", because the master re-queues abandoned jobs. A job whose result is already on
  // its way to results() is not found and its result stands: a game that ended is worth
  // keeping. A found job's result is "cancelled" even if its game ends with an outcome
  // meanwhile, so that the caller can count on what each one gives; a job found again (still
  // ending) gets no second result. The slot of a cancelled game discards its runner (Cancel
  // made it refuse every later game) and makes a fresh one from the factory for its next job.
  // Safe from any thread.
  Cancellation CancelJobs(const std::vector<JobKey>& jobs);

  zmq::socket_t& results() { return results_; }

 private:
  struct Task {
    wire::Job job;
    std::shared_ptr<const RunnerFactory> factory;
  };

  // What a thread is doing, guarded by mutex_.
  struct Slot {
    std::optional<JobKey> job;      // taken from the queue and not yet reported
    MatchRunner* runner = nullptr;  // playing job's game; null before it starts
    bool cancelled = false;         // CancelJobs named the job: its result is "cancelled"
  };

  void Serve(int index);

  zmq::context_t& context_;
  std::string endpoint_;  // inproc address of results_, unique per pool
  zmq::socket_t results_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Task> queue_;
  bool stopping_ = false;
  bool cancelling_ = false;
  std::vector<Slot> slots_;  // per thread
  std::vector<std::thread> threads_;
};

}  // namespace dca::worker
