// Game budgets for the search-efficiency benchmark: a runner that counts every game it plays
// and refuses the first one past the budget, and an observer that keeps what the search has
// published so far, from which the answer at that moment is read.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "common/match.h"
#include "master/search/records.h"

namespace dca::bench {

// Thrown from inside a search when its budget is spent; the search stops there. Not a
// std::exception, so that the evaluator's retries of failed games (LocalEvaluator) let it pass.
struct BudgetExhausted {};

// Counts games at the runner, not from the records: a search that adds games to an earlier
// test spends them too. A budget < 0 is unlimited.
class BudgetedRunner : public MatchRunner {
 public:
  BudgetedRunner(MatchRunner& inner, int64_t budget) : inner_(inner), budget_(budget) {}

  GameOutcome Play(const MatchJob& job) override {
    if (budget_ >= 0 && games_ >= budget_) {
      throw BudgetExhausted();
    }
    ++games_;
    return inner_.Play(job);
  }
  int64_t games() const { return games_; }

 private:
  MatchRunner& inner_;
  const int64_t budget_;
  int64_t games_ = 0;
};

// Every test the search published, the latest record of each index (a later record of the
// same test replaces the earlier one).
class TestCollector : public SearchObserver {
 public:
  void OnTest(const TestRecord& test) override { tests_.insert_or_assign(test.index, test); }
  void OnConstraint(const InducedConstraint&) override {}
  void OnDecision(const DecisionRecord& decision) override { decisions_.push_back(decision); }
  void OnWeights(const WeightsRecord& weights, const std::vector<TestRecord>& rescored) override {
    weights_.push_back(weights);
    SearchObserver::OnWeights(weights, rescored);  // the re-scored tests, as OnTest takes them
  }
  void OnFinished(const TestRecord&) override {}
  const std::vector<DecisionRecord>& decisions() const { return decisions_; }
  // Dynamic Nash weights: every weights that came into force, in order.
  const std::vector<WeightsRecord>& weights() const { return weights_; }

  // In index order, as BestOfLatestPhase wants them.
  std::vector<TestRecord> tests() const {
    std::vector<TestRecord> out;
    for (const auto& [index, test] : tests_) {
      out.push_back(test);
    }
    return out;
  }

 private:
  std::map<int, TestRecord> tests_;
  std::vector<DecisionRecord> decisions_;
  std::vector<WeightsRecord> weights_;
};

}  // namespace dca::bench
