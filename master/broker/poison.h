// Poison games: a job that kills the workers that play it. A lost lease (its worker went
// silent) is never a failure of the game, since on a busy cluster workers die and stop all the
// time; a job is failed as poison only when more distinct workers died holding it than the
// run's own rate of deaths explains. docs/protocol.md states the rule and why it is safe.
#pragma once

#include <cstdint>
#include <string>

#include "master/store/run_store.h"

namespace dca {

// The rule's numbers (docs/protocol.md, poison games).
inline constexpr int kPoisonMinWorkers = 3;        // distinct workers dead while holding it
inline constexpr double kPoisonFalseAlarm = 1e-3;  // chance of failing a healthy job, per run
inline constexpr double kPoisonPriorLeases = 20;   // weight of the run's overall death rate
inline constexpr double kPoisonRateZ = 3.09;       // one-sided 99.9% bound on the rate

struct PoisonVerdict {
  bool poison = false;
  int workers = 0;               // distinct workers that died holding the job
  double death_rate = 0.0;       // upper bound on the chance that a re-leased game's worker dies
  double chance = 1.0;           // of the job's losses after its first at that rate, times the
                                 // run's jobs ever lost (the Bonferroni bound)
  std::string Describe() const;  // for the job's failure and the log
};

// Judges `job` (its losses since any --retry-failed) against the run's leases and deaths,
// `run` including the job's own.
PoisonVerdict JudgePoison(const LeaseLosses& run, const JobRecord& job);

// P(X >= k) for X ~ Binomial(n, p).
double BinomialTail(int n, int k, double p);

}  // namespace dca
