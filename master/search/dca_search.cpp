#include "master/search/dca_search.h"

#include <optional>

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

}  // namespace

TestRecord RunDcaSearch(const Config& config, Evaluator& evaluator, SearchObserver& observer) {
  std::optional<TestLedger::Staging> staging;
  if (config.sequential.enabled) {
    staging = TestLedger::Staging{config.sequential.first_stage, config.sequential.stage};
  }
  TestLedger ledger(evaluator, observer, config.OpponentWeights(), staging);
  Judge judge(config.sequential, config.phase1.threshold_se, ledger);
  std::optional<BudgetPlan> plan;
  if (config.budget.games > 0) {
    plan.emplace(config.budget, static_cast<int>(config.opponents.size()),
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
    best = RaceModelProposals(best, config.elements, *plan, ledger, judge);
  }
  if (config.sequential.enabled) {
    best = Confirm(best, config, budget, ledger, judge);
  }
  ledger.Finished(best);
  return best;
}

}  // namespace dca
