#include "master/run.h"

#include <chrono>
#include <memory>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "common/process/program_runner.h"
#include "common/surrogate.h"
#include "master/broker/broker.h"
#include "master/evaluation/distributed_evaluator.h"
#include "master/evaluation/local_evaluator.h"
#include "master/evaluation/table_evaluator.h"
#include "master/query/formats.h"
#include "master/query/text.h"
#include "master/search/dca_search.h"
#include "master/workers.h"

namespace dca {

namespace {

// Answers the fixed-sample tests the database already holds from it, so a resumed search
// replays its own history; asks the real evaluator for the rest. (A staged test asks for its
// games stage by stage, so a sequential search replays from the stored games instead: the
// distributed evaluator finds them in the database, the surrogate plays them alike again.)
class ReplayingEvaluator : public Evaluator {
 public:
  ReplayingEvaluator(std::vector<TestRecord> stored, Evaluator& live)
      : stored_(std::move(stored)), live_(live) {}

  Evaluation Evaluate(const EvaluationRequest& request) override {
    if (request.test < static_cast<int>(stored_.size())) {
      const TestRecord& stored = stored_[request.test];
      if (stored.design != request.design) {
        throw std::runtime_error("the database's test " + std::to_string(request.test) +
                                 " evaluated " + stored.design.ToString() +
                                 " but the search now asks for " + request.design.ToString() +
                                 "; it was written by a different version of dca");
      }
      ++replayed_;
      return {stored.fitness, {}, {}, {}};
    }
    return live_.Evaluate(request);
  }
  int replayed() const { return replayed_; }

 private:
  std::vector<TestRecord> stored_;
  Evaluator& live_;
  int replayed_ = 0;
};

// Writes records to the store (SaveTest skips what a resumed run already stored, and keeps
// the latest stage of a staged test) and logs a line per test with the best so far.
class StoringObserver : public SearchObserver {
 public:
  // `budget`: the run's search.budget.games, 0 without a budget.
  StoringObserver(RunStore& store, size_t stored_tests, size_t stored_constraints, int64_t budget,
                  std::vector<std::string> opponents)
      : store_(store),
        opponents_(std::move(opponents)),
        stored_tests_(stored_tests),
        stored_constraints_(stored_constraints),
        budget_(budget) {}

  void OnTest(const TestRecord& test) override {
    const bool replayed = static_cast<size_t>(test.index) < stored_tests_;
    store_.SaveTest(test);
    if (static_cast<size_t>(test.index) >= tests_.size()) {
      tests_.resize(static_cast<size_t>(test.index) + 1);
    }
    const int64_t added = test.fitness.games - tests_[test.index].fitness.games;
    games_ += added;
    if (!replayed) {
      games_this_run_ += added;  // the rate: a resume's replayed games were played before
    }
    tests_[test.index] = test;
    best_ = *BestOfLatestPhase(tests_);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    spdlog::log(
        replayed ? spdlog::level::debug : spdlog::level::info,
        "test {:>3} phase {} [{}] {:+.5f} ± {:.5f} ({} games){}{} | best {:+.5f} (test "
        "{}) | {} games{}, {:.0f} games/s",
        test.index, test.phase, test.design.ToString(), test.fitness.goal_diff,
        test.fitness.std_error, test.fitness.games,
        test.temperature
            ? fmt::format(" T={:.2f} P={:.5f}", *test.temperature, test.acceptance.value_or(1.0))
            : "",
        test.mark.empty() ? ""
                          : " " + test.mark + (test.stopped.empty() ? "" : " | " + test.stopped),
        best_->fitness.goal_diff, best_->index, games_, BudgetNote(),
        static_cast<double>(games_this_run_) / std::max(seconds, 1e-9));
  }

  void OnConstraint(const InducedConstraint& c) override {
    if (constraints_seen_++ >= stored_constraints_) {
      store_.SaveConstraint(c);
    }
    if (c.added) {
      spdlog::info("constraint rho({}) < rho({}) from tests {} and {} (difference {:.5f} > {:.5f})",
                   c.constraint.before, c.constraint.after, c.test_better, c.test_worse,
                   c.difference, c.threshold);
    }
  }

  void OnWeights(const WeightsRecord& weights, const std::vector<TestRecord>& rescored) override {
    store_.SaveWeights(weights, rescored);  // at once: a kill leaves them as they were
    for (const TestRecord& test : rescored) {
      tests_.at(static_cast<size_t>(test.index)) = test;
    }
    if (!tests_.empty()) {
      best_ = *BestOfLatestPhase(tests_);
    }
    const bool replayed = static_cast<size_t>(weights.from_test) < stored_tests_;
    spdlog::log(replayed ? spdlog::level::debug : spdlog::level::info, "weights {}{}: {}{}",
                weights.number,
                weights.best < 0 ? std::string(" (the round robin alone)")
                                 : fmt::format(" from test {}'s row (team share {:.3f})",
                                               weights.best, weights.team_share),
                WeightsText(opponents_, weights.weights),
                rescored.empty() ? "" : fmt::format("; {} tests re-scored", rescored.size()));
  }

  // The best so far, and the budget's use with a budget, for the evaluator's progress line.
  std::string BestSoFar() const {
    const std::string best =
        best_ ? fmt::format("{:+.5f} (test {})", best_->fitness.goal_diff, best_->index) : "-";
    return best + (budget_ > 0 ? " | " + std::to_string(games_) + " games" + BudgetNote() : "");
  }

  void OnFinished(const TestRecord& best) override {
    store_.SetState("finished");
    spdlog::info("finished: best {} with {:+.5f} ± {:.5f} (test {})", best.design.ToString(),
                 best.fitness.goal_diff, best.fitness.std_error, best.index);
  }

 private:
  RunStore& store_;
  std::vector<std::string> opponents_;  // names, in config order
  size_t stored_tests_, stored_constraints_;
  size_t constraints_seen_ = 0;
  std::vector<TestRecord> tests_;  // by index, as last reported
  int64_t games_ = 0;
  // " of B (P%), the rest in about H": the budget's use and its end at this run's game rate.
  std::string BudgetNote() const {
    if (budget_ <= 0) {
      return "";
    }
    std::string note =
        fmt::format(" of {} ({:.1f}%)", budget_,
                    100.0 * static_cast<double>(games_) / static_cast<double>(budget_));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (games_this_run_ > 0 && seconds > 0.0) {
      const double left = static_cast<double>(std::max<int64_t>(budget_ - games_, 0));
      note += ", the rest in about " + HumanDuration(std::chrono::duration<double>(
                                           left * seconds / static_cast<double>(games_this_run_)));
    }
    return note;
  }

  int64_t budget_;
  std::optional<TestRecord> best_;
  int64_t games_this_run_ = 0;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Why `config` may not replace the stored budget, or "" when it may: only a model-guided
// search's budget grows (docs/statistics.md "A budget that grows"), and never shrinks.
std::string BudgetGrowthRefused(const nlohmann::json& stored, const Config& config) {
  const nlohmann::json& search = stored.at("search");
  const bool was_model = search.contains("model") && search["model"].value("enabled", false);
  if (!config.model.enabled || !was_model) {
    return "only a model-guided run's budget may change, and only grow";
  }
  const int64_t before = search.at("budget").at("games").get<int64_t>();
  if (config.budget.games < before) {
    return "the run's budget is " + std::to_string(before) + " games; it may grow, never shrink";
  }
  return "";
}

// A resumed run with dynamic Nash weights must weigh by the round robin it started with: the
// payoff it stored (info tournament) and the one config.fitness.tournament holds now.
void CheckSameTournament(const Config& config, const RunStore& store) {
  const std::optional<nlohmann::json> stored = store.Info("tournament");
  if (stored && *stored != nlohmann::json(config.fitness.tournament_payoff)) {
    throw ConfigError("fitness.tournament",
                      config.fitness.tournament.string() +
                          " is not the round robin this run started with: its payoff differs "
                          "from the one in the database; name that round robin to resume");
  }
}

}  // namespace

std::vector<std::string> DifferingPaths(const nlohmann::json& a, const nlohmann::json& b,
                                        const std::string& path) {
  if (a.is_object() && b.is_object()) {
    std::vector<std::string> differing;
    for (const auto& [key, value] : a.items()) {
      const std::string child = path.empty() ? key : path + "." + key;
      if (!b.contains(key)) {
        differing.push_back(child);
        continue;
      }
      for (std::string& d : DifferingPaths(value, b[key], child)) {
        differing.push_back(std::move(d));
      }
    }
    for (const auto& [key, value] : b.items()) {
      if (!a.contains(key)) {
        differing.push_back(path.empty() ? key : path + "." + key);
      }
    }
    return differing;
  }
  if (a.is_array() && b.is_array() && a.size() == b.size()) {
    std::vector<std::string> differing;
    for (size_t i = 0; i < a.size(); ++i) {
      for (std::string& d : DifferingPaths(a[i], b[i], path + "[" + std::to_string(i) + "]")) {
        differing.push_back(std::move(d));
      }
    }
    return differing;
  }
  if (a == b) {
    return {};
  }
  return {path.empty() ? "(whole config)" : path};
}

bool IsOperationalPath(const std::string& path) {
  // How games are carried out, not what they compute: ports, timeouts, logs, slots.
  for (const char* prefix :
       {"transport.", "logging.", "store", "rcss.cores_per_game", "rcss.host", "rcss.ports",
        "rcss.lock_dir", "rcss.work_dir", "rcss.isolation", "rcss.timeouts.", "rcss.logs.",
        "process.timeout_s", "process.cores_per_game"}) {
    if (path.starts_with(prefix)) {
      return true;
    }
  }
  return false;
}

void CheckSameRun(const Config& config, RunStore& store, const std::string& kind) {
  const std::optional<nlohmann::json> stored = store.StoredConfig();
  if (!stored) {
    store.SaveConfig(config.effective);
    if (kind != "search") {
      store.PutInfo("kind", kind);  // searches, older than the mark, carry none
    }
    return;
  }
  const std::optional<nlohmann::json> mark = store.Info("kind");
  const std::string stored_kind = mark && mark->is_string() ? mark->get<std::string>() : "search";
  if (stored_kind != kind) {
    const auto noun = [](const std::string& k) {
      return k == "evaluate" ? std::string("a batch evaluation") : "a " + k;
    };
    throw std::runtime_error("the database holds " + noun(stored_kind) + ", not " + noun(kind) +
                             "; use another --db");
  }
  std::string refused, allowed;
  bool grows = false;
  for (const std::string& path : DifferingPaths(*stored, config.effective)) {
    if (path == "search.budget.games") {
      const std::string why = BudgetGrowthRefused(*stored, config);
      if (why.empty()) {
        grows = true;
      } else {
        refused += "\n  " + path + " (" + why + ")";
      }
      continue;
    }
    (IsOperationalPath(path) ? allowed : refused) += "\n  " + path;
  }
  if (!refused.empty()) {
    throw std::runtime_error(
        "the database holds a run of a different config; these values differ:" + refused +
        "\nrun the same config to resume, or use another --db for a new run");
  }
  if (!allowed.empty()) {
    spdlog::info("resuming with changed operational settings:{}", allowed);
  }
  if (grows) {
    spdlog::info("the budget grows from {} to {} games: the search goes on from its {} tests",
                 stored->at("search").at("budget").at("games").get<int64_t>(), config.budget.games,
                 store.LoadTests().size());
    store.GrowBudget(config.effective);
  }
  if (store.State() == "stopped") {
    store.SetState("running");  // resumed
  }
}

nlohmann::json RunnerSpec(const Config& config) {
  if (config.evaluation_kind == "rcss") {
    return {{"kind", "rcss"},
            {"cores_per_game", config.rcss.cores_per_game},
            {"config", config.effective}};
  }
  if (config.evaluation_kind == "process") {
    return {{"kind", "process"},
            {"cores_per_game", config.process.cores_per_game},
            {"config", config.effective}};
  }
  // A surrogate game costs microseconds of CPU (or a sleep of game_seconds), so a worker runs
  // many per core: enough to hide the round trip to the master.
  return {{"kind", "surrogate"}, {"cores_per_game", 1.0 / 16}, {"config", config.effective}};
}

RunSummary RunSearch(const Config& config, RunStore& store, const RunOptions& options,
                     const std::atomic<bool>& stop) {
  if (config.fitness.dynamic_nash()) {
    CheckSameTournament(config, store);
  }
  CheckSameRun(config, store);
  if (config.fitness.dynamic_nash() && !store.Info("tournament")) {
    store.PutInfo("tournament", config.fitness.tournament_payoff);
  }
  // A budget that grew: the search plays its first budget's plan again, then each growth.
  Config grown = config;
  if (const std::optional<nlohmann::json> history = store.Info("budget_history");
      history && history->is_array()) {
    for (const nlohmann::json& step : *history) {
      grown.budget.grown_from.push_back(step.at("games").get<int64_t>());
    }
  }
  const std::vector<TestRecord> stored_tests = store.LoadTests();
  const std::vector<InducedConstraint> stored_constraints = store.LoadConstraints();
  RunSummary summary;
  summary.already_finished = store.State() == "finished";
  if (summary.already_finished) {
    // Its answer is in the file. Nothing is played again: real games would not come out the
    // same, and a staged test's stages are not stored one by one to be replayed from.
    spdlog::info("this run is already finished ({} tests); nothing to do", stored_tests.size());
    if (const TestRecord* best = BestOfLatestPhase(stored_tests)) {
      summary.best = *best;
    }
    summary.tests = static_cast<int>(stored_tests.size());
    return summary;
  }
  if (!stored_tests.empty()) {
    spdlog::info("resuming: replaying {} stored tests", stored_tests.size());
  }
  std::vector<std::string> opponents;
  for (const OpponentConfig& o : config.opponents) {
    opponents.push_back(o.name);
  }
  StoringObserver observer(store, stored_tests.size(), stored_constraints.size(),
                           config.budget.games, std::move(opponents));

  auto search = [&](Evaluator& live) {
    if (config.sequential.enabled) {
      summary.best = RunDcaSearch(grown, live, observer);
      summary.replayed_tests = static_cast<int>(stored_tests.size());
      return;
    }
    ReplayingEvaluator evaluator(stored_tests, live);
    summary.best = RunDcaSearch(grown, evaluator, observer);
    summary.replayed_tests = evaluator.replayed();
  };

  if (options.in_process && config.evaluation_kind == "rcss") {
    throw std::runtime_error("--in-process: rcssserver games are played by workers only");
  }
  const bool in_process = options.in_process || config.evaluation_kind == "table";
  if (in_process) {
    if (config.evaluation_kind == "table") {
      TableEvaluator table(config.table_file);
      search(table);
    } else if (config.evaluation_kind == "process") {
      // One program, kept for every game of the search, as a worker's slot keeps its own.
      ProgramRunner runner(
          std::make_shared<const ProgramGames>(MakeProgramGames(config, BatchGames::kSearch)), 0);
      LocalEvaluator local(config, runner);
      search(local);
    } else {
      const SurrogateModel model(config.surrogate, config.opponents);
      SurrogateRunner runner(model);
      LocalEvaluator local(config, runner);
      search(local);
    }
  } else {
    try {
      WithWorkers(config, store, options, RunnerSpec(config), "the search is finished",
                  [&](Broker& broker) {
                    DistributedEvaluator distributed(config, store, broker, stop,
                                                     [&] { return observer.BestSoFar(); });
                    distributed.set_speculation(options.speculate);
                    search(distributed);
                  });
    } catch (const Interrupted&) {
      summary.interrupted = true;
    }
  }
  summary.tests = static_cast<int>(store.LoadTests().size());
  return summary;
}

}  // namespace dca
