#include "worker/session.h"

#include <algorithm>
#include <cerrno>
#include <vector>

#include <spdlog/fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "common/process/game_failure.h"
#include "worker/cores.h"
#include "worker/eintr.h"
#include "worker/signals.h"

namespace dca::worker {

namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr seconds kMaxBackoff{30};
constexpr seconds kProgressEvery{10};
constexpr seconds kAckWait{10};  // how long a finishing worker waits for its last acks
constexpr milliseconds kExitLinger{1000};

wire::Result Abandoned(const wire::Job& job) {
  wire::Result result = wire::ResultFor(job);
  result.failure = wire::Failure{"abandoned", "worker stopping"};
  return result;
}

milliseconds Millis(Clock::duration d) {
  return std::chrono::ceil<milliseconds>(d);
}

}  // namespace

Session::Session(WorkerOptions options, std::optional<transport::ClientKeys> keys, std::string host,
                 int64_t pid)
    : options_(std::move(options)),
      keys_(std::move(keys)),
      name_(options_.name.empty() ? host + ":" + std::to_string(pid) : options_.name),
      host_(std::move(host)),
      pid_(pid),
      last_log_(Clock::now()),
      unreached_since_(Clock::now()) {}

Session::~Session() {
  // Games in progress end before the sockets and the context go.
  pool_.reset();
  connection_.reset();
}

int Session::Run() {
  Connect();
  while (!exit_code_) {
    Step();
  }
  if (connection_) {
    connection_->Flush();
  }
  if (link_ == Link::kWelcomed && *exit_code_ == 0) {
    connection_->SetLinger(kExitLinger);  // let bye and the last results out
  }
  LogProgress(Clock::now(), true);
  return *exit_code_;
}

void Session::Step() {
  CheckSignals();
  Clock::time_point now = Clock::now();
  if (!connection_ && now >= reconnect_at_) {
    Connect();
  }
  if (connection_ && now - connection_->last_heard() >= Silence()) {
    Disconnect(now);
  }
  CheckReached(now);
  if (exit_code_) {
    return;
  }
  if (link_ == Link::kWelcomed && now - connection_->last_sent() >= milliseconds(heartbeat_ms_)) {
    Send(wire::Heartbeat{});
  }
  LogProgress(now, false);
  CheckExit(now);
  if (exit_code_) {
    return;
  }

  // What the last step's results, jobs and acks asked for leaves together, before the wait.
  if (connection_) {
    connection_->Flush();
  }
  std::vector<zmq_pollitem_t> items;
  if (pool_) {
    items.push_back({pool_->results().handle(), 0, ZMQ_POLLIN, 0});
  }
  if (connection_) {
    items.push_back({connection_->socket().handle(), 0, ZMQ_POLLIN, 0});
  }
  try {
    zmq::poll(items, PollTimeout(now));
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR) {
      throw;
    }
    return;  // a signal: the next step looks at it
  }

  if (pool_) {
    zmq::message_t frame;
    while (RetryOnSignal([&] { return pool_->results().recv(frame, zmq::recv_flags::dontwait); })) {
      // The pool encoded this frame itself; failing to decode it would be a bug here.
      OnPoolResult(std::get<wire::Result>(wire::Decode(frame.to_string_view())));
    }
  }
  while (connection_ && !exit_code_) {
    const std::optional<Connection::Received> received = connection_->TryReceive();
    if (!received) {
      break;
    }
    OnFrame(*received);
  }
}

void Session::Connect() {
  try {
    connection_ = std::make_unique<Connection>(context_, options_.endpoint, keys_);
  } catch (const std::invalid_argument& e) {
    if (!first_connect_done_) {
      throw;  // a bad --connect: tell the user at once
    }
    // Later, it can only be a name that does not resolve for now (DNS, /etc/hosts).
    spdlog::warn("{}; trying again in {} s", e.what(), backoff_.count());
    reconnect_at_ = Clock::now() + backoff_;
    backoff_ = std::min(backoff_ * 2, kMaxBackoff);
    return;
  }
  first_connect_done_ = true;
  link_ = Link::kHelloSent;
  credit_ = 0;
  bye_sent_ = false;
  spdlog::info("connecting to {} as {}{}", options_.endpoint, name_, keys_ ? " (CURVE)" : "");
  Send(wire::Hello{wire::kProtocolVersion, name_, host_, pid_, RunnerKinds(), true});
}

void Session::Disconnect(Clock::time_point now) {
  if (link_ == Link::kWelcomed) {
    spdlog::warn(
        "master silent for {} ms; new connection in {} s ({} games in progress, {} "
        "results unacknowledged)",
        Silence().count(), backoff_.count(), in_pool_.size(), unacknowledged_.size());
  } else {
    // With CURVE, a master that does not list this worker's key looks just like no master.
    spdlog::info("no answer from {} for {} ms; trying again in {} s{}", options_.endpoint,
                 Silence().count(), backoff_.count(),
                 keys_ ? " (is this worker's public key in the master's authorized_workers?)" : "");
  }
  if (link_ == Link::kWelcomed) {
    unreached_since_ = now;
  }
  connection_.reset();
  link_ = Link::kDown;
  reconnect_at_ = now + backoff_;
  backoff_ = std::min(backoff_ * 2, kMaxBackoff);
}

void Session::CheckReached(Clock::time_point now) {
  if (!unreached_since_ || options_.connect_timeout.count() == 0 ||
      now - *unreached_since_ < options_.connect_timeout) {
    return;
  }
  // A wrong address, a firewall or a route that does not exist all look the same to ZeroMQ:
  // silence. Name what was tried, so that a job's log says which node could not reach what.
  spdlog::error(
      "cannot reach the master at {} from {}: no answer in {} s (--connect-timeout-s){}",
      DescribeEndpoint(options_.endpoint), host_, options_.connect_timeout.count(),
      connections_ > 0 ? fmt::format("; it was lost after {} connection(s), with {} games in "
                                     "progress and {} results unacknowledged",
                                     connections_, in_pool_.size(), unacknowledged_.size())
      : keys_ ? "; check that this host can reach that address and port, and that the master "
                "authorizes this worker's key"
              : "; check that this host can reach that address and port");
  exit_code_ = kExitUnreached;
}

std::string DescribeEndpoint(const std::string& endpoint) {
  const std::string tcp = "tcp://";
  const size_t colon = endpoint.rfind(':');
  if (endpoint.rfind(tcp, 0) != 0 || colon == std::string::npos || colon < tcp.size()) {
    return endpoint;
  }
  return "address " + endpoint.substr(tcp.size(), colon - tcp.size()) + " port " +
         endpoint.substr(colon + 1) + " (" + endpoint + ")";
}

void Session::Send(wire::Message message) {
  connection_->Send(std::move(message));
}

void Session::OnFrame(const Connection::Received& received) {
  if (received.parts != 1) {
    spdlog::warn("dropped a message of {} frames from the master (the protocol sends one)",
                 received.parts);
    return;
  }
  std::vector<wire::Message> messages;
  try {
    messages = wire::DecodeFrame(received.frame);
  } catch (const wire::WireError& e) {
    spdlog::warn("dropped a malformed message from the master: {}", e.what());
    return;
  }
  for (const wire::Message& message : messages) {
    if (exit_code_) {
      return;  // exiting (refused, or a run it cannot play): the rest no longer matters
    }
    OnMessage(message);
  }
}

void Session::OnMessage(const wire::Message& message) {
  if (const auto* welcome = std::get_if<wire::Welcome>(&message)) {
    OnWelcome(*welcome);
  } else if (const auto* refuse = std::get_if<wire::Refuse>(&message)) {
    spdlog::error("the master refused this worker: {}", refuse->reason);
    exit_code_ = 3;
  } else if (const auto* job = std::get_if<wire::Job>(&message)) {
    if (link_ != Link::kWelcomed) {
      spdlog::warn("dropped job {} that came before welcome", job->job);
      return;
    }
    OnJob(*job);
  } else if (const auto* ack = std::get_if<wire::Ack>(&message)) {
    OnAck(*ack);
  } else if (std::holds_alternative<wire::Heartbeat>(message)) {
    // Liveness only; TryReceive noted the time.
  } else if (const auto* cancel = std::get_if<wire::Cancel>(&message)) {
    OnCancel(*cancel);
  } else if (const auto* stop = std::get_if<wire::Stop>(&message)) {
    // The master accepts no result once it has gone: a game still running is lost anyway, so
    // end it now rather than leave rcssserver and its teams running behind the worker.
    BeginShutdown(Stopping::kAbandon, "the master says stop: " + stop->reason);
  } else {
    spdlog::warn("dropped an unexpected {} from the master", wire::TypeName(message));
  }
}

void Session::OnWelcome(const wire::Welcome& welcome) {
  if (link_ == Link::kWelcomed) {
    spdlog::warn("dropped a second welcome on the same connection");
    return;
  }
  if (welcome.protocol != wire::kProtocolVersion) {
    spdlog::error("the master speaks protocol {}, this worker protocol {}", welcome.protocol,
                  wire::kProtocolVersion);
    exit_code_ = 3;
    return;
  }
  if (!factory_ || welcome.runner != runner_spec_) {
    try {
      factory_ = MakeRunnerFactory(welcome.runner);
    } catch (const RunnerSpecError& e) {
      spdlog::error("cannot play the games of run '{}': {}", welcome.run, e.what());
      exit_code_ = 3;
      return;
    }
    runner_spec_ = welcome.runner;
  }
  if (!run_.empty() && welcome.run != run_) {
    // A different run cannot use results of the old one, and would never acknowledge them.
    spdlog::warn(
        "the master now runs '{}' (was '{}'); forgetting {} unacknowledged results "
        "of '{}'",
        welcome.run, run_, unacknowledged_.size(), run_);
    unacknowledged_.clear();
    ++runs_;
  }
  run_ = welcome.run;
  heartbeat_ms_ = welcome.heartbeat_ms;
  liveness_ = welcome.liveness;
  if (!pool_) {
    const int cores = AvailableCores();
    slots_ = options_.slots.value_or(DefaultSlots(cores, factory_->cores_per_game()));
    pool_ = std::make_unique<SlotPool>(context_, slots_);
    spdlog::info("{} slots ({})", slots_,
                 options_.slots
                     ? "--slots"
                     : fmt::format("{} cores / {} per game", cores, factory_->cores_per_game()));
  }
  link_ = Link::kWelcomed;
  connection_->SetMasterReadsBatches(welcome.batches);
  ++connections_;
  unreached_since_.reset();
  backoff_ = seconds(1);
  spdlog::info("welcome to run '{}' ({} games, heartbeat {} ms, liveness {}){}", run_,
               factory_->kind(), heartbeat_ms_, liveness_,
               connections_ > 1 ? fmt::format("; reconnected with {} games in progress and {} "
                                              "results to resend",
                                              in_pool_.size(), unacknowledged_.size())
                                : "");
  // Ready first, so the master can lease again while it stores the resent results.
  TopUpCredit();
  for (const auto& [key, result] : unacknowledged_) {
    Send(result);
  }
  if (stopping_ != Stopping::kNo) {
    Send(wire::Bye{});
    bye_sent_ = true;
  }
}

void Session::OnJob(const wire::Job& job) {
  const JobKey key{job.job, job.attempt};
  if (stopping_ != Stopping::kNo) {
    spdlog::info("job {} attempt {} came while stopping; abandoned", job.job, job.attempt);
    Report(Abandoned(job));
    return;
  }
  if (in_pool_.contains(key)) {
    spdlog::warn("dropped job {} attempt {}: it is being played already", job.job, job.attempt);
    return;
  }
  if (const auto done = unacknowledged_.find(key); done != unacknowledged_.end()) {
    spdlog::info("job {} attempt {} was played already; resending its result", job.job,
                 job.attempt);
    Send(done->second);
    return;
  }
  const auto leased_here = std::count_if(in_pool_.begin(), in_pool_.end(), [this](const auto& j) {
    return j.second.connection == connections_;
  });
  if (leased_here >= credit_) {
    spdlog::warn("job {} is beyond the credit of {} announced to the master; it waits for a slot",
                 job.job, credit_);
  }
  in_pool_[key] = InPool{connections_, runs_};
  pool_->Submit(job, factory_);
}

void Session::OnAck(const wire::Ack& ack) {
  for (const int64_t id : ack.jobs) {
    // Every attempt of the job: the master has the job's result, whichever it stored.
    const auto first = unacknowledged_.lower_bound({id, 0});
    auto last = first;
    while (last != unacknowledged_.end() && last->first.first == id) {
      ++last;
    }
    if (first == last) {
      spdlog::debug("ack for job {}, which has no result waiting", id);
    }
    unacknowledged_.erase(first, last);
  }
}

void Session::OnCancel(const wire::Cancel& cancel) {
  // Every attempt of each job this run's master leased here: it wants none of them. A job of
  // an earlier run may carry the same id, but its result is dropped anyway (OnPoolResult).
  std::vector<SlotPool::JobKey> held;
  std::vector<int64_t> not_held;
  for (const int64_t id : cancel.jobs) {
    bool found = false;
    for (auto it = in_pool_.lower_bound({id, 0}); it != in_pool_.end() && it->first.first == id;
         ++it) {
      if (it->second.run == runs_) {
        held.push_back(it->first);
        found = true;
      }
    }
    if (!found) {
      not_held.push_back(id);
    }
  }
  if (!not_held.empty()) {
    // Reported already (its result stands, acknowledged or not) or never leased here: the
    // cancel crossed the result on the wire, which is no one's fault.
    spdlog::debug("cancel of {} jobs not held here, ignored: {}", not_held.size(),
                  fmt::join(not_held, " "));
  }
  if (held.empty()) {
    return;
  }
  // Jobs the pool no longer finds have their result on its way to results(): it stands.
  const SlotPool::Cancellation cancelled = pool_->CancelJobs(held);
  spdlog::info("the master cancelled {} jobs: {} dropped from the queue, {} games ending",
               held.size(), cancelled.dequeued.size(), cancelled.ending.size());
  for (const wire::Result& result : cancelled.dequeued) {
    OnPoolResult(result);
  }
}

void Session::OnPoolResult(const wire::Result& result) {
  const JobKey key{result.job, result.attempt};
  const auto it = in_pool_.find(key);
  const int run = it == in_pool_.end() ? runs_ : it->second.run;
  if (it != in_pool_.end()) {
    in_pool_.erase(it);
  }
  const bool cancelled = result.failure && result.failure->kind == failure::kCancelled;
  ++(result.outcome ? games_done_ : cancelled ? games_cancelled_ : games_failed_);
  if (cancelled) {
    spdlog::info("job {} attempt {} cancelled", result.job, result.attempt);
  } else if (result.failure) {
    spdlog::warn("job {} attempt {} failed: {}: {}", result.job, result.attempt,
                 result.failure->kind, result.failure->detail);
  }
  if (run != runs_) {
    spdlog::info("dropped the result of job {}: it belongs to a run the master ended", result.job);
  } else {
    Report(result);
  }
  TopUpCredit();
}

void Session::Report(const wire::Result& result) {
  unacknowledged_[{result.job, result.attempt}] = result;
  if (link_ == Link::kWelcomed) {
    Send(result);
  }
}

void Session::TopUpCredit() {
  if (link_ != Link::kWelcomed || stopping_ != Stopping::kNo) {
    return;
  }
  // Games leased on earlier connections occupy slots this connection's credit must leave
  // out; each of them that ends frees a slot for it, which only a new ready can announce.
  const auto earlier = std::count_if(in_pool_.begin(), in_pool_.end(), [this](const auto& j) {
    return j.second.connection != connections_;
  });
  const int free_slots = slots_ - static_cast<int>(earlier);
  // Prefetched jobs wait in the pool's queue, so a slot that ends a game takes the next one at
  // once instead of sleeping until the master's answer to its result arrives.
  if (free_slots > 0 && free_slots + options_.prefetch > credit_) {
    credit_ = free_slots + options_.prefetch;
    Send(wire::Ready{free_slots, options_.prefetch});
  }
}

void Session::BeginShutdown(Stopping mode, const std::string& why) {
  if (mode == stopping_ || stopping_ == Stopping::kAbandon) {
    return;
  }
  stopping_ = mode;
  if (mode == Stopping::kAbandon && pool_) {
    const std::vector<wire::Job> queued = pool_->TakeQueued();
    for (const wire::Job& job : queued) {
      in_pool_.erase({job.job, job.attempt});
      Report(Abandoned(job));
    }
    const int cancelled = pool_->CancelGames();
    spdlog::info("{}; abandoning {} jobs not started, cancelling {} games in progress", why,
                 queued.size(), cancelled);
  } else if (!in_pool_.empty() || !unacknowledged_.empty()) {
    spdlog::info("{}; finishing {} games, then waiting up to {} s for acknowledgements", why,
                 in_pool_.size(), kAckWait.count());
  } else {
    spdlog::info("{}; stopping", why);
  }
  if (link_ == Link::kWelcomed && !bye_sent_) {
    Send(wire::Bye{});
    bye_sent_ = true;
  }
}

void Session::CheckSignals() {
  const int count = StopSignalCount();
  if (count == signals_seen_) {
    return;
  }
  signals_seen_ = count;
  if (stopping_ == Stopping::kNo) {
    BeginShutdown(options_.on_term == OnTerm::kFinish ? Stopping::kFinish : Stopping::kAbandon,
                  "signal received");
  } else {
    // A second signal: the user does not want to wait for the queue.
    BeginShutdown(Stopping::kAbandon, "another signal received");
  }
}

void Session::CheckExit(Clock::time_point now) {
  if (stopping_ == Stopping::kNo || !in_pool_.empty()) {
    return;
  }
  if (stopping_ == Stopping::kAbandon || unacknowledged_.empty()) {
    exit_code_ = 0;
    return;
  }
  if (!ack_deadline_) {
    ack_deadline_ = now + kAckWait;
  } else if (now >= *ack_deadline_) {
    spdlog::warn("exiting with {} results unacknowledged", unacknowledged_.size());
    exit_code_ = 0;
  }
}

void Session::LogProgress(Clock::time_point now, bool force) {
  if (!force && now - last_log_ < kProgressEvery) {
    return;
  }
  if (pool_) {
    const double seconds_since = std::chrono::duration<double>(now - last_log_).count();
    const int64_t games = games_done_ + games_failed_ + games_cancelled_;
    spdlog::info(
        "games done {} ({} failed{}), {:.2f} games/s, {} in progress, {} unacknowledged",
        games_done_, games_failed_,
        games_cancelled_ > 0 ? fmt::format(", {} cancelled", games_cancelled_) : "",
        seconds_since > 0 ? static_cast<double>(games - games_at_last_log_) / seconds_since : 0.0,
        in_pool_.size(), unacknowledged_.size());
    games_at_last_log_ = games;
  }
  last_log_ = now;
}

milliseconds Session::PollTimeout(Clock::time_point now) const {
  Clock::time_point next = now + milliseconds(heartbeat_ms_);
  if (!connection_) {
    next = std::min(next, reconnect_at_);
  } else {
    next = std::min(next, connection_->last_heard() + Silence());
    if (link_ == Link::kWelcomed) {
      next = std::min(next, connection_->last_sent() + milliseconds(heartbeat_ms_));
    }
  }
  next = std::min(next, last_log_ + kProgressEvery);
  if (unreached_since_ && options_.connect_timeout.count() > 0) {
    next = std::min(next, *unreached_since_ + options_.connect_timeout);
  }
  if (ack_deadline_) {
    next = std::min(next, *ack_deadline_);
  }
  return std::max(milliseconds(0), Millis(next - now));
}

milliseconds Session::Silence() const {
  return milliseconds(static_cast<int64_t>(heartbeat_ms_) * liveness_);
}

}  // namespace dca::worker
