// A round robin's results and what follows from them: the payoff matrix (mean goal difference
// of row against column), each team's record and points, and opponent weights by two rules,
// proportional to points (the paper's) and Nash averaging (master/tournament/nash.h).
#pragma once

#include <string>
#include <vector>

#include "common/config.h"
#include "common/statistics.h"
#include "master/store/run_store.h"
#include "master/tournament/nash.h"

namespace dca {

struct TournamentResults {
  std::string run;
  int games = 0;  // asked per pair
  std::vector<std::string> teams;
  // pairs[i][j]: the games between i and j from i's side (each game is in both [i][j] and
  // [j][i], mirrored); the diagonal is empty.
  std::vector<std::vector<OpponentResult>> pairs;
};

// Accumulates one game of team a against team b (goals from a's side).
void AddDuel(TournamentResults& results, int a, int b, int goals_a, int goals_b);

struct TeamRecord {
  int64_t games = 0, wins = 0, draws = 0, losses = 0;
  int64_t points = 0;      // 3 per win, 1 per draw
  double goal_diff = 0.0;  // mean per game, over all its games
};

struct TournamentSummary {
  std::vector<std::vector<double>> payoff;     // mean goal difference, row against column
  std::vector<std::vector<double>> std_error;  // of each payoff entry
  std::vector<TeamRecord> records;
  std::vector<double> points_weights;  // points / sum of points
  // The max-entropy Nash equilibrium; weights, rating, entropy and value rounded to 7 decimals
  // (the solver's noise lies below).
  NashResult nash;
  double nash_seconds = 0.0;  // how long the solver took
  bool complete = false;      // every pair has its games
};

// Throws std::invalid_argument without a game at all.
TournamentSummary Summarise(const TournamentResults& results, const NashOptions& options = {});

// The tournament stored in a run database (jobs of test i, opponent j are games of i against j).
// Throws StoreError when the store holds no tournament.
TournamentResults ReadTournament(const RunStore& store);

// The same from the store's job totals (RunStore::LoadOutcomeTotals), which `serve` reads
// without reading every game; `stored_config` is the tournament's effective config.
TournamentResults TournamentFromTotals(const nlohmann::json& stored_config,
                                       const std::vector<OutcomeTotals>& totals);

// The payoff matrix among config.opponents (in their order) of the round robin that
// config.fitness.tournament names: a `dca-master tournament` database, or the JSON of its
// `table --format json`. Throws ConfigError naming fitness.tournament when the file is missing or
// neither, holds other teams than the opponents, or is not complete.
std::vector<std::vector<double>> LoadTournamentPayoff(const Config& config);

}  // namespace dca
