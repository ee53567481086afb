#include "master/broker/broker.h"

#include <sys/random.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <tuple>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <spdlog/spdlog.h>

#include "master/broker/outliers.h"

namespace dca {

// Lease tokens: 128 random bits from the kernel's CSPRNG, as 32 hex digits. Read a few
// kilobytes at a time, since the broker leases thousands of jobs a second.
class LeaseTokens {
 public:
  std::string Next() {
    constexpr size_t kBytes = 16;
    if (used_ + kBytes > pool_.size()) {
      Refill();
    }
    static constexpr char kHex[] = "0123456789abcdef";
    std::string token(2 * kBytes, '0');
    for (size_t i = 0; i < kBytes; ++i) {
      const unsigned char byte = pool_[used_ + i];
      token[2 * i] = kHex[byte >> 4];
      token[2 * i + 1] = kHex[byte & 15];
    }
    std::fill_n(pool_.begin() + static_cast<std::ptrdiff_t>(used_), kBytes, 0);  // used once
    used_ += kBytes;
    return token;
  }

 private:
  void Refill() {
    size_t filled = 0;
    while (filled < pool_.size()) {
      const ssize_t n = getrandom(pool_.data() + filled, pool_.size() - filled, 0);
      if (n < 0 && errno == EINTR) {
        continue;
      }
      if (n < 0) {
        throw std::runtime_error(std::string("cannot draw lease tokens: getrandom: ") +
                                 std::strerror(errno));
      }
      filled += static_cast<size_t>(n);
    }
    used_ = 0;
  }

  std::array<unsigned char, 4096> pool_{};
  size_t used_ = pool_.size();
};

namespace {

// Compares tokens in time that does not depend on where they differ, so a forger learns nothing
// from how fast a wrong token is refused.
bool SameToken(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) {
    return false;
  }
  unsigned char difference = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    difference |= static_cast<unsigned char>(a[i] ^ b[i]);
  }
  return difference == 0;
}

// The end of a lease, as the store records it.
AttemptRecord Ended(int64_t job, int attempt, std::string worker, std::string result,
                    std::string detail, bool counts) {
  AttemptRecord a;
  a.job = job;
  a.attempt = attempt;
  a.worker = std::move(worker);
  a.result = std::move(result);
  a.detail = std::move(detail);
  a.counts = counts;
  return a;
}

// How many of the other workers' latest results the quarantine rule looks at.
constexpr size_t kRecentResults = 20;
constexpr auto kReleaseCheckEvery = std::chrono::seconds(2);
constexpr auto kKeyFileCheckEvery = std::chrono::seconds(2);
constexpr auto kOutlierCheckEvery = std::chrono::seconds(60);
// How long a job that failed on a worker waits before it goes back to that worker, when no
// other worker could take it: time for other workers to connect (all of a Slurm job's start
// within a second or two), so a node that fails at once cannot use up a job's attempts alone.
constexpr auto kBackToTheSameWorkerAfter = std::chrono::seconds(2);

}  // namespace

struct Broker::Session {
  std::string peer;      // ZeroMQ routing id
  std::string identity;  // who it is for the books: its key's name, else hello.worker
  std::string key;       // the CURVE key it authenticated with; empty without keys
  std::string name;      // hello.worker
  std::string host;
  int64_t pid = 0;
  int slots = 0;     // 0 until ready
  int prefetch = 0;  // jobs it wants queued behind its slots (ready.prefetch)
  bool leaving = false;
  bool quarantined = false;    // its worker is: it gets no leases
  bool reads_batches = false;  // hello.batches
  bool wanting = false;        // in the broker's line of connections with credit (wanting_)
  std::set<int64_t> leased;
  Clock::time_point last_heard;
  Clock::time_point last_sent;

  // What stats_.slots counts of it: the slots of a leaving or quarantined worker are not the
  // run's.
  bool takes_jobs() const { return !leaving && !quarantined; }
  int counted_slots() const { return takes_jobs() ? slots : 0; }
  int credit() const {
    return takes_jobs() ? std::max(0, slots + prefetch - static_cast<int>(leased.size())) : 0;
  }
  // Slots with no game: what speculative games may use. Prefetch credit stays for the games
  // the search does ask for, which would otherwise queue behind speculative ones.
  int idle_slots() const {
    return takes_jobs() ? std::max(0, slots - static_cast<int>(leased.size())) : 0;
  }
  std::string Describe() const {
    const std::string where = host + ":" + std::to_string(pid);
    return identity == name ? identity + " (" + where + ")"
                            : identity + " (" + name + " on " + where + ")";
  }
};

struct Broker::OpenJob {
  JobRecord& record;        // in records_ or speculative_records_, stable during a Play
  std::string leased_peer;  // the connection holding the current lease, if any
  bool speculative = false;
  std::vector<std::string> failed_on;  // workers whose game of it failed, in this master's life
  std::chrono::steady_clock::time_point failed_at;  // the latest of those failures
};

namespace {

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
  } else if (!transport::IsLocalEndpoint(options_.endpoint) && !options_.insecure) {
    throw std::runtime_error("--bind " + options_.endpoint +
                             ": binding beyond loopback without keys would let anyone on the "
                             "network send results; give --keys DIR (see dca-master keygen) or "
                             "--insecure");
  }
  router_.bind(options_.endpoint);
  endpoint_ = router_.get(zmq::sockopt::last_endpoint);
  spdlog::info("listening for workers on {}{}", endpoint_,
               options_.keys
                   ? " (CURVE, " + std::to_string(options_.keys->authorized_workers.size()) +
                         " authorized worker keys)"
                   : "");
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

void Broker::Handle(const std::string& peer, std::string_view frame, const std::string& key) {
  std::vector<wire::Message> messages;
  try {
    messages = wire::DecodeFrame(frame);
  } catch (const wire::WireError& e) {
    Drop(peer, e.what());
    return;
  }
  for (const wire::Message& message : messages) {
    Handle(peer, message, key);
  }
}

void Broker::Handle(const std::string& peer, const wire::Message& message, const std::string& key) {
  if (const auto* hello = std::get_if<wire::Hello>(&message)) {
    OnHello(peer, *hello, key);
    return;
  }
  auto it = sessions_.find(peer);
  if (it == sessions_.end()) {
    Drop(peer, std::string(wire::TypeName(message)) + " before hello");
    return;
  }
  Session& session = it->second;
  session.last_heard = Clock::now();
  if (const auto* ready = std::get_if<wire::Ready>(&message)) {
    OnReady(session, *ready);
  } else if (const auto* result = std::get_if<wire::Result>(&message)) {
    OnResult(session, *result);
  } else if (std::holds_alternative<wire::Heartbeat>(message)) {
    // liveness only
  } else if (std::holds_alternative<wire::Bye>(message)) {
    stats_.slots -= session.counted_slots();
    session.leaving = true;
    spdlog::info("worker {} is leaving ({} games still running)", session.Describe(),
                 session.leased.size());
  } else {
    Drop(peer, "unexpected " + std::string(wire::TypeName(message)) + " from a worker");
  }
}

void Broker::OnHello(const std::string& peer, const wire::Hello& hello, const std::string& key) {
  if (hello.protocol != wire::kProtocolVersion) {
    spdlog::warn("refused worker {} ({}:{}): it speaks protocol {}, this master speaks {}",
                 hello.worker, hello.host, hello.pid, hello.protocol, wire::kProtocolVersion);
    Send(peer,
         wire::Refuse{"worker speaks protocol " + std::to_string(hello.protocol) +
                      ", this master speaks protocol " + std::to_string(wire::kProtocolVersion)});
    return;
  }
  if (std::find(hello.runners.begin(), hello.runners.end(), options_.runner_kind) ==
      hello.runners.end()) {
    Send(peer, wire::Refuse{"this run needs the " + options_.runner_kind +
                            " runner, which the worker does not have"});
    return;
  }
  // Who it is: the name its key has in authorized_workers; what it says only without keys or
  // with a key listed without a name (shared by several workers).
  std::string identity = hello.worker;
  bool authenticated = false;
  if (options_.keys) {
    const auto listed = options_.keys->authorized_workers.find(key);
    if (listed == options_.keys->authorized_workers.end()) {
      // A connection made before its key was removed: ZeroMQ asks the ZAP handler only once.
      spdlog::warn("refused worker {} ({}:{}): its key is no longer in {}", hello.worker,
                   hello.host, hello.pid, options_.keys->authorized_workers_file.string());
      Send(peer, wire::Refuse{"this worker's key is no longer in the master's authorized_workers"});
      return;
    }
    if (!listed->second.empty()) {
      identity = listed->second;
      authenticated = true;
    }
  }
  if (auto old = sessions_.find(peer); old != sessions_.end()) {
    // A second hello on one connection starts it afresh; its old leases are not its fault.
    for (int64_t id : std::set<int64_t>(old->second.leased)) {
      if (auto job = jobs_.find(id); job != jobs_.end() && job->second.leased_peer == peer) {
        Requeue(job->second, &old->second, "abandoned", false);
      }
    }
    EraseSession(old);
  }
  Session session;
  session.peer = peer;
  session.identity = identity;
  session.key = key;
  session.name = hello.worker;
  session.host = hello.host;
  session.pid = hello.pid;
  session.reads_batches = hello.batches;
  session.quarantined = books_[identity].quarantined;
  session.last_heard = session.last_sent = Clock::now();
  pending_.seen.push_back({identity, authenticated, hello.host});
  const std::string described = session.Describe();
  sessions_.emplace(peer, std::move(session));
  stats_.workers = static_cast<int>(sessions_.size());
  Send(peer, wire::Welcome{wire::kProtocolVersion, options_.run_name, options_.runner,
                           options_.heartbeat_ms, options_.liveness, true});
  spdlog::info("worker {} connected{}", described,
               books_[identity].quarantined
                   ? "; it is in quarantine and gets no games (dca-master release --worker " +
                         identity + " lets it play again)"
                   : "");
}

void Broker::OnReady(Session& session, const wire::Ready& ready) {
  if (ready.slots != session.slots) {
    pending_.offers.push_back({session.name, ready.slots});  // the workers' page shows them
  }
  stats_.slots -= session.counted_slots();
  session.slots = ready.slots;
  stats_.slots += session.counted_slots();
  session.prefetch = ready.prefetch;
  NoteCredit(session);
  spdlog::info("worker {} offers {} slots{}", session.Describe(), ready.slots,
               ready.prefetch > 0 ? fmt::format(" and {} jobs of prefetch", ready.prefetch) : "");
}

void Broker::OnResult(Session& session, const wire::Result& result) {
  // Whatever happens to the result, the game no longer occupies this connection's slot.
  stats_.busy -= static_cast<int>(session.leased.erase(result.job));
  NoteCredit(session);
  carried_.erase(result.job);
  const bool was_cancelled = cancelled_.erase(result.job) > 0;

  auto it = jobs_.find(result.job);
  std::optional<JobRecord> stored;
  JobRecord* record = nullptr;
  if (it != jobs_.end()) {
    record = &it->second.record;
  } else {
    // A job of an earlier test or an earlier master: the store knows it.
    stored = store_.LoadJob(result.job);
    if (!stored) {
      Drop(session.peer, "result for job " + std::to_string(result.job) + ", which does not exist");
      return;
    }
    record = &*stored;
  }
  // Only whoever holds a lease knows its token: a result without the right one is forged (or
  // garbage), whatever its worker says it is.
  auto token = record->lease_tokens.find(result.attempt);
  if (token == record->lease_tokens.end() || !SameToken(token->second, result.lease)) {
    ++stats_.forged;
    spdlog::warn(
        "dropped a result of job {} attempt {} from {}: its lease token matches no lease of the "
        "job ({} such results so far)",
        result.job, result.attempt, session.Describe(), stats_.forged);
    return;
  }
  pending_acks_[session.peer].push_back(result.job);
  if (record->state != "queued") {
    ++stats_.duplicates;
    spdlog::info("dropped a late result of job {} from {}: the job is {} already", result.job,
                 session.Describe(), record->state);
    return;
  }

  if (result.outcome) {
    record->state = "done";
    record->outcome = result.outcome;
    record->worker = session.identity;
    pending_.ended.push_back(Ended(result.job, result.attempt, session.identity, "ok", "", false));
    pending_.done.push_back({result.job, result.attempt, session.identity, *result.outcome});
    ++stats_.results;
    NoteResult(session, true, nullptr);
    if (it != jobs_.end()) {
      it->second.leased_peer.clear();
      open_ -= !it->second.speculative;
    }
    return;
  }

  const wire::Failure& failure = *result.failure;
  if (was_cancelled && it == jobs_.end()) {
    // The master's own cancel, answered: the lease ended "cancelled" when it was sent.
    spdlog::debug("job {} attempt {} cancelled on {}: {}", result.job, result.attempt,
                  session.Describe(), failure.detail);
    return;
  }
  ++stats_.failures;
  spdlog::warn("job {} attempt {} failed on {}: {}: {}", result.job, result.attempt,
               session.Describe(), failure.kind, failure.detail);
  const bool no_fault = failure.kind == "abandoned" || failure.kind == "cancelled";
  if (!no_fault) {
    NoteResult(session, false, &failure);
  }
  // A quarantined worker's failures count against a job once: the first tells that the game
  // failed there, the rest only that the worker is broken.
  bool counts = !no_fault;
  if (it != jobs_.end()) {
    std::vector<std::string>& failed_on = it->second.failed_on;
    const bool failed_here_before =
        std::find(failed_on.begin(), failed_on.end(), session.identity) != failed_on.end();
    if (counts && failed_here_before && books_[session.identity].quarantined) {
      counts = false;
    }
    if (!no_fault && !failed_here_before) {
      failed_on.push_back(session.identity);
    }
    if (!no_fault) {
      it->second.failed_at = Clock::now();
    }
  }
  if (options_.fatal_failures.contains(failure.kind)) {
    pending_.ended.push_back(
        Ended(result.job, result.attempt, session.identity, failure.kind, failure.detail, true));
    CommitAndFlush();
    throw BrokerError("worker " + session.Describe() + " reports " + failure.kind +
                      ", which would fail every game of this run: " + failure.detail +
                      "\nfix the config and run the same command to resume");
  }
  if (it == jobs_.end()) {
    // Not part of this test (a stale failure after a restart, or a game the master cancelled);
    // the job is played again when its test comes.
    pending_.ended.push_back(
        Ended(result.job, result.attempt, session.identity, failure.kind, failure.detail, counts));
    return;
  }
  if (it->second.leased_peer == session.peer && record->attempts == result.attempt) {
    it->second.leased_peer.clear();
    // Neither a worker stopping nor the master's own cancel is the job's fault.
    Requeue(it->second, nullptr,
            failure.kind + ": " + failure.detail + (counts || no_fault ? "" : " (not counted)"),
            counts);
  } else {
    pending_.ended.push_back(
        Ended(result.job, result.attempt, session.identity, failure.kind, failure.detail, counts));
  }
}

void Broker::Requeue(OpenJob& job, Session* session, const std::string& why, bool counts) {
  JobRecord& record = job.record;
  const std::string kind = why.substr(0, why.find(':'));
  pending_.ended.push_back(
      Ended(record.id, record.attempts, record.leased_to[record.attempts], kind, why, counts));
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
    record.state = "failed";
    pending_.failed.push_back(record.id);
    --open_;
    spdlog::error("job {} (test {}, opponent {}, game {}) failed {} times; last: {}", record.id,
                  record.match.test, record.match.opponent, record.match.game_index,
                  record.failures, why);
    return;
  }
  queue_.push_front(record.id);  // retries first, so a test is not held up by its last games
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
    stats_.lost_leases +=
        TakeBackLeases(session, "lost: worker " + session.identity + " went silent", true);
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
  const auto failed_there = [&job](const std::string& identity) {
    return std::find(job.failed_on.begin(), job.failed_on.end(), identity) != job.failed_on.end();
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

void Broker::NoteResult(const Session& session, bool ok, const wire::Failure* failure) {
  if (options_.quarantine_after <= 0) {
    return;
  }
  WorkerBook& book = books_[session.identity];
  if (ok) {
    book.failures_in_a_row = 0;
  } else {
    ++book.failures_in_a_row;
    book.last_failure = failure->kind + ": " + failure->detail;
  }
  recent_.push_back({session.identity, ok});
  // Enough for the last kRecentResults of every worker but one that fails fast.
  while (recent_.size() > 8 * kRecentResults) {
    recent_.pop_front();
  }
  if (!ok) {
    CheckQuarantine(session.identity);
    return;
  }
  // A success may be what shows that a failing worker is alone in failing.
  for (auto& [identity, other] : books_) {
    if (!other.quarantined && other.failures_in_a_row >= options_.quarantine_after) {
      CheckQuarantine(identity);
    }
  }
}

void Broker::CheckQuarantine(const std::string& identity) {
  WorkerBook& book = books_[identity];
  if (book.quarantined || book.failures_in_a_row < options_.quarantine_after) {
    return;
  }
  // The other workers' latest results: a failure that every worker sees is the run's (a
  // config, an opponent, a bad design), not this worker's.
  size_t others = 0, succeeded = 0;
  for (auto it = recent_.rbegin(); it != recent_.rend() && others < kRecentResults; ++it) {
    if (it->identity != identity) {
      ++others;
      succeeded += it->ok;
    }
  }
  if (succeeded < 2 || 2 * succeeded < others) {
    return;
  }
  Quarantine(identity, fmt::format("its last {} games failed (the latest: {}) while {} of the "
                                   "other workers' last {} succeeded",
                                   book.failures_in_a_row, book.last_failure, succeeded, others));
}

void Broker::Quarantine(const std::string& identity, const std::string& reason) {
  SetQuarantined(identity, true);
  pending_.quarantined.push_back({identity, reason});
  spdlog::error(
      "worker {} is quarantined: {}. It gets no more games in this run; when it is fixed, "
      "release it with dca-master release --db {} --worker {}",
      identity, reason, store_.path().string(), identity);
  store_.LogEvent("error", "worker " + identity + " quarantined: " + reason);
}

void Broker::SetQuarantined(const std::string& identity, bool quarantined) {
  WorkerBook& book = books_[identity];
  if (book.quarantined == quarantined) {
    return;
  }
  book.quarantined = quarantined;
  book.failures_in_a_row = 0;
  stats_.quarantined += quarantined ? 1 : -1;
  for (auto& [peer, session] : sessions_) {
    if (session.identity == identity) {
      stats_.slots -= session.counted_slots();
      session.quarantined = quarantined;
      stats_.slots += session.counted_slots();
      NoteCredit(session);
    }
  }
}

void Broker::CheckReleases() {
  std::set<std::string> still;
  for (const WorkerRecord& worker : store_.LoadWorkers()) {
    if (worker.quarantined()) {
      still.insert(worker.worker);
    }
  }
  std::vector<std::string> released;
  for (const auto& [identity, book] : books_) {
    // One quarantined in this master's last commit is not in the table yet.
    const bool pending = std::any_of(pending_.quarantined.begin(), pending_.quarantined.end(),
                                     [&](const auto& q) { return q.worker == identity; });
    if (book.quarantined && !still.contains(identity) && !pending) {
      released.push_back(identity);
    }
  }
  for (const std::string& identity : released) {
    SetQuarantined(identity, false);
    spdlog::info("worker {} was released from quarantine: it gets games again", identity);
  }
}

void Broker::CheckOutliers() {
  const Clock::time_point now = Clock::now();
  if (now < next_outlier_check_) {
    return;
  }
  next_outlier_check_ = now + kOutlierCheckEvery;
  for (const WorkerOutlier& worker : FindOutliers(store_.SumGamesByWorker())) {
    if (!worker.flagged() || !outliers_warned_.insert(worker.worker).second) {
      continue;
    }
    const std::string message = fmt::format(
        "worker {}: its games are out of line with the other workers' games of the same tests: "
        "mean paired goal difference {:+.3f} over {} games, z = {:+.1f} (the warning is past "
        "|z| {}); check that node (another rcssserver or team build, a loaded machine)",
        worker.worker, worker.mean_residual, worker.games, *worker.z, kOutlierZ);
    spdlog::warn("{}", message);
    store_.LogEvent("warn", message);
  }
}

void Broker::ReloadKeysIfDue() {
  if (!options_.keys) {
    return;
  }
  const Clock::time_point now = Clock::now();
  const bool asked =
      options_.reload_requests != nullptr && options_.reload_requests->load() != reloads_seen_;
  if (!asked && now < next_key_check_) {
    return;
  }
  next_key_check_ = now + kKeyFileCheckEvery;
  const std::filesystem::path& file = options_.keys->authorized_workers_file;
  std::error_code error;
  const KeyFileStamp stamp{std::filesystem::last_write_time(file, error),
                           std::filesystem::file_size(file, error)};
  if (!asked && keys_stamp_ == stamp) {
    return;
  }
  if (options_.reload_requests != nullptr) {
    reloads_seen_ = options_.reload_requests->load();
  }
  keys_stamp_ = stamp;
  transport::AuthorizedWorkers reloaded;
  try {
    reloaded = transport::LoadAuthorizedWorkers(file);
  } catch (const std::exception& e) {
    spdlog::error("cannot reload the authorized workers, keeping the {} keys of before: {}",
                  options_.keys->authorized_workers.size(), e.what());
    return;
  }
  options_.keys->authorized_workers = std::move(reloaded);
  zap_->SetAuthorized(transport::KeysOf(options_.keys->authorized_workers));
  spdlog::info("reloaded {}: {} authorized worker keys", file.string(),
               options_.keys->authorized_workers.size());
  std::vector<std::string> revoked;
  for (const auto& [peer, session] : sessions_) {
    if (!options_.keys->authorized_workers.contains(session.key)) {
      revoked.push_back(peer);
    }
  }
  for (const std::string& peer : revoked) {
    Revoke(sessions_.at(peer));
  }
}

int Broker::TakeBackLeases(Session& session, const std::string& why, bool counts) {
  int taken = 0;
  for (int64_t id : std::set<int64_t>(session.leased)) {
    auto job = jobs_.find(id);
    if (job != jobs_.end() && job->second.leased_peer == session.peer &&
        job->second.record.state == "queued") {
      ++taken;
      Requeue(job->second, &session, why, counts);
    }
  }
  for (auto carried = carried_.begin(); carried != carried_.end();) {
    if (carried->second.peer != session.peer) {
      ++carried;
      continue;
    }
    const JobRecord& record = carried->second.record;
    pending_.ended.push_back(Ended(record.id, record.attempts, session.identity,
                                   why.substr(0, why.find(':')), why, counts));
    carried = carried_.erase(carried);
  }
  return taken;
}

void Broker::Revoke(Session& session) {
  ++stats_.revoked;
  spdlog::warn(
      "worker {}: its key was removed from authorized_workers; its {} games go back to "
      "the queue and it is refused",
      session.Describe(), session.leased.size());
  TakeBackLeases(
      session,
      "revoked: the key of worker " + session.identity + " was removed from authorized_workers",
      false);
  const std::string peer = session.peer;
  Send(peer, wire::Refuse{"this worker's key was removed from the master's authorized_workers"});
  EraseSession(sessions_.find(peer));
}

void Broker::DispatchSpeculative(std::vector<std::pair<std::string, wire::Job>>& outgoing) {
  while (!speculative_queue_.empty()) {
    // A connection with an idle slot has credit, so it is in line.
    size_t idle = 0;
    for (const Session* session : wanting_) {
      idle += static_cast<size_t>(session->idle_slots());
    }
    if (idle == 0) {
      return;
    }
    // Into the store only now, so a speculative game that never starts leaves no trace.
    std::vector<MatchJob> batch;
    while (batch.size() < idle && !speculative_queue_.empty()) {
      batch.push_back(std::move(speculative_queue_.front()));
      speculative_queue_.pop_front();
    }
    std::vector<OpenJob*> fresh;
    for (JobRecord& record : store_.EnsureJobs(batch, RunStore::OnConflict::kLeaveOut)) {
      if (record.state != "queued" || jobs_.contains(record.id)) {
        continue;  // played before, or already part of this Play
      }
      const int64_t id = record.id;
      speculative_records_.push_back(std::move(record));
      fresh.push_back(
          &jobs_.emplace(id, OpenJob{speculative_records_.back(), "", true, {}, {}}).first->second);
    }
    // Round robin, as for the jobs asked for.
    size_t next = 0;
    for (bool gave = true; next < fresh.size() && gave;) {
      gave = false;
      for (Session* session : wanting_) {
        if (next < fresh.size() && session->idle_slots() > 0) {
          Lease(*session, *fresh[next++], outgoing);
          ++stats_.speculative;
          gave = true;
        }
      }
    }
  }
}

void Broker::AdoptOrCancelCarried() {
  if (carried_.empty()) {
    return;
  }
  // A job the new Play asks for, either way, keeps its running game.
  std::map<std::tuple<int64_t, int, int>, int64_t> carried_by_key;
  for (const auto& [id, carried] : carried_) {
    const MatchJob& m = carried.record.match;
    carried_by_key.emplace(std::tuple{m.test, m.opponent, m.game_index}, id);
  }
  for (auto& [id, job] : jobs_) {
    auto carried = carried_.find(id);
    if (carried != carried_.end() && job.record.state == "queued" &&
        sessions_.contains(carried->second.peer)) {
      job.leased_peer = carried->second.peer;
      carried_.erase(carried);
    }
  }
  std::deque<MatchJob> still_queued;
  for (MatchJob& match : speculative_queue_) {
    auto key = carried_by_key.find({match.test, match.opponent, match.game_index});
    auto carried = key == carried_by_key.end() ? carried_.end() : carried_.find(key->second);
    if (carried == carried_.end() || carried->second.record.match.design != match.design ||
        !sessions_.contains(carried->second.peer)) {
      still_queued.push_back(std::move(match));  // a guess at another design point is not it
      continue;
    }
    speculative_records_.push_back(std::move(carried->second.record));
    jobs_.emplace(carried->first,
                  OpenJob{speculative_records_.back(), carried->second.peer, true, {}, {}});
    carried_.erase(carried);
  }
  speculative_queue_ = std::move(still_queued);
  CancelCarried("the search asked for other games");
}

void Broker::CancelCarried(const std::string& why) {
  std::map<std::string, wire::Cancel> cancels;  // by peer
  for (const auto& [id, carried] : carried_) {
    const JobRecord& record = carried.record;
    // The lease ends now: whatever the worker does with it, nothing waits for it. A result that
    // still comes is stored like any other.
    const auto holder = record.leased_to.find(record.attempts);
    pending_.ended.push_back(Ended(id, record.attempts,
                                   holder != record.leased_to.end() ? holder->second : "",
                                   "cancelled", why, false));
    cancels[carried.peer].jobs.push_back(id);
    cancelled_.insert(id);
    ++stats_.cancelled;
  }
  carried_.clear();
  if (cancels.empty()) {
    return;
  }
  CommitIfDue(true);
  for (auto& [peer, cancel] : cancels) {
    Send(peer, std::move(cancel));
  }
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
      failures += "\n  job " + std::to_string(record.id) + " (opponent " +
                  std::to_string(record.match.opponent) + ", game " +
                  std::to_string(record.match.game_index) + ")";
    }
  }
  std::vector<JobRecord> finished = std::move(records_);
  records_.clear();  // a moved-from vector is valid but unspecified
  if (!failures.empty() && !options_.allow_failed_games) {
    throw BrokerError("games failed " + std::to_string(options_.max_attempts) +
                      " times each (see `dca-master` log and the attempts table):" + failures +
                      "\nset transport.allow_failed_games to evaluate tests without them");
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
          {"busy_slot_seconds", stats.busy_slot_seconds}};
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
