// Evaluation on workers: shards a test into match jobs, stores them (a resumed run finds the
// games it already has), has the broker play the rest and pools the outcomes.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "common/config.h"
#include "master/broker/broker.h"
#include "master/evaluation/evaluator.h"
#include "master/store/run_store.h"

namespace dca {

class DistributedEvaluator : public Evaluator {
 public:
  // `best_so_far` describes the search's best test (and its budget's use) for the progress line.
  DistributedEvaluator(const Config& config, RunStore& store, Broker& broker,
                       const std::atomic<bool>& stop, std::function<std::string()> best_so_far)
      : config_(config),
        store_(store),
        broker_(broker),
        stop_(stop),
        best_so_far_(std::move(best_so_far)) {}

  Evaluation Evaluate(const EvaluationRequest& request) override;
  // Idle slots play these games while a request's games finish (Broker::Play's speculative).
  void Anticipate(std::vector<EvaluationRequest> likely) override {
    if (speculate_) {
      likely_ = std::move(likely);
    }
  }
  // Off: Anticipate is ignored (dca-master run --no-speculation).
  void set_speculation(bool on) { speculate_ = on; }

 private:
  // The anticipated games that `request` does not ask for itself.
  std::vector<MatchJob> SpeculativeJobs(const EvaluationRequest& request) const;

  const Config& config_;
  RunStore& store_;
  Broker& broker_;
  const std::atomic<bool>& stop_;
  std::function<std::string()> best_so_far_;
  bool speculate_ = true;
  std::vector<EvaluationRequest> likely_;
};

}  // namespace dca
