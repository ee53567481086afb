// Workers whose games are out of line: a healthy worker's games look like the other workers'
// games of the same test, opponent and game index, so its goal differences less theirs are near
// 0. A worker with another rcssserver or team build, or too loaded to keep up in synch mode,
// drifts away. docs/protocol.md states the rule; the broker checks it about once a minute and
// keeps the result in the store's info "outliers", which `status` shows.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "master/store/run_store.h"

namespace dca {

// |z| past which a worker is flagged, and the paired games it needs first. With dozens of
// workers checked again and again, 4 keeps false alarms rare (two-sided p = 6e-5 per check).
inline constexpr double kOutlierZ = 4.0;
inline constexpr int64_t kOutlierMinGames = 30;

struct WorkerOutlier {
  std::string worker;
  int64_t games = 0;           // its games of tests that other workers played too
  int64_t seeds = 0;           // the (opponent, game index) they are spread over
  double mean_residual = 0.0;  // mean of (its goal difference - what the others' games say)
  std::optional<double> z;     // mean_residual / its standard error; none below 2 seeds
  bool flagged() const {
    return games >= kOutlierMinGames && z && (*z > kOutlierZ || *z < -kOutlierZ);
  }
};

// One entry per worker of `games` (RunStore::LoadWorkerGames), by name. Each game of a worker
// is compared with what the other workers' games say of it: the mean of their games of its test
// and opponent, plus the effect of its common seed, which is the mean over their games of the
// same opponent and game index (of any test) of each game less its own test's mean, where other
// workers played that seed. Games share their seed's effect across tests, so the residuals of
// one seed are not independent: the standard error is clustered by (opponent, game index). The
// workers found out of line leave the references (worst first, while at least two others are left),
// so that one bad worker does not make the healthy ones look bad.
std::vector<WorkerOutlier> FindOutliers(const WorkerGames& games);

// The result as the store's info "outliers" keeps it, and back.
nlohmann::json OutliersJson(const std::vector<WorkerOutlier>& outliers);
std::vector<WorkerOutlier> OutliersFromJson(const nlohmann::json& json);

}  // namespace dca
