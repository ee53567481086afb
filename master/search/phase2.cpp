#include "master/search/phase2.h"

#include <spdlog/spdlog.h>

#include "master/search/propose.h"

namespace dca {

TestRecord RunPhase2(const Phase2Config& config, uint64_t run_seed, const Phase1Result& phase1,
                     TestLedger& ledger, Judge& judge, const BudgetPlan* plan) {
  const int64_t games_before = ledger.games_played();
  const int64_t phase_games = plan ? plan->search_games() - games_before : 0;
  if (plan) {
    judge.SetPrecision(plan->Phase2(phase_games));
  }
  const double t_last = config.t_start - (config.tests - 1) * config.t_step;
  // The temperature of the phase's k-th move: by the games spent with a budget, else by k.
  auto temperature = [&](int k) {
    if (!plan) {
      return config.t_start - k * config.t_step;
    }
    const double spent = static_cast<double>(ledger.games_played() - games_before) /
                         static_cast<double>(std::max<int64_t>(phase_games, 1));
    return config.t_start - (config.t_start - t_last) * std::min(spent, 1.0);
  };
  const int test_games = plan ? plan->TestCap() : config.games;

  TestRecord first;
  try {
    first = ledger.Evaluate(2, phase1.best.design, plan ? test_games : config.reevaluate_games,
                            "re-evaluation of test " + std::to_string(phase1.best.index));
  } catch (const BudgetSpent&) {
    return phase1.best;
  }
  first.mark = "*";
  ledger.Publish(first);
  ledger.NewBest(first.index);
  int current = first.index;
  int best = first.index;

  const int n = static_cast<int>(first.design.size());
  const int shift_at_start = config.max_shift_at_start > 0 ? config.max_shift_at_start : n - 1;
  for (int k = 0; plan || k < config.tests; ++k) {
    const double t = temperature(k);
    const int index = ledger.next_index();
    Rng rng(HashSeed(Stream::kProposal, {run_seed, static_cast<uint64_t>(index)}));
    const std::optional<Move> move = Propose(
        ledger.Test(current).design, phase1.constraints,
        MaxShift(shift_at_start, t, config.t_start),
        [&](const DesignPoint& d) { return ledger.WasEvaluated(d); }, rng);
    if (!move) {
      spdlog::info("phase 2 ends early: no move from {} keeps the violated constraints from rising",
                   ledger.Test(current).design.ToString());
      break;
    }

    // The decisions come before the candidate is published, so a fixed-sample test is stored
    // once, complete; a sequential one may have played further stages by then.
    try {
      ledger.Evaluate(2, move->result, test_games, move->Describe());
    } catch (const BudgetSpent&) {
      break;
    }
    if (plan || k + 1 < config.tests) {
      // While the judge decides, the likeliest next candidate: the next proposal from X, should
      // this one be rejected, as the next round will draw it.
      ledger.AnticipateNewTest(2, config.games, [&]() -> std::optional<DesignPoint> {
        Rng next_rng(HashSeed(Stream::kProposal, {run_seed, static_cast<uint64_t>(index + 1)}));
        const double next_t = plan ? t : config.t_start - (k + 1) * config.t_step;
        const std::optional<Move> next = Propose(
            ledger.Test(current).design, phase1.constraints,
            MaxShift(shift_at_start, next_t, config.t_start),
            [&](const DesignPoint& d) { return d == move->result || ledger.WasEvaluated(d); },
            next_rng);
        return next ? std::optional(next->result) : std::nullopt;
      });
    }
    const double u = UniformDraw(Stream::kAcceptance, {run_seed, static_cast<uint64_t>(index)});
    double p = 0.0;
    const bool accepted = judge.Accepts(index, current, t, u, &p);
    // With fixed samples "*" is an accepted improvement on X, and the best is the highest
    // fitness; a sequential phase marks "*" only what its decisions settle as the new best.
    const bool sequential = judge.sequential();
    const bool new_best = sequential
                              ? accepted && judge.Beats(index, best)
                              : ledger.Test(index).fitness.BetterThan(ledger.Test(best).fitness);
    const bool improves =
        sequential ? new_best : ledger.Test(index).fitness.BetterThan(ledger.Test(current).fitness);
    TestRecord candidate = ledger.Test(index);
    candidate.temperature = t;
    candidate.acceptance = p;
    candidate.mark = !accepted ? "r" : improves ? "*" : "a";
    ledger.Publish(candidate);
    if (new_best) {
      best = index;
      ledger.NewBest(best);
    }
    if (accepted) {
      current = index;
    }
  }
  return ledger.Test(best);
}

}  // namespace dca
