#include "master/search/dca_search.h"

#include "master/search/ledger.h"
#include "master/search/phase1.h"
#include "master/search/phase2.h"

namespace dca {

TestRecord RunDcaSearch(const Config& config, Evaluator& evaluator, SearchObserver& observer) {
  TestLedger ledger(evaluator, observer);
  const Phase1Result phase1 = RunPhase1(config.phase1, config.initial, ledger);
  TestRecord best = phase1.best;
  if (config.phase2.enabled) {
    best = RunPhase2(config.phase2, config.seed, phase1, ledger);
  }
  ledger.Finished(best);
  return best;
}

}  // namespace dca
