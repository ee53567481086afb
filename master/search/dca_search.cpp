#include "master/search/dca_search.h"

#include <optional>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "master/search/budget.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"
#include "master/search/model_race.h"
#include "master/search/phase1.h"
#include "master/search/phase2.h"

namespace dca {

namespace {

// The sequential search's last step: the answer, played again on fresh games, against the
// initial design point (test 0), so that a run never returns a design point worse than its
// start unless the games could not tell them apart. Returns the answer's confirmation test
// (mark "*") or, when the evidence favours the start, test 0.
TestRecord Confirm(const TestRecord& answer, const Config& config, const BudgetPlan* plan,
                   TestLedger& ledger, Judge& judge) {
  const TestRecord initial = ledger.Test(0);  // a copy: Evaluate below may move the records
  if (answer.design == initial.design) {
    spdlog::info("the answer is the initial design point: nothing to confirm");
    return answer;
  }
  int cap = std::max(config.phase1.initial_games,
                     config.phase2.enabled ? config.phase2.reevaluate_games : 0);
  if (plan) {
    ledger.SetLimit(plan->total());
    const Precision precision = plan->Confirmation(ledger.IndicesLeft() * config.opponents.size());
    judge.SetPrecision(precision);
    cap = precision.cap_pairs;
  }
  TestRecord confirmation;
  try {
    confirmation =
        ledger.Evaluate(kConfirmationPhase, answer.design, cap,
                        "confirmation of test " + std::to_string(answer.index) + " against test 0");
  } catch (const BudgetSpent&) {
    spdlog::warn(
        "no game is left to confirm test {} against the initial design point; the "
        "answer stands unconfirmed",
        answer.index);
    return answer;
  }
  ledger.RaiseCap(initial.index, cap);
  const Judge::Confirmation verdict =
      judge.Confirms(confirmation.index, initial.index, kConfirmationAlpha);
  // Published once decided, as a phase-2 candidate is: until then the answer stays the
  // search's best.
  confirmation = ledger.Test(confirmation.index);
  confirmation.mark = verdict.better ? "*" : "r";
  ledger.Publish(confirmation);
  if (!verdict.confirmed) {
    spdlog::warn(
        "test {} could not be confirmed against the initial design point at alpha {} "
        "within {} paired games (paired mean {:+.4f}); the answer is {} by the evidence",
        answer.index, kConfirmationAlpha, verdict.pairs, verdict.mean,
        verdict.better ? "the search's" : "the initial design point");
  }
  return verdict.better ? confirmation : ledger.Test(initial.index);
}

// A model-guided run whose budget grew on resume (docs/statistics.md "A budget that grows"):
// each growth from `first_budget` on races the model's proposals against the answer with the
// new games, as phase-2 candidates, and confirms the winner again.
TestRecord RaceGrowths(TestRecord best, const Config& config, int64_t first_budget,
                       TestLedger& ledger, Judge& judge) {
  if (config.budget.grown_from.empty()) {
    return best;
  }
  std::vector<int64_t> budgets(config.budget.grown_from.begin() + 1,
                               config.budget.grown_from.end());
  budgets.push_back(config.budget.games);
  int64_t before = first_budget;
  for (int64_t after : budgets) {
    const BudgetPlan grown(BudgetConfig{after, {}}, static_cast<int>(config.opponents.size()),
                           static_cast<int>(config.elements.size()), true);
    spdlog::info("the budget grew from {} to {} games: the model's proposals race test {}", before,
                 after, best.index);
    best =
        RaceModelProposals(best, 2, config.elements, grown, grown.RaceLimit(before), ledger, judge);
    best = Confirm(best, config, &grown, ledger, judge);
    before = after;
  }
  return best;
}

}  // namespace

TestRecord RunDcaSearch(const Config& config, Evaluator& evaluator, SearchObserver& observer) {
  std::optional<TestLedger::Staging> staging;
  if (config.sequential.enabled) {
    staging = TestLedger::Staging{config.sequential.first_stage, config.sequential.stage};
  }
  TestLedger ledger(evaluator, observer, config.OpponentWeights(), staging);
  if (config.fitness.dynamic_nash()) {
    if (config.fitness.tournament_payoff.empty()) {
      throw std::logic_error(
          "RunDcaSearch: dynamic Nash weights without the tournament's payoff; set "
          "config.fitness.tournament_payoff = LoadTournamentPayoff(config) first");
    }
    ledger.WeighByDynamicNash(config.fitness.tournament_payoff);
  }
  Judge judge(config.sequential, config.phase1.threshold_se, ledger);
  std::optional<BudgetPlan> plan;
  if (config.budget.games > 0) {
    // A budget that grew plays its first budget's plan, then each growth (below).
    BudgetConfig first = config.budget;
    if (!first.grown_from.empty()) {
      first.games = first.grown_from.front();
    }
    plan.emplace(first, static_cast<int>(config.opponents.size()),
                 static_cast<int>(config.elements.size()), config.model.enabled);
    ledger.SetLimit(plan->search_games());
  }
  const BudgetPlan* budget = plan ? &*plan : nullptr;
  const Phase1Result phase1 = RunPhase1(config.phase1, config.initial, ledger, judge, budget);
  TestRecord best = phase1.best;
  if (phase1.budget_spent) {
    spdlog::warn(
        "the game budget ran out in phase 1, after {} games; the answer is the best "
        "design point so far",
        ledger.games_played());
  } else if (config.phase2.enabled) {
    best = RunPhase2(config.phase2, config.seed, phase1, ledger, judge, budget);
  }
  if (config.model.enabled && plan) {
    best = RaceModelProposals(best, best.phase, config.elements, *plan, plan->RaceLimit(), ledger,
                              judge);
  }
  if (config.sequential.enabled) {
    best = Confirm(best, config, budget, ledger, judge);
  }
  if (config.model.enabled && plan) {
    best = RaceGrowths(best, config, plan->total(), ledger, judge);
  }
  if (config.fitness.dynamic_nash()) {
    // The weights in force at the end are the answer's.
    ledger.NewBest(best.index);
    best = ledger.Test(best.index);
  }
  ledger.Finished(best);
  return best;
}

}  // namespace dca
