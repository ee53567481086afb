// One game program of the process kind (docs/evaluation.md "Games from a program"): a command
// of the user's, started once and then asked for game after game, one JSON object a line over
// a socket that is its stdin and stdout, one request at a time. Any failure ends the program
// (the next game starts a new one) and throws GameFailure with the failure's class and the
// program's last stderr lines.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/match.h"
#include "common/process/child_processes.h"

namespace dca {

class GameProgram {
 public:
  struct Options {
    std::vector<std::string> argv;             // argv[0] is looked up on PATH if it has no '/'
    std::vector<std::string> env;              // added to this process's environment, "NAME=value"
    std::chrono::milliseconds timeout{10000};  // for one answer (the program's start included)
    std::chrono::milliseconds kill_grace{1000};  // SIGTERM to SIGKILL when it is ended
    ChildRegistry* registry = nullptr;           // where its process is registered, if anywhere
  };

  explicit GameProgram(Options options);
  // Ends the program, if one runs.
  ~GameProgram();
  GameProgram(const GameProgram&) = delete;
  GameProgram& operator=(const GameProgram&) = delete;

  // Sends `request`, a JSON object with a string "id", and returns the goals of the answer
  // (duration_s: the wall time of the exchange). Starts the program when none runs.
  GameOutcome Play(const nlohmann::json& request);

  // Sends `request` and returns its answer: a JSON object with the request's id and no
  // "error" (else it fails as Play does). For requests other than games: the benchmark's
  // landscape requests (docs/evaluation.md "Landscapes for the search benchmark").
  nlohmann::json Ask(const nlohmann::json& request);

  // The one call allowed from another thread: ends the game in progress (Play throws the
  // Cancelled() failure) and refuses every later one (MatchRunner's contract).
  void Cancel();

  // The running program's pid; 0 when none runs.
  pid_t pid() const { return pid_; }

 private:
  void Start();
  // Closes its socket, then SIGTERM to its process group, SIGKILL after kill_grace, and reaps.
  void End();
  // Ends the program and throws GameFailure{kind, detail + its last stderr lines}.
  [[noreturn]] void Fail(const char* kind, const std::string& detail);
  // The next line of its stdout, waiting until `deadline`.
  std::string ReadLine(std::chrono::steady_clock::time_point deadline);
  // Reads what its stderr holds into tail_; true at the end of its stderr.
  bool ReadStderr();
  std::string StderrTail() const;
  // What ended it: its exit status, or that it closed its stdout.
  std::string DescribeEnd();

  Options options_;
  std::string marker_;  // DCA_GAME=... of its processes (child_processes.h)
  pid_t pid_ = 0;
  int socket_ = -1;  // this end of its stdin and stdout
  int stderr_ = -1;  // the read end of its stderr; -1 once at its end
  int wake_ = -1;    // eventfd that Cancel writes
  std::atomic<bool> cancelled_{false};
  std::string pending_;                   // read from its stdout beyond the last line
  std::string stderr_partial_;            // its stderr's unfinished last line
  std::deque<std::string> stderr_lines_;  // its last stderr lines, oldest first
};

}  // namespace dca
