// The name rcssserver gives its game log when it closes it:
//   [<date>]<Left>[_<coach>]_<score>[_<penalties>[w]]-vs-<Right>[_<coach>]_<score>[...].rcg[.gz]
// with "null" for a team that never connected, "_<penalties>" and the winner's "w" only after a
// shoot-out from a draw. While the game runs the file is incomplete.rcg.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace dca::worker {

struct GameLogName {
  int left_score = 0;
  int right_score = 0;
  std::optional<std::pair<int, int>> penalties;
};

// Reads the scores from `file_name` (no directory), given the teams' names (nullopt: the team
// never connected, spelt "null"). Team names may hold '_' and '-', so they are matched as the
// literal names the server saw, not split at separators. When an online coach name makes the
// name ambiguous, the reading without a coach wins. nullopt if the name has another shape.
std::optional<GameLogName> ParseGameLogName(std::string_view file_name,
                                            const std::optional<std::string>& left,
                                            const std::optional<std::string>& right);

}  // namespace dca::worker
