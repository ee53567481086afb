#include "master/tournament/results.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <spdlog/fmt/ranges.h>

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

namespace {

// A round robin as read from its file: teams, the payoff among them, and what it lacks.
struct RoundRobin {
  std::vector<std::string> teams;
  std::vector<std::vector<double>> payoff;
  std::string incomplete;  // empty when every pair has its games
};

RoundRobin FromDatabase(const std::filesystem::path& file) {
  const RunStore store = RunStore::Open(file, RunStore::Mode::kReadOnly);
  const TournamentResults results = ReadTournament(store);
  RoundRobin out;
  out.teams = results.teams;
  int missing = 0;
  for (size_t i = 0; i < results.teams.size(); ++i) {
    for (size_t j = i + 1; j < results.teams.size(); ++j) {
      missing += results.pairs[i][j].games() < results.games;
    }
  }
  if (missing > 0) {
    out.incomplete = std::to_string(missing) + " pairs of teams have fewer than their " +
                     std::to_string(results.games) + " games";
    return out;
  }
  out.payoff = Summarise(results).payoff;
  return out;
}

RoundRobin FromJson(const nlohmann::json& document) {
  RoundRobin out;
  out.teams = document.at("teams").get<std::vector<std::string>>();
  if (!document.at("complete").get<bool>()) {
    out.incomplete = "its \"complete\" is false";
    return out;
  }
  const nlohmann::json& payoff = document.at("payoff");
  const size_t n = out.teams.size();
  if (payoff.size() != n) {
    throw std::invalid_argument("\"payoff\" has " + std::to_string(payoff.size()) + " rows for " +
                                std::to_string(n) + " teams");
  }
  out.payoff.assign(n, std::vector<double>(n, 0.0));
  for (size_t i = 0; i < n; ++i) {
    if (payoff[i].size() != n) {
      throw std::invalid_argument("\"payoff\" row " + std::to_string(i) + " has " +
                                  std::to_string(payoff[i].size()) + " entries for " +
                                  std::to_string(n) + " teams");
    }
    for (size_t j = 0; j < n; ++j) {
      if (i != j) {
        out.payoff[i][j] = payoff[i][j].get<double>();
      }
    }
  }
  return out;
}

}  // namespace

std::vector<std::vector<double>> LoadTournamentPayoff(const Config& config) {
  const std::string path = "fitness.tournament";
  const std::filesystem::path& file = config.fitness.tournament;
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error)) {
    throw ConfigError(path, "file " + file.string() + " does not exist or is not a regular file");
  }
  RoundRobin round_robin;
  try {
    if (RunStore::IsRunDatabase(file)) {
      round_robin = FromDatabase(file);
    } else {
      std::ifstream in(file);
      round_robin = FromJson(nlohmann::json::parse(in));
    }
  } catch (const std::exception& e) {
    throw ConfigError(path, file.string() +
                                " is not a round robin: expected a `dca-master tournament` "
                                "database or its `table --format json` (" +
                                e.what() + ")");
  }
  if (!round_robin.incomplete.empty()) {
    throw ConfigError(path, file.string() + ": the round robin is not finished (" +
                                round_robin.incomplete +
                                "); finish it with the same "
                                "`dca-master tournament` command");
  }
  std::vector<std::string> opponents;
  for (const OpponentConfig& o : config.opponents) {
    opponents.push_back(o.name);
  }
  std::vector<size_t> column;  // round_robin's index of each opponent
  for (const std::string& name : opponents) {
    auto it = std::find(round_robin.teams.begin(), round_robin.teams.end(), name);
    if (it == round_robin.teams.end() || round_robin.teams.size() != opponents.size()) {
      throw ConfigError(
          path, fmt::format("{} is a round robin of {}, not of the opponents {}", file.string(),
                            fmt::join(round_robin.teams, ", "), fmt::join(opponents, ", ")));
    }
    column.push_back(static_cast<size_t>(it - round_robin.teams.begin()));
  }
  std::vector<std::vector<double>> payoff(opponents.size(),
                                          std::vector<double>(opponents.size(), 0.0));
  for (size_t i = 0; i < opponents.size(); ++i) {
    for (size_t j = 0; j < opponents.size(); ++j) {
      payoff[i][j] = round_robin.payoff[column[i]][column[j]];
    }
  }
  return payoff;
}

}  // namespace dca
