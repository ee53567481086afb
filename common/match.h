// One game: the job that asks for it and the outcome that answers it. Runners (surrogate,
// rcssserver) turn jobs into outcomes; the outcome of a job depends only on the job.
#pragma once

#include <cstdint>
#include <string>

#include "common/design_point.h"

namespace dca {

enum class Side { kLeft, kRight };

// Which games a run plays (the runner spec's "games"; docs/evaluation.md): a search's, a batch
// evaluation's (the job's test index is the variant) or a tournament's (the job's test index is
// the team of the pool that plays the job's opponent).
enum class BatchGames { kSearch, kEvaluate, kTournament };

struct MatchJob {
  int64_t id = 0;           // the store's job id; 0 when the game has none (in process)
  int64_t test = 0;         // index of the test this game belongs to
  int opponent = 0;         // index into the config's opponent pool
  int game_index = 0;       // g: 0-based index of the game against this opponent
  uint64_t seed = 0;        // from (run seed, opponent, g): the same for every candidate
  Side side = Side::kLeft;  // the side of the optimised team
  DesignPoint design;
};

// Goals are from the optimised team's side.
struct GameOutcome {
  int goals_for = 0;
  int goals_against = 0;
  double duration_s = 0.0;
};

// Plays games. Implementations must be safe to call from one thread at a time per instance.
class MatchRunner {
 public:
  virtual ~MatchRunner() = default;
  // Throws std::runtime_error when the game could not be played.
  virtual GameOutcome Play(const MatchJob& job) = 0;
  // The one call allowed from another thread while Play runs: ends the game in progress as
  // soon as it can be ended cleanly (every process of it gone) and refuses every later one.
  // Play then throws. For a worker that stops without waiting for its games.
  virtual void Cancel() {}
};

}  // namespace dca

namespace dca {

// The seed of game g against opponent o: the same for every candidate (common random numbers),
// so all candidates meet the same heterogeneous player types. Fits rcssserver's int seed.
uint64_t GameSeed(uint64_t run_seed, int opponent, int game_index);
// Without common random numbers: a seed of its own for game g of test `test` against opponent o.
uint64_t TestGameSeed(uint64_t run_seed, int test, int opponent, int game_index);

}  // namespace dca
