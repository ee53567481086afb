#include "master/search/phase1.h"

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

namespace dca {

namespace {

// One position tried while inserting an element: the rank and the test that answered it.
struct ScanStep {
  int rank = 0;
  int test = 0;
};

class Phase1 {
 public:
  Phase1(const Phase1Config& config, TestLedger& ledger, Judge& judge, const BudgetPlan* plan)
      : config_(config), ledger_(ledger), judge_(judge), plan_(plan) {}

  Phase1Result Run(const DesignPoint& initial) {
    TestRecord first = ledger_.Evaluate(
        1, initial, plan_ ? plan_->TestCap() : config_.initial_games, "initial design point");
    first.mark = "*";
    best_so_far_ = first.fitness;
    ledger_.Publish(first);
    current_ = first.index;
    ledger_.NewBest(current_);
    const int n = static_cast<int>(initial.size());
    // What the scans so far played per new test, in tie_pairs: the plan's guess until then.
    double tie_pair_tests = 0.0;
    try {
      for (int i = 0; i < n; ++i) {
        const int tests_before = ledger_.next_index();
        Precision precision;
        if (plan_) {
          const double effort = tie_pair_tests > 0.0 ? static_cast<double>(ledger_.games_played()) /
                                                           (plan_->opponents() * tie_pair_tests)
                                                     : 0.0;
          precision = plan_->Phase1(ledger_.games_played(), n - i, effort);
          judge_.SetPrecision(precision);
        }
        Insert(initial.order()[i]);
        tie_pair_tests +=
            static_cast<double>(precision.tie_pairs) * (ledger_.next_index() - tests_before);
      }
    } catch (const BudgetSpent&) {
      spent_ = true;
    }
    return {ledger_.Test(current_), constraints_, spent_};
  }

 private:
  // Scans the ranks of `e` from 1 up, stops at the first drop after a rise (or right after the
  // current position), moves to the best of the scan and induces constraints around its peak.
  void Insert(Element e) {
    const DesignPoint design = ledger_.Test(current_).design;
    const int start_rank = design.rank_of(e);
    const int n = static_cast<int>(design.size());
    std::vector<ScanStep> path;
    std::optional<int> peak;
    bool rising = false;
    for (int r = 1; r <= n; ++r) {
      path.push_back(Look(design, e, r));
      if (r == 1) {
        continue;
      }
      const Judge::Step step = judge_.Compare(path[r - 2].test, path[r - 1].test);
      if (step == Judge::Step::kDrop && (rising || r - 1 == start_rank)) {
        peak = r - 1;
        break;
      }
      rising = step == Judge::Step::kRise;
    }
    if (!peak) {
      peak = std::max_element(path.begin(), path.end(), [&](const ScanStep& a, const ScanStep& b) {
               return Value(a) < Value(b);
             })->rank;
    }

    for (const ScanStep& step : path) {
      if (step.test != current_ && judge_.Beats(step.test, current_)) {
        current_ = step.test;
        NewBest(current_);
      }
    }

    const ScanStep& top = path[*peak - 1];
    for (int q : {*peak - 1, *peak + 1}) {
      if (q >= 1 && q <= static_cast<int>(path.size())) {
        InduceFrom(e, top, path[q - 1]);
      }
    }
  }

  // Rank r of e's scan and its test. While the judge compares it with the rank before, the
  // likeliest next new test is the next rank, unless that was evaluated before (TestOf).
  ScanStep Look(const DesignPoint& design, Element e, int r) {
    const ScanStep step{r, TestOf(design.WithMoved(e, r), e, r)};
    if (r > 1 && r < static_cast<int>(design.size())) {
      ledger_.AnticipateNewTest(1, config_.games, [&]() -> std::optional<DesignPoint> {
        DesignPoint next = design.WithMoved(e, r + 1);
        return ledger_.WasEvaluated(next) ? std::nullopt : std::optional(std::move(next));
      });
    }
    return step;
  }

  double Value(const ScanStep& step) const { return ledger_.Test(step.test).fitness.goal_diff; }

  // The test of `candidate`: the earlier one if it was evaluated before, else a new one.
  int TestOf(const DesignPoint& candidate, Element e, int rank) {
    if (const TestRecord* earlier = ledger_.Latest(candidate)) {
      return earlier->index;
    }
    TestRecord test =
        ledger_.Evaluate(1, candidate, plan_ ? plan_->TestCap() : config_.games,
                         "insert " + std::to_string(e) + " at rank " + std::to_string(rank));
    // With fixed samples "*" marks a new highest fitness, which the scan then takes as X; a
    // sequential test is marked when a decision settles it as the new X (NewBest).
    if (!judge_.sequential() && test.fitness.BetterThan(best_so_far_)) {
      test.mark = "*";
      best_so_far_ = test.fitness;
    }
    ledger_.Publish(test);
    return test.index;
  }

  void NewBest(int index) {
    if (judge_.sequential()) {
      TestRecord record = ledger_.Test(index);
      record.mark = "*";
      ledger_.Annotate(record);
    }
    ledger_.NewBest(index);
  }

  // The peak and its neighbour differ by swapping e with one element y; if the judge finds them
  // different, the better one's order of e and y becomes a constraint.
  void InduceFrom(Element e, const ScanStep& peak, const ScanStep& neighbour) {
    const std::optional<Judge::Difference> settled = judge_.Differ(peak.test, neighbour.test);
    if (!settled) {
      return;
    }
    const Element y = ledger_.Test(peak.test).design.at_rank(neighbour.rank);
    const DesignPoint& better = ledger_.Test(settled->better).design;
    InducedConstraint induced;
    induced.constraint =
        better.rank_of(e) < better.rank_of(y) ? Constraint{e, y} : Constraint{y, e};
    induced.test_better = settled->better;
    induced.test_worse = settled->worse;
    induced.difference = settled->difference;
    induced.threshold = settled->threshold;
    induced.added = constraints_.Add(induced.constraint);
    ledger_.Induced(induced);
  }

  const Phase1Config& config_;
  TestLedger& ledger_;
  Judge& judge_;
  const BudgetPlan* plan_;
  bool spent_ = false;
  int current_ = 0;  // the test of X, the current design point
  Fitness best_so_far_;
  ConstraintSet constraints_;
};

}  // namespace

Phase1Result RunPhase1(const Phase1Config& config, const DesignPoint& initial, TestLedger& ledger,
                       Judge& judge, const BudgetPlan* plan) {
  return Phase1(config, ledger, judge, plan).Run(initial);
}

}  // namespace dca
