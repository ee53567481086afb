#include "master/tournament/results.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "common/config.h"

namespace dca {

void AddDuel(TournamentResults& results, int a, int b, int goals_a, int goals_b) {
  results.pairs.at(a).at(b).AddGame(goals_a, goals_b);
  results.pairs.at(b).at(a).AddGame(goals_b, goals_a);
}

TournamentSummary Summarise(const TournamentResults& results, const NashOptions& options) {
  const size_t n = results.teams.size();
  TournamentSummary s;
  s.payoff.assign(n, std::vector<double>(n, 0.0));
  s.std_error.assign(n, std::vector<double>(n, 0.0));
  s.records.assign(n, TeamRecord{});
  s.complete = true;
  int64_t total_points = 0;
  for (size_t i = 0; i < n; ++i) {
    TeamRecord& r = s.records[i];
    RunningStats all;
    for (size_t j = 0; j < n; ++j) {
      if (i == j) {
        continue;
      }
      const OpponentResult& pair = results.pairs[i][j];
      s.payoff[i][j] = pair.goal_diff.mean();
      s.std_error[i][j] = pair.goal_diff.std_error();
      s.complete = s.complete && pair.games() >= results.games;
      r.wins += pair.wins;
      r.draws += pair.draws;
      r.losses += pair.losses;
      all.Merge(pair.goal_diff);
    }
    r.games = all.count();
    r.goal_diff = all.mean();
    r.points = 3 * r.wins + r.draws;
    total_points += r.points;
  }
  if (total_points == 0) {
    throw std::invalid_argument("the tournament has no game yet");
  }
  for (const TeamRecord& r : s.records) {
    s.points_weights.push_back(static_cast<double>(r.points) / static_cast<double>(total_points));
  }
  const auto start = std::chrono::steady_clock::now();
  s.nash = MaxEntropyNash(s.payoff, options);
  s.nash_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The solver is exact to about 1e-9 (its tolerances, docs/evaluation.md); the digits below
  // that are rounding noise that would differ between builds, so they are not reported.
  const auto round = [](double x) { return std::round(x * 1e7) / 1e7 + 0.0; };
  for (double& w : s.nash.weights) {
    w = round(w);
  }
  for (double& r : s.nash.rating) {
    r = round(r);
  }
  s.nash.entropy = round(s.nash.entropy);
  s.nash.value = round(s.nash.value);
  return s;
}

namespace {

// The teams of a tournament's config, and no games yet.
TournamentResults NoGames(const nlohmann::json& stored_config) {
  TournamentResults results;
  const Config config = ParseConfig(stored_config, ".");
  results.run = config.name;
  results.games = config.tournament ? config.tournament->games : 0;
  for (const OpponentConfig& o : config.opponents) {
    results.teams.push_back(o.name);
  }
  const size_t n = results.teams.size();
  results.pairs.assign(n, std::vector<OpponentResult>(n));
  return results;
}

}  // namespace

TournamentResults TournamentFromTotals(const nlohmann::json& stored_config,
                                       const std::vector<OutcomeTotals>& totals) {
  TournamentResults results = NoGames(stored_config);
  const size_t n = results.teams.size();
  for (const OutcomeTotals& t : totals) {
    const size_t a = static_cast<size_t>(t.test), b = static_cast<size_t>(t.opponent);
    if (t.test < 0 || t.opponent < 0 || a >= n || b >= n || a == b) {
      continue;
    }
    results.pairs[a][b].Merge(t.result());
    // The same games from b's side: its wins are a's losses, the differences change sign.
    results.pairs[b][a].Merge(OpponentResult::FromTotals(t.losses, t.draws, t.wins,
                                                         -t.goal_diff_sum, t.goal_diff_squares));
  }
  return results;
}

TournamentResults ReadTournament(const RunStore& store) {
  TournamentResults results;
  store.ReadConsistently([&] {
    const std::optional<nlohmann::json> kind = store.Info("kind");
    const std::optional<nlohmann::json> stored = store.StoredConfig();
    if (!stored || !kind || *kind != "tournament") {
      throw StoreError(store.path().string() + ": holds no tournament (dca-master tournament)");
    }
    results = NoGames(*stored);
    JobFilter done;
    done.state = "done";
    store.ForEachJob(done, [&](const JobRecord& job) {
      AddDuel(results, static_cast<int>(job.match.test), job.match.opponent, job.outcome->goals_for,
              job.outcome->goals_against);
    });
  });
  return results;
}

}  // namespace dca
