#include "worker/runner_factory.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "common/config.h"
#include "common/surrogate.h"
#include "worker/runners/game_failure.h"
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
};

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
    GameOutcome outcome = games_->model.Play(job);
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
    throw GameFailure(failure::kAbandoned, "cancelled: the worker is stopping");
  }

  void Cancel() override { cancelled_.store(true); }

 private:
  std::shared_ptr<const SurrogateGames> games_;
  std::atomic<bool> cancelled_{false};
};

class SurrogateFactory : public RunnerFactory {
 public:
  SurrogateFactory(double cores_per_game, const Config& config)
      : cores_per_game_(cores_per_game),
        games_(std::make_shared<const SurrogateGames>(
            SurrogateGames{SurrogateModel(config.surrogate, config.opponents), config.elements,
                           static_cast<int>(config.opponents.size()),
                           std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(config.surrogate.game_seconds))})) {}

  const std::string& kind() const override { return kind_; }
  double cores_per_game() const override { return cores_per_game_; }
  std::unique_ptr<MatchRunner> NewRunner() const override {
    return std::make_unique<PacedSurrogateRunner>(games_);
  }

 private:
  std::string kind_ = "surrogate";
  double cores_per_game_;
  std::shared_ptr<const SurrogateGames> games_;
};

class RcssFactory : public RunnerFactory {
 public:
  RcssFactory(double cores_per_game, std::shared_ptr<const RcssGames> games)
      : cores_per_game_(cores_per_game), games_(std::move(games)) {}

  const std::string& kind() const override { return kind_; }
  double cores_per_game() const override { return cores_per_game_; }
  std::unique_ptr<MatchRunner> NewRunner() const override {
    return std::make_unique<RcssRunner>(games_);
  }

 private:
  std::string kind_ = "rcss";
  double cores_per_game_;
  std::shared_ptr<const RcssGames> games_;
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

}  // namespace

std::vector<std::string> RunnerKinds() {
  return {"surrogate", "rcss"};
}

std::shared_ptr<const RunnerFactory> MakeRunnerFactory(const json& spec) {
  if (!spec.is_object()) {
    throw RunnerSpecError("runner: expected an object");
  }
  const auto kind = spec.find("kind");
  if (kind == spec.end() || !kind->is_string()) {
    throw RunnerSpecError("runner.kind: expected a string");
  }
  if (*kind == "surrogate") {
    const double cores_per_game = CoresPerGame(spec, 1.0);
    try {
      return std::make_shared<SurrogateFactory>(cores_per_game, ParseRunConfig(spec));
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
      return std::make_shared<RcssFactory>(cores_per_game, MakeRcssGames(config));
    } catch (const std::exception& e) {
      throw RunnerSpecError(std::string("runner.config: ") + e.what());
    }
  }
  throw RunnerSpecError("runner.kind: this worker plays surrogate and rcss games, not \"" +
                        kind->get<std::string>() + "\"");
}

}  // namespace dca::worker
