#include "master/broker/poison.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <spdlog/fmt/fmt.h>

namespace dca {

double BinomialTail(int n, int k, double p) {
  if (k <= 0) {
    return 1.0;
  }
  if (k > n || p <= 0.0) {
    return 0.0;
  }
  if (p >= 1.0) {
    return 1.0;
  }
  double tail = 0.0;
  for (int i = k; i <= n; ++i) {
    const double log_term = std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) +
                            i * std::log(p) + (n - i) * std::log1p(-p);
    tail += std::exp(log_term);
  }
  return std::min(1.0, tail);
}

PoisonVerdict JudgePoison(const LeaseLosses& run, const JobRecord& job) {
  PoisonVerdict verdict;
  std::set<std::string> workers;
  std::map<std::string, int64_t> own_later_losses;  // by death, the first loss aside
  for (size_t i = 0; i < job.losses.size(); ++i) {
    workers.insert(job.losses[i].worker);
    own_later_losses[job.losses[i].death] += i > 0;
  }
  verdict.workers = static_cast<int>(workers.size());
  if (job.losses.size() < 2) {
    return verdict;
  }
  const int later_losses = static_cast<int>(job.losses.size()) - 1;
  const int later_leases = std::max(job.leases_after_first_loss, later_losses);

  // The rate is that of leases of games lost before, as this job's later leases are: they go
  // back to the head of the queue and out at once, often to a worker that has just restarted,
  // so on a cluster where workers die they die more often than a lease of a fresh game. Other
  // games lost in this job's deaths died of what killed the worker, this job if it is poison,
  // and are no evidence of the run's rate: they are left out, as are the job's own leases.
  int64_t co_victims = 0;
  for (const auto& [death, own] : own_later_losses) {
    const auto in_run = run.re_lost_by_death.find(death);
    if (in_run != run.re_lost_by_death.end()) {
      co_victims += std::max<int64_t>(0, in_run->second - own);
    }
  }
  const double leases =
      static_cast<double>(std::max<int64_t>(0, run.re_leases - later_leases - co_victims));
  const double lost =
      std::clamp(static_cast<double>(run.re_lost - later_losses - co_victims), 0.0, leases);
  // Few re-leases say little: the run's overall rate of deaths per lease is the prior, worth
  // kPoisonPriorLeases leases, and the bound is one-sided 99.9%.
  const double overall =
      (static_cast<double>(run.lost) + 1.0) / (static_cast<double>(run.leases) + 2.0);
  const double weight = leases + kPoisonPriorLeases;
  const double rate = (lost + kPoisonPriorLeases * overall) / weight;
  verdict.death_rate = std::min(1.0, rate + kPoisonRateZ * std::sqrt(rate * (1.0 - rate) / weight));
  // Bonferroni over every job of the run that was ever lost: each one had its chance.
  verdict.chance = std::min(1.0, BinomialTail(later_leases, later_losses, verdict.death_rate) *
                                     static_cast<double>(std::max<int64_t>(1, run.jobs_lost)));
  verdict.poison = verdict.workers >= kPoisonMinWorkers && verdict.chance < kPoisonFalseAlarm;
  return verdict;
}

std::string PoisonVerdict::Describe() const {
  return fmt::format(
      "poison: {} distinct workers died while holding it, a chance of {:.1e} at the run's rate of "
      "{:.3f} deaths per lease of a game lost before (the rule: at least {} workers and a chance "
      "below {}; docs/protocol.md, poison games)",
      workers, chance, death_rate, kPoisonMinWorkers, kPoisonFalseAlarm);
}

}  // namespace dca
