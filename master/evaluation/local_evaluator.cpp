#include "master/evaluation/local_evaluator.h"

#include <chrono>
#include <exception>
#include <optional>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "master/evaluation/sharding.h"

namespace dca {

std::optional<GameOutcome> LocalEvaluator::PlayWithRetries(const MatchJob& job) {
  // As the broker treats a failed game: tried again up to transport.max_attempts, then left
  // out if the config allows failed games, else the end of the run.
  const int attempts = config_.transport.max_attempts;
  for (int attempt = 1;; ++attempt) {
    try {
      return runner_.Play(job);
    } catch (const std::exception& e) {
      const std::string game = "test " + std::to_string(job.test) + " opponent " +
                               std::to_string(job.opponent) + " game " +
                               std::to_string(job.game_index);
      if (attempt < attempts) {
        spdlog::warn("{}: attempt {} of {} failed: {}", game, attempt, attempts, e.what());
        continue;
      }
      if (config_.transport.allow_failed_games) {
        spdlog::warn("{}: failed {} times, left out: {}", game, attempts, e.what());
        return std::nullopt;
      }
      throw std::runtime_error(game + " failed " + std::to_string(attempts) +
                               " times (transport.max_attempts): " + e.what());
    }
  }
}

Evaluation LocalEvaluator::Evaluate(const EvaluationRequest& request) {
  using Clock = std::chrono::steady_clock;
  const std::vector<MatchJob> jobs = ShardTest(config_, request);
  GamePool pool(config_, request);
  const Clock::time_point start = Clock::now();
  Clock::time_point last_report = start;
  size_t played = 0;
  for (const MatchJob& job : jobs) {
    if (const std::optional<GameOutcome> outcome = PlayWithRetries(job)) {
      pool.Add(job, *outcome);
    }
    ++played;
    const Clock::time_point now = Clock::now();
    if (now - last_report > std::chrono::seconds(2)) {
      last_report = now;
      const double seconds = std::chrono::duration<double>(now - start).count();
      const double rate = static_cast<double>(played) / seconds;
      spdlog::info("test {}: {}/{} games, {:.0f} games/s, ETA {:.0f} s", request.test, played,
                   jobs.size(), rate, static_cast<double>(jobs.size() - played) / rate);
    }
  }
  return pool.Finish();
}

}  // namespace dca
