// What rcssserver prints about a game, read line by line from its stdout and stderr: players
// connected per team, the first player lost, the end of the match, the "Game Results:" block,
// and the errors that stop it at start. Pure: no I/O, so it is tested on real output lines.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace dca::worker {

// The result block rcssserver prints when it exits (after the match, or on SIGTERM).
struct ServerResult {
  std::optional<std::string> left;  // nullopt when it printed null: the team never connected
  std::optional<std::string> right;
  int left_score = 0;
  int right_score = 0;
  std::optional<std::pair<int, int>> penalties;  // scored in the shoot-out, left and right
};

class ServerOutput {
 public:
  // One line without its newline; surrounding whitespace is ignored.
  void Feed(std::string_view line);

  // Team names in the order their first player connected: rcssserver gives the first team
  // the left side.
  const std::vector<std::string>& teams() const { return teams_; }
  // Distinct uniform numbers of `team` that connected so far.
  int players(const std::string& team) const;
  // A player lost ("A player disconnected : (TEAM n)") before the match ended, as "TEAM n".
  const std::optional<std::string>& lost_player() const { return lost_player_; }
  // "Waiting after end of match": the match was played to its end.
  bool ended() const { return ended_; }
  // Set once the block's score line was read.
  const std::optional<ServerResult>& result() const { return result_; }

  // Lines of a rejected parameter ("cmd line args: 0: error: ..."), as rcssserver wrote them.
  const std::vector<std::string>& parameter_errors() const { return parameter_errors_; }
  // "Error initializing sockets: port=N. Address already in use": another game got there.
  bool ports_in_use() const { return ports_in_use_; }
  // "Waiting too long for clients! Exiting": in synch mode a client stopped answering.
  bool gave_up_on_clients() const { return gave_up_on_clients_; }
  // The last lines seen, oldest first, for failure details.
  std::string Tail(size_t lines = 8) const;

 private:
  void FeedResultBlock(const std::string& line);

  std::vector<std::string> teams_;
  std::map<std::string, std::set<int>> players_;
  std::optional<std::string> lost_player_;
  bool ended_ = false;
  bool in_result_block_ = false;
  std::optional<std::pair<std::optional<std::string>, std::optional<std::string>>> result_names_;
  std::optional<ServerResult> result_;
  std::vector<std::string> parameter_errors_;
  bool ports_in_use_ = false;
  bool gave_up_on_clients_ = false;
  std::vector<std::string> tail_;
};

}  // namespace dca::worker
