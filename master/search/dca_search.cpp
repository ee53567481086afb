#include "master/search/dca_search.h"

#include <optional>

#include "master/search/judge.h"
#include "master/search/ledger.h"
#include "master/search/phase1.h"
#include "master/search/phase2.h"

namespace dca {

TestRecord RunDcaSearch(const Config& config, Evaluator& evaluator, SearchObserver& observer) {
  std::optional<TestLedger::Staging> staging;
  if (config.sequential.enabled) {
    staging = TestLedger::Staging{config.sequential.first_stage, config.sequential.stage};
  }
  TestLedger ledger(evaluator, observer, config.OpponentWeights(), staging);
  Judge judge(config.sequential, config.phase1.threshold_se, ledger);
  const Phase1Result phase1 = RunPhase1(config.phase1, config.initial, ledger, judge);
  TestRecord best = phase1.best;
  if (config.phase2.enabled) {
    best = RunPhase2(config.phase2, config.seed, phase1, ledger, judge);
  }
  ledger.Finished(best);
  return best;
}

}  // namespace dca
