#include "master/search/model_race.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace dca {

namespace {

// Proposals raced at most: each costs a decision's games.
constexpr int kMostProposals = 3;
// Rounds of proposals at most: later rounds refit with the earlier rounds' games. Ten rather
// than five: the search benchmark's answers gained from the rounds that five left unplayed.
constexpr int kMostRounds = 10;
// A model whose form does not hold leaves far more than 5% of the tests outside two standard
// errors of its predictions; below this share it proposes nothing.
constexpr double kFewestWithinTwoErrors = 0.8;

std::vector<ModelTest> TestsOf(const TestLedger& ledger) {
  std::vector<ModelTest> tests;
  for (int i = 0; i < ledger.next_index(); ++i) {
    const std::vector<double>& scores = ledger.Scores(i);
    // A game index with a missing game (NaN) ends what the model may read of the test.
    const auto end =
        std::find_if(scores.begin(), scores.end(), [](double score) { return std::isnan(score); });
    tests.push_back({ledger.Test(i).design, std::vector<double>(scores.begin(), end)});
  }
  return tests;
}

// The single insertion moves of `from`, then its swaps of two elements: a swap of distant
// ranks is two insertions away, which the phases' moves rarely reach.
void AppendMoves(const DesignPoint& from, std::vector<DesignPoint>& designs) {
  const std::vector<Element>& order = from.order();
  for (Element e : order) {
    for (int r = 1; r <= static_cast<int>(order.size()); ++r) {
      designs.push_back(from.WithMoved(e, r));
    }
  }
  for (size_t i = 0; i < order.size(); ++i) {
    for (size_t j = i + 1; j < order.size(); ++j) {
      designs.push_back(from.WithSwapped(order[i], order[j]));
    }
  }
}

}  // namespace

std::vector<ModelProposal> ProposeFromModel(
    const FitnessModel& model, const DesignPoint& answer,
    const std::function<bool(const DesignPoint&)>& was_evaluated) {
  const DesignPoint best = model.Best();
  std::vector<DesignPoint> designs = {best};
  AppendMoves(best, designs);
  AppendMoves(answer, designs);
  std::vector<ModelProposal> proposals;
  std::set<DesignPoint> seen;
  for (const DesignPoint& design : designs) {
    // An adjacent swap is also two insertions, and each move set holds its own start.
    if (!seen.insert(design).second || was_evaluated(design)) {
      continue;
    }
    const Estimate d = model.Difference(design, answer);
    if (d.mean > 0.0) {
      proposals.push_back({design, d});
    }
  }
  const bool best_first = !proposals.empty() && proposals.front().design == best;
  std::stable_sort(proposals.begin() + (best_first ? 1 : 0), proposals.end(),
                   [](const ModelProposal& a, const ModelProposal& b) {
                     return a.over_answer.mean - a.over_answer.std_error >
                            b.over_answer.mean - b.over_answer.std_error;
                   });
  if (proposals.size() > kMostProposals) {
    proposals.resize(kMostProposals);
  }
  return proposals;
}

TestRecord RaceModelProposals(const TestRecord& answer, int phase,
                              const std::vector<Element>& elements, const BudgetPlan& plan,
                              int64_t limit, TestLedger& ledger, Judge& judge) {
  ledger.SetLimit(limit);
  TestRecord best = answer;
  // Rounds: each fits the model to every game so far, the last round's included, and races
  // what it proposes, until the reserve is spent or the model proposes nothing new.
  for (int round = 0; round < kMostRounds && ledger.IndicesLeft() > 0; ++round) {
    const FitnessModel model = FitnessModel::Fit(TestsOf(ledger), elements);
    if (!model.identified()) {
      spdlog::info("the fitness model is not identified by {} games; no proposal is raced",
                   model.games());
      break;
    }
    const double within = model.ShareWithinTwoErrors();
    if (within < kFewestWithinTwoErrors) {
      spdlog::warn(
          "the fitness model fits the played tests badly ({:.0f}% within two standard errors of "
          "its predictions); the answer stands on the games alone",
          100.0 * within);
      break;
    }
    const std::vector<ModelProposal> proposals = ProposeFromModel(
        model, best.design, [&](const DesignPoint& d) { return ledger.WasEvaluated(d); });
    if (proposals.empty()) {
      spdlog::info("the fitness model predicts nothing new better than test {}", best.index);
      break;
    }
    judge.SetPrecision(
        plan.Race(ledger.IndicesLeft() * plan.opponents(), static_cast<int>(proposals.size())));
    for (const ModelProposal& proposal : proposals) {
      const std::string note =
          fmt::format("model proposal: {:+.4f} (se {:.4f}) over test {}", proposal.over_answer.mean,
                      proposal.over_answer.std_error, best.index);
      int index = 0;
      try {
        index = ledger.Evaluate(phase, proposal.design, plan.TestCap(), note).index;
      } catch (const BudgetSpent&) {
        return best;
      }
      const bool beats = judge.Beats(index, best.index);
      // Published once decided, as a phase-2 candidate is.
      TestRecord record = ledger.Test(index);
      if (beats) {
        record.mark = "*";
      } else if (record.phase == 2) {
        record.mark = "r";
      }
      ledger.Publish(record);
      if (beats) {
        ledger.NewBest(index);
        best = ledger.Test(index);
      }
    }
  }
  return best;
}

}  // namespace dca
