#include "worker/slot_pool.h"

#include <atomic>
#include <exception>

#include <spdlog/spdlog.h>

#include "common/process/game_failure.h"
#include "worker/signals.h"

namespace dca::worker {

namespace {

std::string UniqueEndpoint() {
  static std::atomic<int> next{0};
  return "inproc://dca-worker-results-" + std::to_string(next.fetch_add(1));
}

// Plays one job; never throws.
wire::Result Play(MatchRunner& runner, const wire::Job& job) {
  wire::Result result = wire::ResultFor(job);
  try {
    MatchJob match = job.match;
    match.id = job.job;  // the process kind's request names it
    result.outcome = runner.Play(match);
  } catch (const GameFailure& e) {
    result.failure = wire::Failure{e.kind(), e.what()};  // its class, for the master's policy
  } catch (const std::exception& e) {
    result.failure = wire::Failure{"runner_error", e.what()};
  } catch (...) {
    result.failure = wire::Failure{"runner_error", "unknown exception"};
  }
  return result;
}

wire::Result CancelledResult(const wire::Job& job) {
  wire::Result result = wire::ResultFor(job);
  result.failure = wire::Failure{failure::kCancelled, "cancelled by the master"};
  return result;
}

}  // namespace

SlotPool::SlotPool(zmq::context_t& context, int slots)
    : context_(context), endpoint_(UniqueEndpoint()), results_(context, zmq::socket_type::pull) {
  // Results must never be dropped or block a slot thread: no high-water mark. At most one
  // result per job received is ever in flight.
  results_.set(zmq::sockopt::rcvhwm, 0);
  results_.set(zmq::sockopt::linger, 0);
  results_.bind(endpoint_);
  slots_.assign(static_cast<size_t>(slots), Slot{});
  threads_.reserve(static_cast<size_t>(slots));
  for (int i = 0; i < slots; ++i) {
    threads_.emplace_back([this, i] { Serve(i); });
  }
}

SlotPool::~SlotPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    queue_.clear();
  }
  wake_.notify_all();
  for (std::thread& thread : threads_) {
    thread.join();
  }
}

void SlotPool::Submit(wire::Job job, std::shared_ptr<const RunnerFactory> factory) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(Task{std::move(job), std::move(factory)});
  }
  wake_.notify_one();
}

std::vector<wire::Job> SlotPool::TakeQueued() {
  std::vector<wire::Job> jobs;
  std::lock_guard lock(mutex_);
  for (Task& task : queue_) {
    jobs.push_back(std::move(task.job));
  }
  queue_.clear();
  return jobs;
}

int SlotPool::CancelGames() {
  std::lock_guard lock(mutex_);
  cancelling_ = true;
  int running = 0;
  for (const Slot& slot : slots_) {
    if (slot.runner != nullptr) {
      slot.runner->Cancel();
      ++running;
    }
  }
  return running;
}

SlotPool::Cancellation SlotPool::CancelJobs(const std::vector<JobKey>& jobs) {
  Cancellation found;
  std::lock_guard lock(mutex_);
  for (const JobKey& key : jobs) {
    for (auto it = queue_.begin(); it != queue_.end();) {
      if (JobKey{it->job.job, it->job.attempt} == key) {
        found.dequeued.push_back(CancelledResult(it->job));
        it = queue_.erase(it);
      } else {
        ++it;
      }
    }
    for (Slot& slot : slots_) {
      if (slot.job != key) {
        continue;
      }
      // A slot still making its runner sees the flag before it starts the game.
      if (slot.runner != nullptr && !slot.cancelled) {
        slot.runner->Cancel();
      }
      slot.cancelled = true;
      found.ending.push_back(key);
    }
  }
  return found;
}

void SlotPool::Serve(int index) {
  BlockStopSignalsInThisThread();  // signals belong to the main thread's loop
  zmq::socket_t push(context_, zmq::socket_type::push);
  push.set(zmq::sockopt::sndhwm, 0);
  push.set(zmq::sockopt::linger, 0);
  push.connect(endpoint_);
  Slot& slot = slots_[static_cast<size_t>(index)];
  // A runner is reused while jobs come with the same factory (the same run) and none of its
  // games was cancelled.
  std::shared_ptr<const RunnerFactory> factory;
  std::unique_ptr<MatchRunner> runner;
  while (true) {
    Task task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) {
        return;
      }
      task = std::move(queue_.front());
      queue_.pop_front();
      // From here until its result is sent, CancelJobs finds the job in this slot.
      slot = Slot{JobKey{task.job.job, task.job.attempt}, nullptr, false};
    }
    wire::Result result;
    try {
      if (task.factory != factory || !runner) {
        runner = task.factory->NewRunner(index);
        factory = task.factory;
      }
      bool play = false;
      {
        std::lock_guard lock(mutex_);
        if (!slot.cancelled) {
          if (cancelling_) {
            runner->Cancel();
          }
          slot.runner = runner.get();
          play = true;
        }
      }
      if (play) {
        result = Play(*runner, task.job);
      }
    } catch (const std::exception& e) {
      runner.reset();
      factory.reset();
      result = wire::ResultFor(task.job);
      result.failure = wire::Failure{"runner_error", e.what()};
    }
    {
      std::lock_guard lock(mutex_);
      if (slot.cancelled) {
        result = CancelledResult(task.job);
        if (slot.runner != nullptr) {
          runner.reset();  // it was cancelled: it would refuse every later game
        }
      }
      slot = Slot{};
    }
    spdlog::debug("slot {}: job {} attempt {} done", index, task.job.job, task.job.attempt);
    const std::string frame = wire::Encode(result);
    (void)push.send(zmq::buffer(frame), zmq::send_flags::none);  // no high-water mark: never waits
  }
}

}  // namespace dca::worker
