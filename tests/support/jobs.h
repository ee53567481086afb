// A match job as a master sends it, for tests and benchmarks that play games on a worker
// without a master's search: header-only, for targets that link dca_common.
#pragma once

#include <cstdint>
#include <string>

#include "common/config.h"
#include "common/random.h"
#include "common/wire/messages.h"

namespace dca::testing {

// Game `game` of test 1 against the config's first opponent, with the initial design point on
// the side the game's parity gives and the game's seed, as the job's first attempt.
inline wire::Job InitialDesignJob(const Config& config, int64_t id, int game, std::string lease) {
  wire::Job job;
  job.job = id;
  job.attempt = 1;
  job.lease = std::move(lease);
  job.match.test = 1;
  job.match.opponent = 0;
  job.match.game_index = game;
  job.match.seed = GameSeed(config.seed, 0, game);
  job.match.side = game % 2 == 0 ? Side::kLeft : Side::kRight;
  job.match.design = config.initial;
  return job;
}

}  // namespace dca::testing
