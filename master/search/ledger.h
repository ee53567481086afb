// The search's record of tests: numbers them, asks the evaluator, remembers every evaluated
// design point (so nothing is evaluated twice unless the search asks for it) and tells the
// observer.
#pragma once

#include <map>
#include <string>

#include "master/evaluation/evaluator.h"
#include "master/search/records.h"

namespace dca {

class TestLedger {
 public:
  TestLedger(Evaluator& evaluator, SearchObserver& observer)
      : evaluator_(evaluator), observer_(observer) {}

  // The latest test of `design`, or nullptr if it was never evaluated.
  const TestRecord* Latest(const DesignPoint& design) const;
  bool WasEvaluated(const DesignPoint& design) const { return Latest(design) != nullptr; }

  // Plays `games` games of `design` as test number next_index(). The caller may add
  // temperature, acceptance and mark before it hands the record to Publish.
  TestRecord Evaluate(int phase, const DesignPoint& design, int games, std::string note);
  // Makes the record part of the history and tells the observer.
  void Publish(const TestRecord& record);

  void Induced(const InducedConstraint& constraint) { observer_.OnConstraint(constraint); }
  void Finished(const TestRecord& best) { observer_.OnFinished(best); }

  int next_index() const { return next_index_; }

 private:
  Evaluator& evaluator_;
  SearchObserver& observer_;
  std::map<DesignPoint, TestRecord> latest_;
  int next_index_ = 0;
};

}  // namespace dca
