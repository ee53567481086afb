// The broker's core: its socket and polling, the liveness of worker connections, leasing jobs
// within their credit, and Play. The messages from workers are in broker_messages.cpp, a
// worker's standing (quarantine, releases, outliers, revoked keys) in broker_workers.cpp,
// speculative games in broker_speculation.cpp.
#include "master/broker/broker.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <tuple>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <spdlog/spdlog.h>

#include "common/secret_tokens.h"
#include "master/broker/broker_internal.h"
#include "master/broker/poison.h"

namespace dca {

// Lease tokens: 128 random bits from the kernel's CSPRNG, as 32 hex digits. Read a few
// kilobytes at a time, since the broker leases thousands of jobs a second.
class LeaseTokens {
 public:
  std::string Next() {
    constexpr size_t kBytes = 16;
    if (used_ + kBytes > pool_.size()) {
      FillRandom(pool_.data(), pool_.size());
      used_ = 0;
    }
    std::string token = HexOf(pool_.data() + used_, kBytes);
    std::fill_n(pool_.begin() + static_cast<std::ptrdiff_t>(used_), kBytes, 0);  // used once
    used_ += kBytes;
    return token;
  }

 private:
  std::array<unsigned char, 4096> pool_{};
  size_t used_ = pool_.size();
};

namespace {

constexpr auto kReleaseCheckEvery = std::chrono::seconds(2);
// How long a job that failed on a worker waits before it goes back to that worker, when no
// other worker could take it: time for other workers to connect (all of a Slurm job's start
// within a second or two), so a node that fails at once cannot use up a job's attempts alone.
constexpr auto kBackToTheSameWorkerAfter = std::chrono::seconds(2);

std::string RoutingIdOf(const zmq::message_t& message) {
  return message.to_string();
}

// Gives the memory of finished tests back to the system. A test's jobs are tens of megabytes of
// small blocks freed at its end, and ZeroMQ's I/O thread allocates messages in its own arena
// that the main thread frees; glibc keeps such freed pages resident, so RSS would follow the
// highest the heap has ever been rather than what it holds. Once per test at most, so its cost
// (a walk of the free lists) is nothing next to the test's games.
void ReleaseFreedMemory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

}  // namespace

Broker::Broker(zmq::context_t& context, BrokerOptions options, RunStore& store)
    : context_(context),
      options_(std::move(options)),
      store_(store),
      router_(context, zmq::socket_type::router),
      tokens_(std::make_unique<LeaseTokens>()) {
  router_.set(zmq::sockopt::linger, 0);
  router_.set(zmq::sockopt::sndhwm, 0);
  router_.set(zmq::sockopt::rcvhwm, 0);
  // Quarantine holds for the run, across masters, until a user releases the worker.
  for (const WorkerRecord& worker : store_.LoadWorkers()) {
    if (worker.quarantined()) {
      books_[worker.worker].quarantined = true;
      ++stats_.quarantined;
    }
  }
  if (options_.reload_requests != nullptr) {
    reloads_seen_ = options_.reload_requests->load();
  }
  losses_ = store_.LoadLeaseLosses();
}

Broker::~Broker() = default;

void Broker::Bind() {
  if (options_.keys) {
    // The handler must answer before the first client arrives: ZeroMQ admits every CURVE
    // client when no ZAP handler is bound.
    zap_ = std::make_unique<transport::ZapHandler>(
        context_, transport::KeysOf(options_.keys->authorized_workers));
    zap_->Start();
    std::error_code error;
    const auto& file = options_.keys->authorized_workers_file;
    keys_stamp_ = KeyFileStamp{std::filesystem::last_write_time(file, error),
                               std::filesystem::file_size(file, error)};
    transport::MakeCurveServer(router_, options_.keys->master);
    stats_.link = "curve";
  } else if (transport::IsPrivateEndpoint(options_.endpoint)) {
    stats_.link = "private";
  } else if (!options_.insecure) {
    throw std::runtime_error(
        "--bind " + options_.endpoint + ": " +
        (transport::IsLocalEndpoint(options_.endpoint)
             ? "every user of this machine can connect to its loopback, so without keys any "
               "of them could join the run and send results; leave out --bind (an ipc socket "
               "only you can reach), give --keys DIR (see dca-master keygen) or --insecure"
             : "binding beyond loopback without keys would let anyone on the network send "
               "results; give --keys DIR (see dca-master keygen) or --insecure"));
  } else {
    stats_.link = "insecure";
  }
  router_.bind(options_.endpoint);
  endpoint_ = router_.get(zmq::sockopt::last_endpoint);
  stats_.endpoint = endpoint_;
  if (stats_.link == "insecure") {
    spdlog::warn(
        "insecure: listening for workers on {} without keys: anyone who can reach it "
        "can join this run and send it results",
        endpoint_);
  } else {
    spdlog::info("listening for workers on {}{}", endpoint_,
                 options_.keys
                     ? " (CURVE, " + std::to_string(options_.keys->authorized_workers.size()) +
                           " authorized worker keys)"
                     : " (only this user can connect)");
  }
}

void Broker::Send(const std::string& peer, wire::Message message) {
  outbox_[peer].push_back(std::move(message));
  auto it = sessions_.find(peer);
  if (it != sessions_.end()) {
    it->second.last_sent = Clock::now();
  }
}

void Broker::Flush() {
  for (const auto& [peer, messages] : outbox_) {
    auto it = sessions_.find(peer);
    const bool reads_batches = it != sessions_.end() && it->second.reads_batches;
    for (const std::string& frame : wire::EncodeFrames(messages, reads_batches)) {
      router_.send(zmq::buffer(peer), zmq::send_flags::sndmore);
      router_.send(zmq::buffer(frame), zmq::send_flags::none);
    }
  }
  outbox_.clear();
}

void Broker::CommitAndFlush() {
  CommitIfDue(true);
  Flush();
}

void Broker::Drop(const std::string& peer, const std::string& why) {
  ++stats_.malformed;
  auto it = sessions_.find(peer);
  spdlog::warn("dropped a message from {}: {}",
               it != sessions_.end() ? it->second.Describe() : "an unknown connection", why);
}

void Broker::Poll(std::chrono::milliseconds timeout) {
  Flush();
  zmq::pollitem_t items[] = {{router_.handle(), 0, ZMQ_POLLIN, 0}};
  try {
    zmq::poll(items, 1, timeout);
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR) {
      throw;
    }
    return;  // a signal (SIGINT/SIGTERM): the caller looks at its stop flag
  }
  // Drain everything that arrived, so a burst of results is committed together.
  while (true) {
    zmq::message_t peer;
    if (!router_.recv(peer, zmq::recv_flags::dontwait)) {
      break;
    }
    std::vector<zmq::message_t> parts;
    for (bool more = peer.more(); more;) {
      zmq::message_t part;
      (void)router_.recv(part, zmq::recv_flags::none);
      more = part.more();
      parts.push_back(std::move(part));
    }
    if (parts.size() != 1) {
      Drop(RoutingIdOf(peer), "expected exactly one ZeroMQ frame per message");
      continue;
    }
    // The key the connection authenticated with, as the ZAP handler named it ("User-Id").
    std::string key;
    if (options_.keys) {
      try {
        key = parts.front().gets("User-Id");
      } catch (const zmq::error_t&) {
        key.clear();
      }
    }
    Handle(RoutingIdOf(peer), parts.front().to_string_view(), key);
  }
}

void Broker::Requeue(OpenJob& job, Session* session, const std::string& why, bool counts,
                     const std::string& death) {
  JobRecord& record = job.record;
  const std::string kind = why.substr(0, why.find(':'));
  pending_.ended.push_back(
      Ended(record.id, record.attempts, record.leased_to[record.attempts], kind, why, counts));
  NoteLeaseEnded(record, death);
  if (session != nullptr) {
    stats_.busy -= static_cast<int>(session->leased.erase(record.id));
    NoteCredit(*session);
  }
  job.leased_peer.clear();
  if (counts) {
    ++record.failures;
  }
  if (job.speculative) {
    return;  // not retried on speculation: the search plays it if it asks for it
  }
  if (record.failures >= options_.max_attempts) {
    Fail(record, "failed " + std::to_string(record.failures) + " times; last: " + why);
    return;
  }
  if (!death.empty()) {
    if (const PoisonVerdict verdict = JudgePoison(losses_, record); verdict.poison) {
      Fail(record, verdict.Describe());
      return;
    }
  }
  queue_.push_front(record.id);  // retries first, so a test is not held up by its last games
}

void Broker::NoteLeaseEnded(JobRecord& record, const std::string& death) {
  const bool lost_before = !record.losses.empty();
  ++losses_.leases;
  if (lost_before) {
    ++losses_.re_leases;
    ++record.leases_after_first_loss;
  }
  if (death.empty()) {
    return;
  }
  ++losses_.lost;
  if (lost_before) {
    ++losses_.re_lost;
    ++losses_.re_lost_by_death[death];
  } else {
    ++losses_.jobs_lost;
  }
  record.losses.push_back({record.leased_to[record.attempts], death});
}

void Broker::Fail(JobRecord& record, const std::string& why) {
  record.state = "failed";
  pending_.failed.push_back(record.id);
  --open_;
  failed_why_[record.id] = why;
  spdlog::error("job {} (test {}, opponent {}, game {}) {}", record.id, record.match.test,
                record.match.opponent, record.match.game_index, why);
}

void Broker::ExpireSilentSessions() {
  const auto limit = std::chrono::milliseconds(options_.heartbeat_ms) * options_.liveness;
  const Clock::time_point now = Clock::now();
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    Session& session = it->second;
    if (now - session.last_heard <= limit) {
      ++it;
      continue;
    }
    spdlog::warn("worker {} silent for more than {} ms: re-queueing its {} games",
                 session.Describe(), limit.count(), session.leased.size());
    // Not the games' fault, however often it happens: workers die and stop on any cluster.
    stats_.lost_leases +=
        TakeBackLeases(session, "lost: worker " + session.identity + " went silent",
                       session.identity + "#" + std::to_string(++deaths_));
    for (const int64_t id : session.leased) {
      cancelled_.erase(id);
    }
    it = EraseSession(it);
  }
}

std::chrono::milliseconds Broker::Tick() const {
  return std::chrono::milliseconds(std::clamp(options_.heartbeat_ms / 4, 1, 50));
}

void Broker::KeepSessionsAlive() {
  const Clock::time_point now = Clock::now();
  if (now < next_keep_alive_) {
    return;
  }
  next_keep_alive_ = now + Tick();
  ExpireSilentSessions();
  SendHeartbeats();
  ReloadKeysIfDue();
  if (stats_.quarantined > 0 && now >= next_release_check_) {
    next_release_check_ = now + kReleaseCheckEvery;
    CheckReleases();
  }
}

void Broker::SendHeartbeats() {
  const auto interval = std::chrono::milliseconds(options_.heartbeat_ms);
  const Clock::time_point now = Clock::now();
  for (auto& [peer, session] : sessions_) {
    if (now - session.last_sent >= interval) {
      Send(peer, wire::Heartbeat{});
    }
  }
}

void Broker::NoteCredit(Session& session) {
  if (!session.wanting && session.credit() > 0) {
    session.wanting = true;
    wanting_.push_back(&session);
  }
}

std::unordered_map<std::string, Broker::Session>::iterator Broker::EraseSession(
    std::unordered_map<std::string, Session>::iterator it) {
  Session& session = it->second;
  stats_.busy -= static_cast<int>(session.leased.size());
  stats_.slots -= session.counted_slots();
  if (session.wanting) {
    wanting_.erase(std::find(wanting_.begin(), wanting_.end(), &session));
  }
  auto next = sessions_.erase(it);
  stats_.workers = static_cast<int>(sessions_.size());
  return next;
}

void Broker::Dispatch() {
  // Round robin, one job per connection per round, so every worker gets work: a connection
  // that still has credit after its job goes to the back of the line.
  std::vector<std::pair<std::string, wire::Job>> outgoing;
  std::vector<Session*> passed_over;
  while (!queue_.empty() && !wanting_.empty()) {
    Session& session = *wanting_.front();
    wanting_.pop_front();
    session.wanting = false;
    if (session.credit() == 0) {
      continue;  // it left, or its credit went to speculative games
    }
    // The first job it may take: not one that failed on its worker while another can take it.
    // Only retries are passed over, and they are few, so the look ahead is short.
    constexpr size_t kLookAhead = 64;
    auto pick = queue_.begin();
    while (pick != queue_.end() && pick - queue_.begin() < static_cast<ptrdiff_t>(kLookAhead) &&
           !MayTake(session, jobs_.at(*pick))) {
      ++pick;
    }
    if (pick == queue_.end() || pick - queue_.begin() >= static_cast<ptrdiff_t>(kLookAhead)) {
      passed_over.push_back(&session);  // back in line once this round is over
      continue;
    }
    const int64_t id = *pick;
    queue_.erase(pick);
    OpenJob& job = jobs_.at(id);
    if (job.record.state == "queued") {
      Lease(session, job, outgoing);
    }
    NoteCredit(session);
  }
  for (Session* session : passed_over) {
    NoteCredit(*session);
  }
  if (queue_.empty()) {
    DispatchSpeculative(outgoing);
  }
  if (outgoing.empty()) {
    return;
  }
  // A lease is durable before its job leaves, so a restarted master recognises the result.
  CommitIfDue(true);
  for (auto& [peer, job] : outgoing) {
    Send(peer, std::move(job));
  }
}

void Broker::Lease(Session& session, OpenJob& job,
                   std::vector<std::pair<std::string, wire::Job>>& outgoing) {
  const int64_t id = job.record.id;
  const int attempt = ++job.record.attempts;
  std::string token = tokens_->Next();
  job.record.leased_to[attempt] = session.identity;
  job.record.lease_tokens[attempt] = token;
  job.leased_peer = session.peer;
  stats_.busy += static_cast<int>(session.leased.insert(id).second);
  AttemptRecord lease;
  lease.job = id;
  lease.attempt = attempt;
  lease.worker = session.identity;
  lease.lease = token;
  pending_.leased.push_back(std::move(lease));
  outgoing.push_back({session.peer, wire::Job{id, attempt, std::move(token), job.record.match}});
}

bool Broker::MayTake(const Session& session, const OpenJob& job) const {
  // A worker that died holding it may be a flaky node, or the job poison: another one first.
  const auto failed_there = [&job](const std::string& identity) {
    const std::vector<JobLoss>& losses = job.record.losses;
    return std::find(job.failed_on.begin(), job.failed_on.end(), identity) != job.failed_on.end() ||
           std::any_of(losses.begin(), losses.end(),
                       [&identity](const JobLoss& loss) { return loss.worker == identity; });
  };
  if (!failed_there(session.identity)) {
    return true;
  }
  // Walks the connections, but only for a retry at the head of the queue.
  for (const auto& [peer, other] : sessions_) {
    if (other.takes_jobs() && !failed_there(other.identity)) {
      return false;  // one that has not failed it yet will take it
    }
  }
  return Clock::now() - job.failed_at >= kBackToTheSameWorkerAfter;
}

void Broker::CommitIfDue(bool force) {
  const bool due = force || pending_.done.size() >= options_.commit_batch ||
                   Clock::now() - last_commit_ >= options_.commit_interval;
  if (!due || (pending_.empty() && pending_acks_.empty())) {
    return;
  }
  store_.Commit(pending_);
  ++stats_.commits;
  pending_ = JobWrites();
  last_commit_ = Clock::now();
  for (auto& [peer, ids] : pending_acks_) {
    Send(peer, wire::Ack{std::move(ids)});
  }
  pending_acks_.clear();
}

void Broker::AccountSlots() {
  const Clock::time_point now = Clock::now();
  if (last_account_) {
    // The last sample holds until now.
    const double seconds = std::chrono::duration<double>(now - last_account_->at).count();
    stats_.slot_seconds += last_account_->slots * seconds;
    stats_.busy_slot_seconds += last_account_->busy * seconds;
  }
  last_account_ = SlotSample{now, stats_.slots, stats_.busy};
}

std::vector<JobRecord> Broker::Play(
    std::vector<JobRecord> jobs, std::vector<MatchJob> speculative, const std::atomic<bool>& stop,
    const std::function<void(const BrokerStats&, int64_t, int64_t)>& progress) {
  // The previous test's jobs are gone by now (the caller pooled and dropped them). A
  // sequential search plays many small stages, so at most every 10 s.
  if (Clock::now() - last_trim_ >= std::chrono::seconds(10)) {
    ReleaseFreedMemory();
    last_trim_ = Clock::now();
  }
  jobs_.clear();
  queue_.clear();
  open_ = 0;
  records_ = std::move(jobs);
  jobs_.reserve(records_.size());
  for (JobRecord& record : records_) {
    open_ += record.state == "queued";
    jobs_.emplace(record.id, OpenJob{record, "", false, {}, {}});
  }
  speculative_queue_.assign(std::make_move_iterator(speculative.begin()),
                            std::make_move_iterator(speculative.end()));
  AdoptOrCancelCarried();
  for (JobRecord& record : records_) {
    if (record.state == "queued" && jobs_.at(record.id).leased_peer.empty()) {
      queue_.push_back(record.id);
    }
  }
  const int64_t total = static_cast<int64_t>(records_.size());
  Clock::time_point last_progress = Clock::now();
  Clock::time_point last_waiting = Clock::now();
  const auto tick = Tick();
  // Lease at once: idle slots would otherwise wait for the first poll's timeout, a cost that
  // every stage of a sequential search pays.
  if (!stop.load()) {
    Dispatch();
  }
  AccountSlots();  // closes the pause since the last test at the sample it left: idle
  while (open_ > 0) {
    if (stop.load() && !Draining()) {
      CommitAndFlush();
      throw Interrupted();
    }
    if (zap_ && !zap_->healthy()) {
      throw BrokerError(
          "the ZAP authentication handler failed; stopping rather than admitting "
          "unauthenticated workers");
    }
    Poll(tick);
    KeepSessionsAlive();
    if (!drain_until_) {
      Dispatch();
    }
    CommitIfDue(false);
    AccountSlots();

    const Clock::time_point now = Clock::now();
    if (sessions_.empty() && now - last_waiting > std::chrono::seconds(5)) {
      last_waiting = now;
      spdlog::info("waiting for workers on {} ({} games queued)", endpoint_, queue_.size());
    }
    if (progress && now - last_progress > std::chrono::seconds(2)) {
      last_progress = now;
      progress(stats_, total - open_, total);
    }
  }
  // Speculative games still running carry over; the next Play adopts or cancels them.
  for (auto& [id, job] : jobs_) {
    if (job.speculative && !job.leased_peer.empty() && job.record.state == "queued") {
      carried_.emplace(id, Carried{std::move(job.record), job.leased_peer});
    }
  }
  jobs_.clear();
  speculative_queue_.clear();
  speculative_records_.clear();
  CommitAndFlush();
  AccountSlots();
  CheckOutliers();

  std::string failures;
  for (const JobRecord& record : records_) {
    if (record.state == "failed") {
      const auto why = failed_why_.find(record.id);
      const std::string last =
          record.last_failure ? " (last: " + record.last_failure->detail + ")" : "";
      failures += "\n  job " + std::to_string(record.id) + " (opponent " +
                  std::to_string(record.match.opponent) + ", game " +
                  std::to_string(record.match.game_index) +
                  "): " + (why != failed_why_.end() ? why->second : "failed before" + last);
    }
  }
  failed_why_.clear();
  std::vector<JobRecord> finished = std::move(records_);
  records_.clear();  // a moved-from vector is valid but unspecified
  if (!failures.empty() && !options_.allow_failed_games) {
    throw BrokerError(
        "games failed for good (transport.max_attempts failures, or the poison rule; see the "
        "`dca-master` log and the attempts table):" +
        failures +
        "\nonce the cause is fixed, the same command with --retry-failed gives them new attempts; "
        "transport.allow_failed_games evaluates tests without them");
  }
  return finished;
}

nlohmann::json StatusJson(const BrokerStats& stats) {
  return {{"workers", stats.workers},
          {"slots", stats.slots},
          {"busy", stats.busy},
          {"results", stats.results},
          {"duplicates", stats.duplicates},
          {"malformed", stats.malformed},
          {"lost_leases", stats.lost_leases},
          {"failures", stats.failures},
          {"forged", stats.forged},
          {"revoked", stats.revoked},
          {"quarantined", stats.quarantined},
          {"speculative", stats.speculative},
          {"cancelled", stats.cancelled},
          {"slot_seconds", stats.slot_seconds},
          {"busy_slot_seconds", stats.busy_slot_seconds},
          {"link", stats.link},
          {"endpoint", stats.endpoint}};
}

bool Broker::Draining() {
  if (options_.drain.count() <= 0) {
    return false;
  }
  const Clock::time_point now = Clock::now();
  if (!drain_until_) {
    drain_until_ = now + options_.drain;
    spdlog::info(
        "stopping: no more games are leased; waiting up to {} s for the {} in progress to end "
        "(--drain-s)",
        std::chrono::duration_cast<std::chrono::seconds>(options_.drain).count(), stats_.busy);
  }
  if (stats_.busy == 0) {
    spdlog::info("drained: every game in progress has ended and is stored");
    return false;
  }
  if (now >= *drain_until_) {
    spdlog::info("the drain time is over with {} games still in progress; they are abandoned",
                 stats_.busy);
    return false;
  }
  return true;
}

void Broker::StopWorkers(const std::string& reason, std::chrono::milliseconds grace) {
  CancelCarried("the run is over");
  for (const auto& [peer, session] : sessions_) {
    Send(peer, wire::Stop{reason});
  }
  const Clock::time_point deadline = Clock::now() + grace;
  auto busy = [&] {
    for (const auto& [peer, session] : sessions_) {
      if (!session.leased.empty()) {
        return true;
      }
    }
    return false;
  };
  while (busy() && Clock::now() < deadline) {
    Poll(std::chrono::milliseconds(20));
    CommitIfDue(false);
  }
  CommitAndFlush();
  // The batching as it was, for bench/throughput (its SQLite floor uses the same batch size).
  spdlog::info("broker: {} results in {} commits", stats_.results, stats_.commits);
}

void Broker::Idle(std::chrono::milliseconds duration) {
  const Clock::time_point deadline = Clock::now() + duration;
  while (Clock::now() < deadline) {
    Poll(std::chrono::milliseconds(20));
    KeepSessionsAlive();
    CommitIfDue(false);
  }
  Flush();
}

}  // namespace dca
