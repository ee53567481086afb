#include "master/search/ledger.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "master/tournament/dynamic_nash.h"

namespace dca {

const TestRecord* TestLedger::Latest(const DesignPoint& design) const {
  auto it = latest_.find(design);
  return it == latest_.end() ? nullptr : &tests_[it->second].record;
}

int64_t TestLedger::IndicesLeft() const {
  if (!limit_) {
    return std::numeric_limits<int>::max();
  }
  return std::max<int64_t>(*limit_ - games_played_, 0) / opponents_;
}

void TestLedger::RaiseCap(int index, int games) {
  TestState& state = tests_.at(index);
  state.cap = std::max(state.cap, games);
}

TestRecord TestLedger::Evaluate(int phase, const DesignPoint& design, int games, std::string note) {
  if (tests_.size() != published_) {
    throw std::logic_error("TestLedger: test " + std::to_string(published_) +
                           " was evaluated but never published");
  }
  TestState state;
  state.record.index = next_index();
  state.record.phase = phase;
  state.record.design = design;
  state.record.note = std::move(note);
  state.cap = games;
  const int first = static_cast<int>(
      std::min<int64_t>(staging_ ? std::min(staging_->first, games) : games, IndicesLeft()));
  if (first < 1) {
    throw BudgetSpent();
  }
  new_test_.reset();  // this is the next new test, guessed right or not
  const int second = static_cast<int>(std::min<int64_t>(games - first, IndicesLeft() - first));
  if (staging_ && second > 0) {
    // Whatever decision comes next will most likely want its second stage.
    evaluator_.Anticipate(
        {{state.record.index, design, std::min(second, staging_->next), phase, first}});
  }
  Evaluation evaluation = evaluator_.Evaluate({state.record.index, design, first, phase, 0});
  state.record.fitness = evaluation.fitness;
  games_played_ += static_cast<int64_t>(first) * opponents_;
  if (staging_) {
    state.record.stopped = kFirstStage;
  }
  state.opponents.resize(evaluation.opponents.size());
  state.by_opponent.resize(payoff_ ? evaluation.by_opponent.size() : 0);
  AddGames(state, evaluation);
  if (payoff_) {  // the evaluator pooled with the config's weights
    state.record.fitness = PoolFitness(state.opponents, weights_);
  }
  tests_.push_back(std::move(state));
  return tests_.back().record;
}

void TestLedger::AddGames(TestState& state, const Evaluation& evaluation) {
  if (evaluation.opponents.size() != state.opponents.size()) {
    throw std::logic_error("TestLedger: staged tests need per-game results");
  }
  for (size_t o = 0; o < evaluation.opponents.size(); ++o) {
    state.opponents[o].Merge(evaluation.opponents[o]);
  }
  if (!payoff_) {
    state.scores.insert(state.scores.end(), evaluation.scores.begin(), evaluation.scores.end());
    return;
  }
  // The evaluator weighs by the config; dynamic weights are the ledger's to apply.
  if (evaluation.by_opponent.size() != state.by_opponent.size()) {
    throw std::logic_error("TestLedger: dynamic weights need each game's result");
  }
  for (size_t o = 0; o < state.by_opponent.size(); ++o) {
    state.by_opponent[o].insert(state.by_opponent[o].end(), evaluation.by_opponent[o].begin(),
                                evaluation.by_opponent[o].end());
  }
  state.scores = WeightedGameScores(state.by_opponent, weights_);
}

void TestLedger::Publish(const TestRecord& record) {
  if (record.index != next_index() || tests_.size() != published_ + 1) {
    throw std::logic_error("TestLedger: test " + std::to_string(record.index) +
                           " published out of order, expected " + std::to_string(next_index()));
  }
  tests_.back().record = record;
  latest_.insert_or_assign(record.design, record.index);
  ++published_;
  observer_.OnTest(record);
}

void TestLedger::WeighByDynamicNash(std::vector<std::vector<double>> payoff) {
  if (!tests_.empty()) {
    throw std::logic_error("TestLedger: dynamic weights start before the first test");
  }
  const MetaGameWeights solved = DynamicNashWeights(payoff, {});
  payoff_ = std::move(payoff);
  weights_ = solved.opponents;
  WeightsRecord record;
  record.weights = weights_;
  observer_.OnWeights(record, {});
}

void TestLedger::NewBest(int index) {
  if (!payoff_) {
    return;
  }
  const TestState& best = tests_.at(index);
  std::vector<double> row;
  for (const OpponentResult& o : best.opponents) {
    row.push_back(o.goal_diff.mean());
  }
  const MetaGameWeights solved = DynamicNashWeights(*payoff_, row);
  // The solver's noise is about 1e-9: a smaller change is the same equilibrium.
  bool changed = false;
  for (size_t o = 0; o < weights_.size(); ++o) {
    changed = changed || std::abs(solved.opponents[o] - weights_[o]) > 1e-7;
  }
  if (!changed) {
    return;
  }
  weights_ = solved.opponents;
  WeightsRecord record;
  record.number = ++weights_number_;
  record.best = index;
  record.phase = best.record.phase;
  record.from_test = static_cast<int>(published_);
  record.weights = weights_;
  record.team_share = solved.team_share;
  record.team_dominates = solved.team_dominates;
  std::vector<TestRecord> rescored;
  for (size_t t = 0; t < tests_.size(); ++t) {
    TestState& state = tests_[t];
    state.scores = WeightedGameScores(state.by_opponent, weights_);
    state.record.fitness = PoolFitness(state.opponents, weights_);
    if (t < published_) {
      rescored.push_back(state.record);
    }
  }
  observer_.OnWeights(record, rescored);
}

void TestLedger::Annotate(const TestRecord& record) {
  TestRecord& stored = tests_.at(record.index).record;
  stored.mark = record.mark;
  stored.stopped = record.stopped;
  stored.temperature = record.temperature;
  stored.acceptance = record.acceptance;
  if (static_cast<size_t>(record.index) < published_) {
    observer_.OnTest(stored);
  }
}

void TestLedger::Anticipate(const std::vector<Next>& next) {
  std::vector<EvaluationRequest> likely;
  int64_t left = IndicesLeft();  // what speculation may start: games the search could still use
  for (const Next& n : next) {
    const TestState& state = tests_.at(n.index);
    const int have = static_cast<int>(state.scores.size());
    const int more = static_cast<int>(std::min<int64_t>(std::min(n.games, state.cap) - have, left));
    if (more > 0) {
      likely.push_back({n.index, state.record.design, more, state.record.phase, have});
      left -= more;
    }
  }
  if (new_test_ && left >= new_test_->games) {
    likely.push_back(*new_test_);  // last: a guess, less likely wanted than the looks
  }
  evaluator_.Anticipate(std::move(likely));
}

void TestLedger::AnticipateNewTest(int phase, int games,
                                   const std::function<std::optional<DesignPoint>()>& guess) {
  if (!staging_) {
    return;
  }
  std::optional<DesignPoint> design = guess();
  if (!design) {
    return;
  }
  // The number the next new test gets: after the one evaluated but not yet published, if any.
  const int index = static_cast<int>(tests_.size());
  new_test_ =
      EvaluationRequest{index, std::move(*design), std::min(staging_->first, games), phase, 0};
}

bool TestLedger::Extend(int index, int games) {
  TestState& state = tests_.at(index);
  const int have = static_cast<int>(state.scores.size());
  const int target =
      static_cast<int>(std::min<int64_t>(std::min(games, state.cap), have + IndicesLeft()));
  if (target <= have) {
    return false;
  }
  Evaluation more =
      evaluator_.Evaluate({index, state.record.design, target - have, state.record.phase, have});
  AddGames(state, more);
  games_played_ += static_cast<int64_t>(target - have) * opponents_;
  state.record.fitness = PoolFitness(state.opponents, weights_);
  if (static_cast<size_t>(index) < published_) {
    observer_.OnTest(state.record);
  }
  return true;
}

}  // namespace dca
