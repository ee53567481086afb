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
  TestRecord test;
  double value() const { return test.fitness.goal_diff; }
};

class Phase1 {
 public:
  Phase1(const Phase1Config& config, TestLedger& ledger) : config_(config), ledger_(ledger) {}

  Phase1Result Run(const DesignPoint& initial) {
    current_ = ledger_.Evaluate(1, initial, config_.initial_games, "initial design point");
    current_.mark = "*";
    best_so_far_ = current_.fitness;
    ledger_.Publish(current_);
    for (Element e : initial.order()) {
      Insert(e);
    }
    return {current_, constraints_};
  }

 private:
  // Scans the ranks of `e` from 1 up, stops at the first drop after a rise (or right after the
  // current position), moves to the best of the scan and induces constraints around its peak.
  void Insert(Element e) {
    const int start_rank = current_.design.rank_of(e);
    const int n = static_cast<int>(current_.design.size());
    std::vector<ScanStep> path;
    std::optional<int> peak;
    bool rising = false;
    for (int r = 1; r <= n; ++r) {
      path.push_back({r, TestOf(current_.design.WithMoved(e, r), e, r)});
      if (r == 1) {
        continue;
      }
      const double v = path[r - 1].value(), u = path[r - 2].value();
      if (v < u && (rising || r - 1 == start_rank)) {
        peak = r - 1;
        break;
      }
      rising = v > u;
    }
    if (!peak) {
      peak = std::max_element(path.begin(), path.end(), [](const ScanStep& a, const ScanStep& b) {
               return a.value() < b.value();
             })->rank;
    }

    for (const ScanStep& step : path) {
      if (step.test.fitness.BetterThan(current_.fitness)) {
        current_ = step.test;
      }
    }

    const ScanStep& top = path[*peak - 1];
    for (int q : {*peak - 1, *peak + 1}) {
      if (q >= 1 && q <= static_cast<int>(path.size())) {
        InduceFrom(e, top, path[q - 1]);
      }
    }
  }

  // The test of `candidate`: the earlier one if it was evaluated before, else a new one.
  TestRecord TestOf(const DesignPoint& candidate, Element e, int rank) {
    if (const TestRecord* earlier = ledger_.Latest(candidate)) {
      return *earlier;
    }
    TestRecord test =
        ledger_.Evaluate(1, candidate, config_.games,
                         "insert " + std::to_string(e) + " at rank " + std::to_string(rank));
    if (test.fitness.BetterThan(best_so_far_)) {
      test.mark = "*";
      best_so_far_ = test.fitness;
    }
    ledger_.Publish(test);
    return test;
  }

  // The peak and its neighbour differ by swapping e with one element y; if their values differ
  // by more than k standard errors, the better one's order of e and y becomes a constraint.
  void InduceFrom(Element e, const ScanStep& peak, const ScanStep& neighbour) {
    const double difference = std::abs(peak.value() - neighbour.value());
    const double threshold = config_.threshold_se * std::max(peak.test.fitness.std_error,
                                                             neighbour.test.fitness.std_error);
    if (!(difference > threshold)) {
      return;
    }
    const Element y = peak.test.design.at_rank(neighbour.rank);
    const bool peak_better = peak.value() > neighbour.value();
    const TestRecord& better = peak_better ? peak.test : neighbour.test;
    const TestRecord& worse = peak_better ? neighbour.test : peak.test;
    InducedConstraint induced;
    induced.constraint =
        better.design.rank_of(e) < better.design.rank_of(y) ? Constraint{e, y} : Constraint{y, e};
    induced.test_better = better.index;
    induced.test_worse = worse.index;
    induced.difference = difference;
    induced.threshold = threshold;
    induced.added = constraints_.Add(induced.constraint);
    ledger_.Induced(induced);
  }

  const Phase1Config& config_;
  TestLedger& ledger_;
  TestRecord current_;
  Fitness best_so_far_;
  ConstraintSet constraints_;
};

}  // namespace

Phase1Result RunPhase1(const Phase1Config& config, const DesignPoint& initial, TestLedger& ledger) {
  return Phase1(config, ledger).Run(initial);
}

}  // namespace dca
