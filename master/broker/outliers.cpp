#include "master/broker/outliers.h"

#include <cmath>
#include <map>
#include <set>

namespace dca {

namespace {

// Every worker's residuals against the other workers' games of the same cells, leaving the
// workers in `excluded` out of every reference (their own residuals are still computed).
std::vector<WorkerOutlier> Residuals(const std::vector<WorkerGameSums>& sums,
                                     const std::set<std::string>& excluded) {
  struct Sums {
    int64_t games = 0;
    double sum = 0.0, sum_sq = 0.0;
  };
  std::map<std::string, Sums> by_worker;
  // The sums come ordered by test and opponent: one cell at a time.
  for (size_t begin = 0; begin < sums.size();) {
    size_t end = begin;
    int64_t games = 0;
    double total = 0.0;
    while (end < sums.size() && sums[end].test == sums[begin].test &&
           sums[end].opponent == sums[begin].opponent) {
      if (!excluded.contains(sums[end].worker)) {
        games += sums[end].games;
        total += sums[end].sum;
      }
      ++end;
    }
    for (size_t i = begin; i < end; ++i) {
      const WorkerGameSums& own = sums[i];
      Sums& r = by_worker[own.worker];
      const bool counted = !excluded.contains(own.worker);
      const int64_t others = games - (counted ? own.games : 0);
      if (others == 0) {
        continue;  // no other worker played here: nothing to compare with
      }
      // Each game x less the others' mean m: sum (x - m) and sum (x - m)^2 from the sums.
      const double m = (total - (counted ? own.sum : 0.0)) / static_cast<double>(others);
      const double n = static_cast<double>(own.games);
      r.games += own.games;
      r.sum += own.sum - n * m;
      r.sum_sq += own.sum_sq - 2.0 * m * own.sum + n * m * m;
    }
    begin = end;
  }
  std::vector<WorkerOutlier> outliers;
  for (const auto& [worker, r] : by_worker) {
    WorkerOutlier o;
    o.worker = worker;
    o.games = r.games;
    if (r.games > 0) {
      const double n = static_cast<double>(r.games);
      o.mean_residual = r.sum / n;
      if (r.games >= 2) {
        const double variance =
            std::max(0.0, (r.sum_sq - n * o.mean_residual * o.mean_residual) / (n - 1.0));
        if (variance > 0.0) {
          o.z = o.mean_residual / std::sqrt(variance / n);
        }
      }
    }
    outliers.push_back(o);
  }
  return outliers;
}

}  // namespace

std::vector<WorkerOutlier> FindOutliers(const std::vector<WorkerGameSums>& sums) {
  // A worker far out of line drags the others' references its way, so that with few workers
  // the healthy ones look out of line too. So the worst flagged worker leaves the references
  // and everyone is compared again, until no other worker is flagged (an iterated Grubbs test).
  std::set<std::string> excluded;
  while (true) {
    std::vector<WorkerOutlier> outliers = Residuals(sums, excluded);
    const WorkerOutlier* worst = nullptr;
    for (const WorkerOutlier& o : outliers) {
      if (o.flagged() && !excluded.contains(o.worker) &&
          (worst == nullptr || std::abs(*o.z) > std::abs(*worst->z))) {
        worst = &o;
      }
    }
    if (worst == nullptr || excluded.size() + 2 >= outliers.size()) {
      return outliers;  // nothing more to take out, or too few left to compare with
    }
    excluded.insert(worst->worker);
  }
}

}  // namespace dca
