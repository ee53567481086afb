// The slot threads: N threads take jobs from a queue and play them, one game per thread at a
// time. Each result comes back as an encoded wire::Result frame on results(), a PULL socket the
// owner polls alongside its connection to the master.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>

#include "common/wire/messages.h"
#include "worker/runner_factory.h"

namespace dca::worker {

class SlotPool {
 public:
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
  int CancelGames();

  zmq::socket_t& results() { return results_; }

 private:
  struct Task {
    wire::Job job;
    std::shared_ptr<const RunnerFactory> factory;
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
  std::vector<MatchRunner*> playing_;  // per thread: the runner of its game in progress, or null
  std::vector<std::thread> threads_;
};

}  // namespace dca::worker
