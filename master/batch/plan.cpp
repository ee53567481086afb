#include "master/batch/plan.h"

#include "master/evaluation/sharding.h"
#include "master/run.h"

namespace dca {
namespace {

int GamesOrThrow(std::optional<int> games, int fallback) {
  if (!games) {
    return fallback;
  }
  if (*games < 2) {
    throw PlanError("--games: expected a number of games >= 2 (a standard error needs two), got " +
                    std::to_string(*games));
  }
  return *games;
}

void RequireGames(const Config& config) {
  if (config.evaluation_kind == "table") {
    throw ConfigError("evaluation.kind",
                      "a batch plays games: \"surrogate\" or \"rcss\", not \"table\"");
  }
}

}  // namespace

Config EvaluatePlan(const Config& config, const EvaluateOverrides& overrides) {
  RequireGames(config);
  Config plan = config;
  EvaluateConfig evaluate = EvaluateOrDefault(config);
  evaluate.games = GamesOrThrow(overrides.games, evaluate.games);
  if (overrides.design) {
    BatchVariant variant;
    variant.name = "design";
    try {
      variant.design = DesignPoint::Parse(*overrides.design, config.elements);
    } catch (const std::invalid_argument& e) {
      throw PlanError(std::string("--design: ") + e.what());
    }
    evaluate.variants = {variant};
  }
  plan.evaluate = evaluate;
  plan.tournament.reset();
  plan.effective["evaluate"] = EvaluateJson(evaluate);
  plan.effective.erase("tournament");
  return plan;
}

Config TournamentPlan(const Config& config, std::optional<int> games) {
  CheckTournament(config);
  Config plan = config;
  TournamentConfig tournament = config.tournament.value_or(TournamentConfig{});
  tournament.games = GamesOrThrow(games, tournament.games);
  plan.tournament = tournament;
  plan.evaluate.reset();
  plan.effective["tournament"] = TournamentJson(tournament);
  plan.effective.erase("evaluate");
  return plan;
}

std::vector<MatchJob> ShardTournament(const Config& plan) {
  std::vector<MatchJob> jobs;
  const int teams = static_cast<int>(plan.opponents.size());
  for (int i = 0; i < teams; ++i) {
    for (int j = i + 1; j < teams; ++j) {
      for (int g = 0; g < plan.tournament->games; ++g) {
        MatchJob job;
        job.test = i;
        job.opponent = j;
        job.game_index = g;
        job.seed = GameSeed(plan.seed, j, g);
        job.side = SideOfGame(plan, g);
        job.design = plan.initial;  // unused by either team; stored for the jobs table
        jobs.push_back(std::move(job));
      }
    }
  }
  return jobs;
}

nlohmann::json BatchRunnerSpec(const Config& plan, const std::string& kind) {
  nlohmann::json spec = RunnerSpec(plan);
  spec["games"] = kind;
  return spec;
}

}  // namespace dca
