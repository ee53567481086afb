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
    return Settle({"compare", after, before, 0.0, 0, "rises from " + std::to_string(before),
                   "drops from " + std::to_string(before), true})
                   .above
               ? Step::kRise
               : Step::kDrop;
  }
  const double u = ledger_.Test(before).fitness.goal_diff;
  const double v = ledger_.Test(after).fitness.goal_diff;
  return v < u ? Step::kDrop : v > u ? Step::kRise : Step::kFlat;
}

bool Judge::Beats(int candidate, int incumbent) {
  if (sequential_.enabled) {
    return Settle({"beats", candidate, incumbent, 0.0, 0, "beats " + std::to_string(incumbent),
                   "does not beat " + std::to_string(incumbent), true})
        .above;
  }
  return ledger_.Test(candidate).fitness.BetterThan(ledger_.Test(incumbent).fitness);
}

std::optional<Judge::Difference> Judge::Differ(int a, int b) {
  if (sequential_.enabled) {
    // Orient by what the games show so far, then ask for a difference above the indifference:
    // an SPRT of "no difference" against "twice the indifference".
    const RunningStats so_far = PairedDifferences(ledger_.Scores(a), ledger_.Scores(b));
    const auto [better, worse] = so_far.mean() >= 0.0 ? std::pair{a, b} : std::pair{b, a};
    const Answer answer =
        Settle({"differ", better, worse, 0.0, 1, "differs from " + std::to_string(worse),
                "no different from " + std::to_string(worse), true});
    if (!answer.above) {
      return std::nullopt;
    }
    return Difference{better, worse, answer.mean, answer.threshold};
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
    const Answer answer = Settle({"accepts", candidate, current, t * std::log(u), 0,
                                  "accepted over " + std::to_string(current),
                                  "rejected against " + std::to_string(current), true});
    *probability = AcceptanceProbability(0.0, answer.mean, t);
    return answer.above;
  }
  *probability = AcceptanceProbability(ledger_.Test(current).fitness.goal_diff,
                                       ledger_.Test(candidate).fitness.goal_diff, t);
  return u < *probability;
}

Judge::Confirmation Judge::Confirms(int answer, int initial, double alpha) {
  const Answer result =
      Settle({"confirms", answer, initial, 0.0, 1, "confirmed over " + std::to_string(initial),
              "not confirmed over " + std::to_string(initial), false},
             alpha);
  const RunningStats differences =
      PairedDifferences(ledger_.Scores(answer), ledger_.Scores(initial));
  // Unsettled, the evidence decides: the better of the two by the paired mean, the start on a
  // tie.
  const bool better = result.settled ? result.above : result.mean > 0.0;
  return {better, result.settled, result.mean, static_cast<int>(differences.count())};
}

Judge::Answer Judge::Settle(const Question& q, std::optional<double> alpha) {
  int cap = std::min(ledger_.CapOf(q.a), ledger_.CapOf(q.b));
  if (precision_) {
    cap = std::min(cap, precision_->cap_pairs);
  }
  const int64_t games_before = ledger_.games_played();
  bool played_a = false, played_b = false;
  for (;;) {
    const RunningStats differences = PairedDifferences(ledger_.Scores(q.a), ledger_.Scores(q.b));
    SequentialTestConfig test = sequential_.test;
    if (alpha) {
      test.alpha = *alpha;
    }
    if (precision_ && differences.stddev() > 0.0) {
      // The indifference at which this sample's SPRT plays tie_pairs pairs on equal tests: its
      // boundary, a s^2 / (2 delta) in summed differences, is s sqrt(tie_pairs).
      test.indifference = std::log((1.0 - test.beta) / test.alpha) * differences.stddev() /
                          (2.0 * std::sqrt(static_cast<double>(precision_->tie_pairs)));
    }
    const double threshold = q.threshold + q.indifferences * test.indifference;
    Verdict verdict = SprtVerdict(test, differences, threshold);
    if (verdict == Verdict::kBelow && !q.stops_below) {
      verdict = Verdict::kUndecided;
    }
    const int pairs = std::min(ledger_.GamesOf(q.a), ledger_.GamesOf(q.b));
    const bool out_of_games = ledger_.IndicesLeft() == 0;
    if (verdict != Verdict::kUndecided || pairs >= cap || out_of_games) {
      Answer answer;
      answer.settled = verdict != Verdict::kUndecided;
      answer.above = verdict == Verdict::kAbove ||
                     (verdict == Verdict::kUndecided && differences.mean() > threshold);
      answer.mean = differences.mean();
      answer.threshold = threshold;
      const std::string how = answer.settled ? " (sprt)"
                              : pairs >= cap ? " (max games)"
                                             : " (budget spent)";
      for (auto [test_index, played, why] :
           {std::tuple{q.a, played_a, answer.above ? q.above : q.below},
            std::tuple{q.b, played_b, "compared by " + std::to_string(q.a)}}) {
        TestRecord record = ledger_.Test(test_index);
        if (played || record.stopped == TestLedger::kFirstStage) {
          record.stopped = why + how;
          ledger_.Annotate(record);
        }
      }
      ledger_.Decided({q.kind, q.a, q.b, threshold, answer.above, answer.settled,
                       static_cast<int>(differences.count()), answer.mean,
                       ledger_.games_played() - games_before});
      ledger_.Anticipate({});  // this decision needs no more games
      return answer;
    }
    const int stage = sequential_.stage;
    const int target = std::min(cap, pairs + stage);
    // Should this look not settle it, the next one plays on both tests.
    const int after = std::min(cap, target + stage);
    ledger_.Anticipate({{q.a, after}, {q.b, after}});
    played_a = ledger_.Extend(q.a, target) || played_a;
    played_b = ledger_.Extend(q.b, target) || played_b;
  }
}

}  // namespace dca
