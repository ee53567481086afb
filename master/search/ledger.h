// The search's record of tests: numbers them, asks the evaluator for their games, remembers
// every evaluated design point (so nothing is evaluated twice unless the search asks for it),
// plays staged tests on when a decision needs more games, weighs the opponents (the config's
// weights, or dynamic Nash weights that follow the best), and tells the observer.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "master/evaluation/evaluator.h"
#include "master/search/records.h"

namespace dca {

// Thrown by the ledger when its game limit leaves nothing for a new test: the search has spent
// what it may, and answers with what it has.
class BudgetSpent : public std::runtime_error {
 public:
  BudgetSpent() : std::runtime_error("the game budget is spent") {}
};

class TestLedger {
 public:
  // The `stopped` of a staged test that no decision has played on yet.
  static constexpr const char* kFirstStage = "first stage";

  // Games per opponent of a staged test's first stage, and of each stage after it.
  struct Staging {
    int first = 0;
    int next = 0;
  };

  // With `staging` (sequential stopping), a new test plays only its first stage of the games it
  // asks for; Extend plays the rest when a decision needs them, and pools them with the
  // opponents' `weights`. Without, it plays them all.
  TestLedger(Evaluator& evaluator, SearchObserver& observer, std::vector<double> weights = {},
             std::optional<Staging> staging = std::nullopt)
      : evaluator_(evaluator),
        observer_(observer),
        weights_(std::move(weights)),
        staging_(staging),
        opponents_(std::max<int>(1, static_cast<int>(weights_.size()))) {}

  // The latest test of `design`, or nullptr if it was never evaluated.
  const TestRecord* Latest(const DesignPoint& design) const;
  bool WasEvaluated(const DesignPoint& design) const { return Latest(design) != nullptr; }
  // A test by index, as it stands now.
  const TestRecord& Test(int index) const { return tests_.at(index).record; }

  // The most games (every opponent together) the tests may have played; a request beyond it
  // plays what is left, and a new test with nothing left throws BudgetSpent. Counted in games
  // asked for: one per opponent of `weights` per game index. No limit until this is called.
  void SetLimit(int64_t games) { limit_ = games; }
  // Game indices (one game per opponent each) the limit still allows; a large number without.
  int64_t IndicesLeft() const;

  // Plays up to `games` games per opponent of `design` as test next_index(). The caller may
  // add temperature, acceptance and mark before it hands the record to Publish.
  TestRecord Evaluate(int phase, const DesignPoint& design, int games, std::string note);
  // Makes the record part of the history and tells the observer.
  void Publish(const TestRecord& record);
  // Replaces a published test's annotations (mark, stopped, temperature, acceptance) and tells
  // the observer; its games and fitness stay the ledger's.
  void Annotate(const TestRecord& record);

  // Plays test `index` on to `games` games per opponent, never beyond what it asked for (nor
  // the limit), and tells the observer. Returns whether it played any.
  bool Extend(int index, int games);
  // Tells the evaluator which tests the search will probably play on next, each to `games` per
  // opponent (within its cap), so idle slots can start them (Evaluator::Anticipate). Replaces
  // what was anticipated before; an empty list withdraws it.
  struct Next {
    int index = 0;
    int games = 0;
  };
  void Anticipate(const std::vector<Next>& next);
  // The search's guess of its next new test (the scan's next rank, the next proposal), with the
  // games it would ask for: the first stage of the design `guess` names is anticipated after
  // every look until the next new test is evaluated, whatever design that turns out to be.
  // Only staged tests leave games to overlap, so `guess` is asked (at once, never kept) only
  // with staging; when it names nothing, what was anticipated stays.
  void AnticipateNewTest(int phase, int games,
                         const std::function<std::optional<DesignPoint>()>& guess);
  // Games per opponent played so far, and the most the test may play.
  int GamesOf(int index) const { return static_cast<int>(tests_.at(index).scores.size()); }
  int CapOf(int index) const { return tests_.at(index).cap; }
  // Lets test `index` play up to `games` per opponent (never fewer than it may already).
  void RaiseCap(int index, int games);
  // The score of each game index so far (Evaluation::scores), for paired comparisons.
  const std::vector<double>& Scores(int index) const { return tests_.at(index).scores; }

  // Dynamic Nash weights (docs/evaluation.md "Dynamic Nash weights"): weighs the opponents by
  // the Nash equilibrium of their round robin `payoff` (weights number 0) until NewBest adds the
  // best's row. Call before the first test.
  void WeighByDynamicNash(std::vector<std::vector<double>> payoff);
  // The search's best is now test `index`. With dynamic weights, re-solves them with its row (its
  // mean goal difference against each opponent) and, when they changed, re-scores every test
  // from its games and tells the observer. Without, does nothing.
  void NewBest(int index);

  void Induced(const InducedConstraint& constraint) { observer_.OnConstraint(constraint); }
  void Decided(const DecisionRecord& decision) { observer_.OnDecision(decision); }
  // Games asked for so far, every test and every opponent together.
  int64_t games_played() const { return games_played_; }
  void Finished(const TestRecord& best) { observer_.OnFinished(best); }

  int next_index() const { return static_cast<int>(published_); }

 private:
  struct TestState {
    TestRecord record;
    int cap = 0;
    std::vector<OpponentResult> opponents;
    std::vector<double> scores;
    std::vector<std::vector<double>> by_opponent;  // with dynamic weights only
  };

  // Adds an evaluation's games to a test, and its scores under the weights in force.
  void AddGames(TestState& state, const Evaluation& evaluation);

  Evaluator& evaluator_;
  SearchObserver& observer_;
  std::vector<double> weights_;
  std::optional<Staging> staging_;
  std::optional<EvaluationRequest> new_test_;  // AnticipateNewTest's first stage
  std::vector<TestState> tests_;  // by index; the last may be evaluated but not yet published
  size_t published_ = 0;
  int64_t games_played_ = 0;
  std::optional<int64_t> limit_;
  int opponents_;
  std::map<DesignPoint, int> latest_;  // test index by design point
  // Dynamic Nash weights: the opponents' round robin, and the number of the weights in force.
  std::optional<std::vector<std::vector<double>>> payoff_;
  int weights_number_ = 0;
};

}  // namespace dca
