#include "common/process/program_runner.h"

#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>

namespace dca {

namespace {

GameProgram::Options ProgramOptions(const ProgramGames& games, int slot) {
  GameProgram::Options options;
  const std::map<std::string, std::string, std::less<>> values = {{"slot", std::to_string(slot)},
                                                                  {"run", games.run}};
  for (const std::string& word : games.process.command) {
    options.argv.push_back(ExpandPlaceholders(word, values));
  }
  options.env = {"DCA_SLOT=" + std::to_string(slot), "DCA_RUN=" + games.run};
  options.timeout =
      std::chrono::milliseconds(static_cast<int64_t>(std::ceil(games.process.timeout_s * 1000.0)));
  options.registry = games.registry.get();
  return options;
}

void CheckTeamIndex(int64_t index, size_t teams, const char* noun) {
  if (index < 0 || static_cast<size_t>(index) >= teams) {
    throw std::invalid_argument("test " + std::to_string(index) + " does not exist; the run has " +
                                std::to_string(teams) + " " + noun);
  }
}

}  // namespace

ProgramGames MakeProgramGames(const Config& config, BatchGames batch) {
  ProgramGames games;
  games.process = config.process;
  games.run = config.name;
  games.elements = config.elements;
  for (const OpponentConfig& o : config.opponents) {
    games.opponents.push_back(o.name);
  }
  games.batch = batch;
  if (batch == BatchGames::kEvaluate) {
    games.variants = EvaluateOrDefault(config).variants;
  }
  return games;
}

nlohmann::json ProgramRequest(const ProgramGames& games, const MatchJob& job,
                              const std::string& id) {
  if (job.opponent < 0 || static_cast<size_t>(job.opponent) >= games.opponents.size()) {
    throw std::invalid_argument("opponent " + std::to_string(job.opponent) +
                                " does not exist; the run has " +
                                std::to_string(games.opponents.size()) + " opponents");
  }
  nlohmann::json request = {{"id", id},
                            {"design", job.design.order()},
                            {"opponent", games.opponents[job.opponent]},
                            {"opponent_index", job.opponent},
                            {"seed", job.seed},
                            {"game", job.game_index},
                            {"test", job.test},
                            {"side", job.side == Side::kLeft ? "left" : "right"}};
  if (games.batch == BatchGames::kTournament) {
    // A round robin among the opponents: team `test` plays opponent `opponent`; no design.
    CheckTeamIndex(job.test, games.opponents.size(), "teams");
    if (job.test == job.opponent) {
      throw std::invalid_argument("team " + std::to_string(job.test) + " cannot play itself");
    }
    request.erase("design");
    request["team"] = games.opponents[static_cast<size_t>(job.test)];
    request["team_index"] = job.test;
    return request;
  }
  job.design.Validate(games.elements);
  if (games.batch == BatchGames::kEvaluate) {
    CheckTeamIndex(job.test, games.variants.size(), "variants");
    const BatchVariant& variant = games.variants[static_cast<size_t>(job.test)];
    request["variant"] = variant.name;
    if (variant.strength) {
      request["strength"] = *variant.strength;
    }
  }
  return request;
}

ProgramRunner::ProgramRunner(std::shared_ptr<const ProgramGames> games, int slot)
    : games_(std::move(games)), program_(ProgramOptions(*games_, slot)) {}

GameOutcome ProgramRunner::Play(const MatchJob& job) {
  // In process a game has no job id; its test, opponent and game index name it as uniquely,
  // and alike on every attempt.
  const std::string id = job.id != 0
                             ? std::to_string(job.id)
                             : std::to_string(job.test) + "." + std::to_string(job.opponent) + "." +
                                   std::to_string(job.game_index);
  return program_.Play(ProgramRequest(*games_, job, id));
}

}  // namespace dca
