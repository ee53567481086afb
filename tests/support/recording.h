// Test helpers: an observer that records what the search did, evaluators from functions, and a
// surrogate runner that counts its games.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <vector>

#include "common/surrogate.h"
#include "master/evaluation/evaluator.h"
#include "master/search/records.h"

namespace dca::testing {

inline std::filesystem::path SourcePath(const std::string& relative) {
  return std::filesystem::path(DCA_SOURCE_DIR) / relative;
}

// Plays the surrogate's games and counts them: what a search really played.
class CountingRunner : public MatchRunner {
 public:
  explicit CountingRunner(const SurrogateModel& model) : runner_(model) {}
  GameOutcome Play(const MatchJob& job) override {
    ++games;
    return runner_.Play(job);
  }
  int64_t games = 0;

 private:
  SurrogateRunner runner_;
};

class RecordingObserver : public SearchObserver {
 public:
  void OnTest(const TestRecord& test) override { tests.push_back(test); }
  void OnConstraint(const InducedConstraint& c) override { constraints.push_back(c); }
  void OnFinished(const TestRecord& test) override { best = test; }

  // Every test as last reported: a staged test is reported again at each further stage.
  std::vector<TestRecord> LatestTests() const {
    std::vector<TestRecord> latest;
    for (const TestRecord& test : tests) {
      if (static_cast<size_t>(test.index) >= latest.size()) {
        latest.resize(static_cast<size_t>(test.index) + 1);
      }
      latest[test.index] = test;
    }
    return latest;
  }

  std::vector<Constraint> AddedConstraints() const {
    std::vector<Constraint> added;
    for (const InducedConstraint& c : constraints) {
      if (c.added) {
        added.push_back(c.constraint);
      }
    }
    return added;
  }

  std::vector<TestRecord> tests;
  std::vector<InducedConstraint> constraints;
  TestRecord best;
};

// Answers every request with value(design) and a fixed standard error; counts requests.
class FunctionEvaluator : public Evaluator {
 public:
  FunctionEvaluator(std::function<double(const DesignPoint&)> value, double std_error)
      : value_(std::move(value)), std_error_(std_error) {}
  Evaluation Evaluate(const EvaluationRequest& request) override {
    ++requests[request.design];
    return {{value_(request.design), std_error_, 0.0, request.games}, {}, {}, {}};
  }
  std::map<DesignPoint, int> requests;

 private:
  std::function<double(const DesignPoint&)> value_;
  double std_error_;
};

}  // namespace dca::testing
