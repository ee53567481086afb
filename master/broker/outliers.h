// Workers whose games are out of line: a healthy worker's games of a test look like the other
// workers' games of the same test (same design point, opponents and seeds drawn alike), so its
// mean goal difference less theirs, game by game, is near 0. A worker with another rcssserver or
// team build, or too loaded to keep up in synch mode, drifts away. docs/protocol.md states the
// rule; status shows every worker's z and the master warns of those past kOutlierZ.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "master/store/run_store.h"

namespace dca {

// |z| past which a worker is flagged, and the paired games it needs first. With dozens of
// workers checked again and again, 4 keeps false alarms rare (two-sided p = 6e-5 per check).
inline constexpr double kOutlierZ = 4.0;
inline constexpr int64_t kOutlierMinGames = 30;

struct WorkerOutlier {
  std::string worker;
  int64_t games = 0;           // its games of tests and opponents other workers played too
  double mean_residual = 0.0;  // mean of (its goal difference - the others' mean there)
  std::optional<double> z;     // mean_residual / its standard error; none below 2 games
  bool flagged() const {
    return games >= kOutlierMinGames && z && (*z > kOutlierZ || *z < -kOutlierZ);
  }
};

// One entry per worker of `sums` (RunStore::SumGamesByWorker), by name: each game of the
// worker is compared with the mean of the other workers' games of the same test and opponent,
// leaving out of those means the workers found out of line (worst first, while at least two
// others are left), so that one bad worker does not make the healthy ones look bad.
std::vector<WorkerOutlier> FindOutliers(const std::vector<WorkerGameSums>& sums);

}  // namespace dca
