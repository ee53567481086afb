// What a batch evaluation or a tournament plays, as a config: the `evaluate` or `tournament`
// section resolved (command-line overrides applied) into the effective config that is stored
// with the run and sent to the workers, and the jobs of a tournament. docs/evaluation.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/config.h"
#include "common/match.h"

namespace dca {

// Thrown for a bad command-line override; what() names the option ("--design: ...").
class PlanError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct EvaluateOverrides {
  std::optional<std::string> design;  // --design: one variant "design" instead of the list
  std::optional<int> games;           // --games
};

// The config of `dca-master evaluate`: evaluate resolved (with its defaults when the config has
// none), tournament dropped. Throws PlanError for a bad override, ConfigError (naming the JSON
// path) for a config that cannot be evaluated.
Config EvaluatePlan(const Config& config, const EvaluateOverrides& overrides);

// The config of `dca-master tournament`: tournament resolved, evaluate dropped. Throws as
// EvaluatePlan; CheckTournament's errors too.
Config TournamentPlan(const Config& config, std::optional<int> games);

// Every pair i < j of the pool, `tournament.games` games each: test i, opponent j, game g with
// the seed of (run seed, j, g) and sides alternating by game (i left in even games), so team i
// plays from the optimised team's side.
std::vector<MatchJob> ShardTournament(const Config& plan);

// Runner spec for the workers: RunnerSpec plus "games": "evaluate" or "tournament".
nlohmann::json BatchRunnerSpec(const Config& plan, const std::string& kind);

}  // namespace dca
