// Evaluation on workers: shards a test into match jobs, stores them (a resumed run finds the
// games it already has), has the broker play the rest and pools the outcomes.
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "common/config.h"
#include "master/broker/broker.h"
#include "master/evaluation/evaluator.h"
#include "master/store/run_store.h"

namespace dca {

class DistributedEvaluator : public Evaluator {
 public:
  // `best_so_far` describes the search's best test for the progress line.
  DistributedEvaluator(const Config& config, RunStore& store, Broker& broker,
                       const std::atomic<bool>& stop, std::function<std::string()> best_so_far)
      : config_(config),
        store_(store),
        broker_(broker),
        stop_(stop),
        best_so_far_(std::move(best_so_far)) {}

  Evaluation Evaluate(const EvaluationRequest& request) override;

 private:
  const Config& config_;
  RunStore& store_;
  Broker& broker_;
  const std::atomic<bool>& stop_;
  std::function<std::string()> best_so_far_;
};

}  // namespace dca
