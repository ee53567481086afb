#include "master/batch/tournament.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "master/batch/plan.h"
#include "master/tournament/results.h"
#include "master/workers.h"

namespace dca {
namespace {

// One test per team: its games against every other team, pooled as one opponent would be.
void SaveTeams(const Config& plan, RunStore& store, const TournamentResults& results) {
  for (size_t i = 0; i < results.teams.size(); ++i) {
    OpponentResult all;
    for (const OpponentResult& pair : results.pairs[i]) {
      all.Merge(pair);
    }
    TestRecord test;
    test.index = static_cast<int>(i);
    test.phase = 0;  // not a search phase: a tournament
    test.design = plan.initial;
    test.fitness = PoolFitness({all}, {1.0});
    test.note = "team " + results.teams[i];
    store.SaveTest(test);
  }
}

}  // namespace

BatchSummary RunTournament(const Config& plan, RunStore& store, const RunOptions& options,
                           const std::atomic<bool>& stop) {
  using Clock = std::chrono::steady_clock;
  CheckSameRun(plan, store, "tournament");
  BatchSummary summary;
  summary.total = static_cast<int>(plan.opponents.size());
  if (store.State() == "finished") {
    summary.already_finished = true;
    summary.stored = static_cast<int>(store.LoadTests().size());
    return summary;
  }
  try {
    WithWorkers(
        plan, store, options, BatchRunnerSpec(plan, "tournament"), "the tournament is finished",
        [&](Broker& broker) {
          const std::vector<JobRecord> jobs = store.EnsureJobs(ShardTournament(plan));
          int64_t already_done = 0;
          for (const JobRecord& job : jobs) {
            already_done += job.state == "done";
          }
          if (already_done > 0) {
            spdlog::info("tournament: {} of {} games already in the database", already_done,
                         jobs.size());
          }
          const Clock::time_point start = Clock::now();
          const auto progress = [&](const BrokerStats& stats, int64_t done, int64_t total) {
            // What `dca-master status` shows of the broker while the games run.
            store.PutInfo("broker", StatusJson(stats));
            const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
            const double rate = static_cast<double>(done - already_done) / std::max(seconds, 1e-9);
            spdlog::info(
                "tournament: {}/{} games | {} workers, {}/{} slots busy | {:.0f} games/s, ETA "
                "{:.0f} s",
                done, total, stats.workers, stats.busy, stats.slots, rate,
                rate > 0 ? static_cast<double>(total - done) / rate : 0.0);
          };
          broker.Play(jobs, {}, stop, progress);
        });
  } catch (const Interrupted&) {
    summary.interrupted = true;
    return summary;
  }
  SaveTeams(plan, store, ReadTournament(store));
  store.SetState("finished");
  summary.stored = summary.total;
  return summary;
}

}  // namespace dca
