#include "master/search/phase2.h"

#include <cmath>

#include <spdlog/spdlog.h>

#include "master/search/propose.h"

namespace dca {

double AcceptanceProbability(double current_value, double candidate_value, double temperature) {
  const double delta = current_value - candidate_value;
  return delta <= 0.0 ? 1.0 : std::exp(-delta / temperature);
}

TestRecord RunPhase2(const Phase2Config& config, uint64_t run_seed, const Phase1Result& phase1,
                     TestLedger& ledger) {
  TestRecord current =
      ledger.Evaluate(2, phase1.best.design, config.reevaluate_games,
                      "re-evaluation of test " + std::to_string(phase1.best.index));
  current.mark = "*";
  ledger.Publish(current);
  TestRecord best = current;

  const int n = static_cast<int>(current.design.size());
  const int shift_at_start = config.max_shift_at_start > 0 ? config.max_shift_at_start : n - 1;
  for (int k = 0; k < config.tests; ++k) {
    const double t = config.t_start - k * config.t_step;
    const int index = ledger.next_index();
    Rng rng(HashSeed(Stream::kProposal, {run_seed, static_cast<uint64_t>(index)}));
    const std::optional<Move> move = Propose(
        current.design, phase1.constraints, MaxShift(shift_at_start, t, config.t_start),
        [&](const DesignPoint& d) { return ledger.WasEvaluated(d); }, rng);
    if (!move) {
      spdlog::info("phase 2 ends early: no move from {} keeps the violated constraints from rising",
                   current.design.ToString());
      break;
    }

    TestRecord candidate = ledger.Evaluate(2, move->result, config.games, move->Describe());
    const double p =
        AcceptanceProbability(current.fitness.goal_diff, candidate.fitness.goal_diff, t);
    const bool accepted =
        UniformDraw(Stream::kAcceptance, {run_seed, static_cast<uint64_t>(index)}) < p;
    candidate.temperature = t;
    candidate.acceptance = p;
    candidate.mark = !accepted ? "r" : candidate.fitness.BetterThan(current.fitness) ? "*" : "a";
    ledger.Publish(candidate);
    if (candidate.fitness.BetterThan(best.fitness)) {
      best = candidate;
    }
    if (accepted) {
      current = candidate;
    }
  }
  return best;
}

}  // namespace dca
