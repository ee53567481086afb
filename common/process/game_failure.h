// A game that could not be played, with the class of its failure. The slot pool reports it as
// result.failure {kind, detail}; the master retries it up to transport.max_attempts, except
// kBadServerParameter, which stops the run (the config is wrong; retrying cannot help).
#pragma once

#include <stdexcept>
#include <string>

namespace dca {

namespace failure {
inline constexpr const char* kServerFailedToStart = "server_failed_to_start";
inline constexpr const char* kBadServerParameter = "bad_server_parameter";
inline constexpr const char* kTeamNotConnected = "team_not_connected";
inline constexpr const char* kPlayerDisconnected = "player_disconnected";
inline constexpr const char* kTimeout = "timeout";
inline constexpr const char* kServerCrashed = "server_crashed";
inline constexpr const char* kUnparseable = "unparseable";
// The process kind's game program (common/process/game_program.h), one class per way it fails.
inline constexpr const char* kProgramFailedToStart = "program_failed_to_start";
inline constexpr const char* kProgramExited = "program_exited";
inline constexpr const char* kProgramTimeout = "program_timeout";
inline constexpr const char* kProgramNotJson = "program_not_json";
inline constexpr const char* kProgramWrongId = "program_wrong_id";
inline constexpr const char* kProgramBadGoals = "program_bad_goals";
inline constexpr const char* kProgramError = "program_error";
// Not the game's fault: the worker cancelled it (it is stopping). The master re-queues the job
// without counting the attempt against it.
inline constexpr const char* kAbandoned = "abandoned";
// Not the game's fault either: the master no longer wants the job (wire::Cancel), so the
// worker dropped it or ended its game early and sends this in place of an outcome.
inline constexpr const char* kCancelled = "cancelled";
}  // namespace failure

class GameFailure : public std::runtime_error {
 public:
  GameFailure(std::string kind, const std::string& detail)
      : std::runtime_error(detail), kind_(std::move(kind)) {}
  const std::string& kind() const { return kind_; }

 private:
  std::string kind_;
};

// What a runner throws from a game that MatchRunner::Cancel ended.
inline GameFailure Cancelled() {
  return GameFailure(failure::kAbandoned, "cancelled: the worker is stopping");
}

}  // namespace dca
