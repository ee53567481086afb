// The model-guided search's last step before the confirmation (docs/statistics.md "The
// fitness model"): a model fitted to the games of every test proposes the design points it
// predicts better than the search's answer, and games decide: each proposal in turn must beat
// the best so far in a sequential test on common seeds. Where the model fits the played tests
// badly, it proposes nothing and the answer stands on the games alone.
#pragma once

#include <functional>
#include <vector>

#include "master/model/fitness_model.h"
#include "master/search/budget.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"

namespace dca {

struct ModelProposal {
  DesignPoint design;
  Estimate over_answer;  // the model's f(design) - f(answer)
};

// What a round of the race plays: the model's best design point, then the moves of it and of
// `answer` (single insertions and swaps of two elements) that it predicts best by mean - one
// standard error; only design points not `was_evaluated` and predicted better than `answer`,
// at most three, the model's best first.
std::vector<ModelProposal> ProposeFromModel(
    const FitnessModel& model, const DesignPoint& answer,
    const std::function<bool(const DesignPoint&)>& was_evaluated);

// Races the model's proposals against `answer` until the tests have played `limit` games (all
// together); the proposals are tests of phase `phase`. Returns the winner (answer if none
// beats it).
TestRecord RaceModelProposals(const TestRecord& answer, int phase,
                              const std::vector<Element>& elements, const BudgetPlan& plan,
                              int64_t limit, TestLedger& ledger, Judge& judge);

}  // namespace dca
