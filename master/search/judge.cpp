#include "master/search/judge.h"

#include <algorithm>
#include <cmath>

#include "common/sequential.h"

namespace dca {

double AcceptanceProbability(double current_value, double candidate_value, double temperature) {
  const double delta = current_value - candidate_value;
  return delta <= 0.0 ? 1.0 : std::exp(-delta / temperature);
}

Judge::Step Judge::Compare(int before, int after) {
  if (sequential_.enabled) {
    return SettledAbove(after, before, 0.0, "rises from " + std::to_string(before),
                        "drops from " + std::to_string(before))
               ? Step::kRise
               : Step::kDrop;
  }
  const double u = ledger_.Test(before).fitness.goal_diff;
  const double v = ledger_.Test(after).fitness.goal_diff;
  return v < u ? Step::kDrop : v > u ? Step::kRise : Step::kFlat;
}

bool Judge::Beats(int candidate, int incumbent) {
  if (sequential_.enabled) {
    return SettledAbove(candidate, incumbent, 0.0, "beats " + std::to_string(incumbent),
                        "does not beat " + std::to_string(incumbent));
  }
  return ledger_.Test(candidate).fitness.BetterThan(ledger_.Test(incumbent).fitness);
}

std::optional<Judge::Difference> Judge::Differ(int a, int b) {
  if (sequential_.enabled) {
    // Orient by what the games show so far, then ask for a difference above the indifference:
    // an SPRT of "no difference" against "twice the indifference".
    const RunningStats so_far = PairedDifferences(ledger_.Scores(a), ledger_.Scores(b));
    const auto [better, worse] = so_far.mean() >= 0.0 ? std::pair{a, b} : std::pair{b, a};
    double mean = 0.0;
    const double threshold = sequential_.test.indifference;
    if (!SettledAbove(better, worse, threshold, "differs from " + std::to_string(worse),
                      "no different from " + std::to_string(worse), &mean)) {
      return std::nullopt;
    }
    return Difference{better, worse, mean, threshold};
  }
  const Fitness& fa = ledger_.Test(a).fitness;
  const Fitness& fb = ledger_.Test(b).fitness;
  const double difference = std::abs(fa.goal_diff - fb.goal_diff);
  const double threshold = threshold_se_ * std::max(fa.std_error, fb.std_error);
  if (!(difference > threshold)) {
    return std::nullopt;
  }
  return fa.goal_diff > fb.goal_diff ? Difference{a, b, difference, threshold}
                                     : Difference{b, a, difference, threshold};
}

bool Judge::Accepts(int candidate, int current, double t, double u, double* probability) {
  if (sequential_.enabled) {
    // u < exp((f(candidate) - f(current)) / T)  <=>  f(candidate) - f(current) > T ln u.
    double mean = 0.0;
    const bool accepted = SettledAbove(candidate, current, t * std::log(u),
                                       "accepted over " + std::to_string(current),
                                       "rejected against " + std::to_string(current), &mean);
    *probability = AcceptanceProbability(0.0, mean, t);
    return accepted;
  }
  *probability = AcceptanceProbability(ledger_.Test(current).fitness.goal_diff,
                                       ledger_.Test(candidate).fitness.goal_diff, t);
  return u < *probability;
}

bool Judge::SettledAbove(int a, int b, double threshold, const std::string& above,
                         const std::string& below, double* mean_difference) {
  const int cap = std::min(ledger_.CapOf(a), ledger_.CapOf(b));
  bool played_a = false, played_b = false;
  for (;;) {
    const RunningStats differences = PairedDifferences(ledger_.Scores(a), ledger_.Scores(b));
    const Verdict verdict = SprtVerdict(sequential_.test, differences, threshold);
    const int pairs = std::min(ledger_.GamesOf(a), ledger_.GamesOf(b));
    if (verdict != Verdict::kUndecided || pairs >= cap) {
      const bool is_above = verdict == Verdict::kAbove ||
                            (verdict == Verdict::kUndecided && differences.mean() > threshold);
      const std::string how = verdict == Verdict::kUndecided ? " (max games)" : " (sprt)";
      for (auto [test, played, why] :
           {std::tuple{a, played_a, is_above ? above : below},
            std::tuple{b, played_b, "compared by " + std::to_string(a)}}) {
        TestRecord record = ledger_.Test(test);
        if (played || record.stopped == TestLedger::kFirstStage) {
          record.stopped = why + how;
          ledger_.Annotate(record);
        }
      }
      if (mean_difference) {
        *mean_difference = differences.mean();
      }
      ledger_.Anticipate({});  // this decision needs no more games
      return is_above;
    }
    const int target = std::min(cap, pairs + sequential_.stage);
    // Should this look not settle it, the next one plays on both tests.
    const int after = std::min(cap, target + sequential_.stage);
    ledger_.Anticipate({{a, after}, {b, after}});
    played_a = ledger_.Extend(a, target) || played_a;
    played_b = ledger_.Extend(b, target) || played_b;
  }
}

}  // namespace dca
