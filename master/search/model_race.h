// The model-guided search's last step before the confirmation (docs/statistics.md "The
// fitness model"): a model fitted to the games of every test proposes the design points it
// predicts better than the search's answer, and games decide: each proposal in turn must beat
// the best so far in a sequential test on common seeds. Where the model fits the played tests
// badly, it proposes nothing and the answer stands on the games alone.
#pragma once

#include "master/search/budget.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"

namespace dca {

// Races the model's proposals against `answer` with what the ledger's limit leaves of the
// plan's race reserve; returns the winner (answer if none beats it).
TestRecord RaceModelProposals(const TestRecord& answer, const std::vector<Element>& elements,
                              const BudgetPlan& plan, TestLedger& ledger, Judge& judge);

}  // namespace dca
