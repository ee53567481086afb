// The master-worker wire protocol (docs/protocol.md): JSON objects with a "type", one per ZeroMQ
// frame or several in a batch frame. Decoding validates every field, so the rest of the program
// only sees well-formed messages; anything else is a WireError, which receivers log and drop.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/match.h"

namespace dca::wire {

// 2 added the lease token of job and result.
inline constexpr int kProtocolVersion = 2;

// The longest lease token a message may carry; the master's are 32 hex digits.
inline constexpr size_t kMaxLeaseLength = 64;

class WireError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Worker -> master, first message of every connection.
struct Hello {
  int protocol = kProtocolVersion;
  std::string worker;  // a name for people and logs; not unique, not an address
  std::string host;
  int64_t pid = 0;
  std::vector<std::string> runners;  // runner kinds it can play, e.g. "surrogate"
  bool batches = false;              // it reads batch frames; left out of the frame when false
};

// Master -> worker, answer to a compatible hello: the run and how to play its games.
struct Welcome {
  int protocol = kProtocolVersion;
  std::string run;
  // {"kind": "surrogate", "cores_per_game": 1.0, "config": <the run's effective config>}
  nlohmann::json runner;
  int heartbeat_ms = 1000;
  int liveness = 5;
  bool batches = false;  // it reads batch frames; left out of the frame when false
};

// Master -> worker, answer to a hello it cannot accept; the worker exits.
struct Refuse {
  std::string reason;
};

// Worker -> master, after a welcome: the games it can run at once, and how many jobs more it
// wants queued behind them (prefetch, so a slot that ends a game starts the next without a
// round trip to the master). Its credit is slots + prefetch: the master never leases it more
// jobs than that; each result gives one back. `prefetch` is left out of the frame when 0.
struct Ready {
  int slots = 0;
  int prefetch = 0;
};

// Master -> worker: play this game. `attempt` counts leases of the job, from 1; `lease` is the
// lease's token, random and unguessable, which the result must carry back: the master stores
// results only from whoever holds a lease.
struct Job {
  int64_t job = 0;
  int attempt = 0;
  std::string lease;
  MatchJob match;
};

// Worker -> master: a job ended. Exactly one of outcome and failure is set. Each result frees
// the slot of its job (gives back one credit) on the connection it arrives on, if the job was
// leased there.
struct Failure {
  std::string kind;  // a failure class, e.g. "runner_error", "timeout"
  std::string detail;
};
struct Result {
  int64_t job = 0;
  int attempt = 0;
  std::string lease;  // the job's lease token
  std::optional<GameOutcome> outcome;
  std::optional<Failure> failure;
};

// Master -> worker: these results are durably stored; the worker may forget them.
struct Ack {
  std::vector<int64_t> jobs;
};

// Either way: I am alive. Any message counts as one too.
struct Heartbeat {};

// Master -> worker: stop (the run ended or the master shuts down). The worker finishes or
// abandons its games as configured, reports what it can and exits.
struct Stop {
  std::string reason;
};

// Worker -> master: I am leaving; send me no more jobs. Results of games I am still playing
// follow.
struct Bye {};

// Master -> worker: these leases are no longer wanted (speculative games the search did not
// ask for). The worker ends each one it still holds, queued or running (every process of the
// game gone), and reports it as a failure of kind "cancelled"; it ignores ids it has already
// reported. The cancelled game costs its slot nothing more.
struct Cancel {
  std::vector<int64_t> jobs;
};

// The result of `job` before it has an outcome or a failure: its id, attempt and lease.
Result ResultFor(const Job& job);

using Message =
    std::variant<Hello, Welcome, Refuse, Ready, Job, Result, Ack, Heartbeat, Stop, Bye, Cancel>;

// One message as one frame.
std::string Encode(const Message& message);
// The same bytes through a JSON tree for every type, the reference Encode's direct writers are
// tested against.
std::string EncodeAsJson(const Message& message);

// Throws WireError naming the field and what was expected ("job.seed: expected an unsigned
// integer"). Never throws anything else, whatever the bytes.
Message Decode(std::string_view frame);
// The same through a JSON tree for every frame, the reference Decode's direct readers (of the
// result, job and ack frames) are tested against: the same messages, the same errors.
Message DecodeAsJson(std::string_view frame);

// A frame of several messages, handled in the order given: a batch, the JSON array of their
// objects. A peer sends batches only to one that said it reads them (hello.batches,
// welcome.batches), so peers from before batches see one message per frame. EncodeFrame writes
// a single message as its own frame and needs at least one.
std::string EncodeFrame(const std::vector<Message>& messages);
// The frames that carry `messages` to a peer: one batch frame if it reads them, one frame per
// message if not. The rule both sides send by.
std::vector<std::string> EncodeFrames(const std::vector<Message>& messages,
                                      bool peer_reads_batches);
// A frame of either kind, as its messages in order. Throws WireError as Decode does, naming the
// message of a batch that fails ("batch[2]: job.seed: ..."); a batch decodes whole or not at all.
std::vector<Message> DecodeFrame(std::string_view frame);
// The same through a JSON tree, the reference DecodeFrame is tested against.
std::vector<Message> DecodeFrameAsJson(std::string_view frame);

// The "type" value of a message, e.g. "hello".
std::string_view TypeName(const Message& message);

std::string_view SideName(Side side);

}  // namespace dca::wire
