// Text renderings of a tournament (`dca-master tournament`, `dca-master table` on a tournament
// database) and the opponent-weights file a search can use. Pure functions but the file write.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "master/query/formats.h"
#include "master/tournament/results.h"

namespace dca {

// table     the payoff matrix (mean goal difference of row against column, 5 decimals), the
//           points table with both weights and the Nash rating, and a line about the solve
// csv       one line per team: record, weights, Nash rating, then its payoff row (vs_<team>)
// json      one object: teams, payoff, std_error, games (matrices), records, nash
// markdown  the payoff matrix and the points table
std::string FormatTournament(const TournamentResults& results, const TournamentSummary& summary,
                             Format format);

// {"opponents": [...]}: the stored config's opponents (effective form) with `weights` in place
// of theirs, so the fragment replaces a config's "opponents" as it is.
nlohmann::json WeightsFragment(const nlohmann::json& stored_config,
                               const std::vector<double>& weights);

class FileExistsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `text` to `file` atomically: a temporary file in the same folder, flushed, then
// renamed over it. Throws FileExistsError when the file exists and `force` is false.
void WriteFileAtomically(const std::filesystem::path& file, const std::string& text, bool force);

}  // namespace dca
