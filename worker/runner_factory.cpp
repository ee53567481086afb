#include "worker/runner_factory.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "common/config.h"
#include "common/process/game_failure.h"
#include "common/process/program_runner.h"
#include "common/surrogate.h"
#include "worker/runners/rcss_runner.h"

namespace dca::worker {

namespace {

using nlohmann::json;

// What every surrogate game of a run needs. The model is const and pure, so all slot threads
// share one.
struct SurrogateGames {
  SurrogateModel model;
  std::vector<Element> elements;
  int opponents = 0;
  std::chrono::steady_clock::duration game_time{};  // surrogate.game_seconds
  BatchGames batch = BatchGames::kSearch;
  std::vector<BatchVariant> variants;  // kEvaluate: by test index
};

// The job's test index must name a variant (evaluate) or a team of the pool (tournament) that
// is not its opponent: anything else does not belong to the run.
void CheckBatchJob(BatchGames batch, const MatchJob& job, size_t teams) {
  if (batch == BatchGames::kSearch) {
    return;
  }
  if (job.test < 0 || static_cast<size_t>(job.test) >= teams) {
    throw std::invalid_argument("test " + std::to_string(job.test) +
                                " does not exist; the run has " + std::to_string(teams) +
                                (batch == BatchGames::kEvaluate ? " variants" : " teams"));
  }
  if (batch == BatchGames::kTournament && job.test == job.opponent) {
    throw std::invalid_argument("team " + std::to_string(job.test) + " cannot play itself");
  }
}

// A surrogate game that lasts game_seconds of wall time, as a real game would.
class PacedSurrogateRunner : public MatchRunner {
 public:
  explicit PacedSurrogateRunner(std::shared_ptr<const SurrogateGames> games)
      : games_(std::move(games)) {}

  GameOutcome Play(const MatchJob& job) override {
    const auto start = std::chrono::steady_clock::now();
    // The model indexes its arrays by rank and element: a design that is not a permutation
    // of the run's elements must fail the game (std::invalid_argument), not read past them.
    job.design.Validate(games_->elements);
    if (job.opponent >= games_->opponents) {
      throw std::invalid_argument("opponent " + std::to_string(job.opponent) +
                                  " does not exist; the run has " +
                                  std::to_string(games_->opponents) + " opponents");
    }
    const SurrogateGames& g = *games_;
    CheckBatchJob(
        g.batch, job,
        g.batch == BatchGames::kEvaluate ? g.variants.size() : static_cast<size_t>(g.opponents));
    GameOutcome outcome;
    if (g.batch == BatchGames::kTournament) {
      outcome = g.model.PlayDuel(job);
    } else if (g.batch == BatchGames::kEvaluate && g.variants[job.test].strength) {
      outcome = g.model.PlayAtStrength(job, *g.variants[job.test].strength);
    } else {
      outcome = g.model.Play(job);
    }
    // Sleeps out the game in short steps, so that a cancelled game ends at once.
    const auto end = start + games_->game_time;
    while (!cancelled_.load()) {
      const auto now = std::chrono::steady_clock::now();
      if (now >= end) {
        return outcome;
      }
      std::this_thread::sleep_for(
          std::min<std::chrono::steady_clock::duration>(end - now, std::chrono::milliseconds(20)));
    }
    throw Cancelled();
  }

  void Cancel() override { cancelled_.store(true); }

 private:
  std::shared_ptr<const SurrogateGames> games_;
  std::atomic<bool> cancelled_{false};
};

class SurrogateFactory : public RunnerFactory {
 public:
  SurrogateFactory(double cores_per_game, const Config& config, BatchGames batch)
      : cores_per_game_(cores_per_game),
        games_(std::make_shared<const SurrogateGames>(
            SurrogateGames{SurrogateModel(config.surrogate, config.opponents), config.elements,
                           static_cast<int>(config.opponents.size()),
                           std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(config.surrogate.game_seconds)),
                           batch, EvaluateOrDefault(config).variants})) {}

  const std::string& kind() const override { return kind_; }
  double cores_per_game() const override { return cores_per_game_; }
  std::unique_ptr<MatchRunner> NewRunner(int /*slot*/) const override {
    return std::make_unique<PacedSurrogateRunner>(games_);
  }

 private:
  std::string kind_ = "surrogate";
  double cores_per_game_;
  std::shared_ptr<const SurrogateGames> games_;
};

// Batch games on rcss: the same games, but the team of the job's test index in the place of
// the optimised team (a variant's command, or a team of the pool in a tournament).
class BatchRcssRunner : public MatchRunner {
 public:
  BatchRcssRunner(BatchGames batch, const std::vector<std::shared_ptr<const RcssGames>>& games)
      : batch_(batch) {
    for (const auto& g : games) {
      runners_.push_back(std::make_unique<RcssRunner>(g));
    }
  }

  GameOutcome Play(const MatchJob& job) override {
    CheckBatchJob(batch_, job, runners_.size());
    return runners_[job.test]->Play(job);
  }

  void Cancel() override {
    for (const auto& runner : runners_) {
      runner->Cancel();
    }
  }

 private:
  BatchGames batch_;
  std::vector<std::unique_ptr<RcssRunner>> runners_;
};

class RcssFactory : public RunnerFactory {
 public:
  RcssFactory(double cores_per_game, std::shared_ptr<const RcssGames> games, const Config& config,
              BatchGames batch)
      : cores_per_game_(cores_per_game), games_(std::move(games)), batch_(batch) {
    // Copies share the child registry (a shared_ptr), so the worker still reaps every game.
    if (batch == BatchGames::kEvaluate) {
      for (const BatchVariant& variant : EvaluateOrDefault(config).variants) {
        auto g = std::make_shared<RcssGames>(*games_);
        if (variant.team) {
          g->rcss.team = *variant.team;
          g->rcss.design_delivery = variant.design_delivery;
        }
        by_test_.push_back(std::move(g));
      }
    } else if (batch == BatchGames::kTournament) {
      for (const OpponentConfig& o : config.opponents) {
        auto g = std::make_shared<RcssGames>(*games_);
        g->rcss.team = config.rcss.opponents.at(o.name);
        by_test_.push_back(std::move(g));
      }
    }
  }

  const std::string& kind() const override { return kind_; }
  double cores_per_game() const override { return cores_per_game_; }
  std::unique_ptr<MatchRunner> NewRunner(int /*slot*/) const override {
    if (batch_ != BatchGames::kSearch) {
      return std::make_unique<BatchRcssRunner>(batch_, by_test_);
    }
    return std::make_unique<RcssRunner>(games_);
  }

 private:
  std::string kind_ = "rcss";
  double cores_per_game_;
  std::shared_ptr<const RcssGames> games_;
  BatchGames batch_;
  std::vector<std::shared_ptr<const RcssGames>> by_test_;
};

// Games from the config's program: one per slot, each started at its slot's first game.
class ProgramFactory : public RunnerFactory {
 public:
  ProgramFactory(double cores_per_game, const Config& config, BatchGames batch)
      : cores_per_game_(cores_per_game),
        games_(std::make_shared<const ProgramGames>(MakeProgramGames(config, batch))) {}

  const std::string& kind() const override { return kind_; }
  double cores_per_game() const override { return cores_per_game_; }
  std::unique_ptr<MatchRunner> NewRunner(int slot) const override {
    return std::make_unique<ProgramRunner>(games_, slot);
  }

 private:
  std::string kind_ = "process";
  double cores_per_game_;
  std::shared_ptr<const ProgramGames> games_;
};

// The effective config of the run; its file names mean nothing on this machine, so "." is
// as good a folder as any.
Config ParseRunConfig(const json& spec) {
  const auto config = spec.find("config");
  if (config == spec.end()) {
    throw RunnerSpecError("runner.config: missing");
  }
  try {
    return ParseConfig(*config, ".");
  } catch (const std::exception& e) {
    // ConfigError names the JSON path; the model's own checks name what they reject.
    throw RunnerSpecError(std::string("runner.config: ") + e.what());
  }
}

double CoresPerGame(const json& spec, double fallback) {
  const auto it = spec.find("cores_per_game");
  if (it == spec.end()) {
    return fallback;
  }
  if (!it->is_number() || !(it->get<double>() > 0.0) || !(it->get<double>() < 1e6)) {
    throw RunnerSpecError("runner.cores_per_game: expected a number > 0, got " + it->dump());
  }
  return it->get<double>();
}

BatchGames ParseBatchGames(const json& spec) {
  const auto games = spec.find("games");
  if (games == spec.end()) {
    return BatchGames::kSearch;
  }
  if (*games == "evaluate") {
    return BatchGames::kEvaluate;
  }
  if (*games == "tournament") {
    return BatchGames::kTournament;
  }
  throw RunnerSpecError("runner.games: expected \"evaluate\" or \"tournament\", got " +
                        games->dump());
}

}  // namespace

std::vector<std::string> RunnerKinds() {
  return {"surrogate", "rcss", "process"};
}

std::shared_ptr<const RunnerFactory> MakeRunnerFactory(const json& spec) {
  if (!spec.is_object()) {
    throw RunnerSpecError("runner: expected an object");
  }
  const auto kind = spec.find("kind");
  if (kind == spec.end() || !kind->is_string()) {
    throw RunnerSpecError("runner.kind: expected a string");
  }
  const BatchGames batch = ParseBatchGames(spec);
  if (*kind == "surrogate") {
    const double cores_per_game = CoresPerGame(spec, 1.0);
    try {
      return std::make_shared<SurrogateFactory>(cores_per_game, ParseRunConfig(spec), batch);
    } catch (const RunnerSpecError&) {
      throw;
    } catch (const std::exception& e) {
      throw RunnerSpecError(std::string("runner.config: ") + e.what());
    }
  }
  if (*kind == "rcss") {
    const Config config = ParseRunConfig(spec);
    if (config.evaluation_kind != "rcss") {
      throw RunnerSpecError("runner.config: evaluation.kind is \"" + config.evaluation_kind +
                            "\", not \"rcss\"");
    }
    const double cores_per_game = CoresPerGame(spec, config.rcss.cores_per_game);
    try {
      return std::make_shared<RcssFactory>(cores_per_game, MakeRcssGames(config), config, batch);
    } catch (const std::exception& e) {
      throw RunnerSpecError(std::string("runner.config: ") + e.what());
    }
  }
  if (*kind == "process") {
    const Config config = ParseRunConfig(spec);
    if (config.evaluation_kind != "process") {
      throw RunnerSpecError("runner.config: evaluation.kind is \"" + config.evaluation_kind +
                            "\", not \"process\"");
    }
    return std::make_shared<ProgramFactory>(CoresPerGame(spec, config.process.cores_per_game),
                                            config, batch);
  }
  throw RunnerSpecError("runner.kind: this worker plays surrogate, rcss and process games, not \"" +
                        kind->get<std::string>() + "\"");
}

}  // namespace dca::worker
