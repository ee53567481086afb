#include "master/batch/evaluate.h"

#include <spdlog/spdlog.h>

#include "master/batch/plan.h"
#include "master/evaluation/distributed_evaluator.h"
#include "master/workers.h"

namespace dca {

BatchSummary RunEvaluate(const Config& plan, RunStore& store, const RunOptions& options,
                         const std::atomic<bool>& stop) {
  CheckSameRun(plan, store, "evaluate");
  const std::vector<BatchVariant>& variants = plan.evaluate->variants;
  BatchSummary summary;
  summary.total = static_cast<int>(variants.size());
  summary.stored = static_cast<int>(store.LoadTests().size());
  if (store.State() == "finished") {
    summary.already_finished = true;
    return summary;
  }
  if (summary.stored > 0) {
    spdlog::info("resuming: {} of {} variants stored", summary.stored, summary.total);
  }
  std::string best = "-";
  std::optional<Fitness> best_fitness;
  try {
    WithWorkers(
        plan, store, options, BatchRunnerSpec(plan, "evaluate"), "the batch is finished",
        [&](Broker& broker) {
          DistributedEvaluator evaluator(plan, store, broker, stop, [&] { return best; });
          for (int v = summary.stored; v < summary.total; ++v) {
            const BatchVariant& variant = variants[v];
            TestRecord test;
            test.index = v;
            test.phase = 0;  // not a search phase: a batch evaluation
            test.design = variant.design;
            test.fitness = evaluator.Evaluate({v, variant.design, plan.evaluate->games, 0}).fitness;
            test.note = "variant " + variant.name;
            store.SaveTest(test);
            summary.stored = v + 1;
            if (!best_fitness || test.fitness.BetterThan(*best_fitness)) {
              best_fitness = test.fitness;
              best = fmt::format("{} {:+.5f}", variant.name, test.fitness.goal_diff);
            }
            spdlog::info("variant {} ({}/{}) [{}] {:+.5f} ± {:.5f} ({} games) | best {}",
                         variant.name, v + 1, summary.total, variant.design.ToString(),
                         test.fitness.goal_diff, test.fitness.std_error, test.fitness.games, best);
          }
        });
  } catch (const Interrupted&) {
    summary.interrupted = true;
    return summary;
  }
  store.SetState("finished");
  return summary;
}

}  // namespace dca
