// The variants x opponents table of a batch evaluation (`dca-master table`), in the shape of
// the paper's Table 1: per cell goal difference, standard error, games, wins/draws/losses and
// points; per variant the weighted fitness over the pool. Read from the jobs, so it also shows
// a batch that is still running.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/design_point.h"
#include "common/statistics.h"
#include "master/query/formats.h"
#include "master/store/run_store.h"

namespace dca {

struct BatchRow {
  std::string variant;
  int test = 0;
  DesignPoint design;
  std::vector<OpponentResult> cells;  // by opponent
  std::optional<Fitness> fitness;     // once every opponent with weight > 0 has a game
};

struct BatchTable {
  std::string run;
  int games = 0;  // asked per variant and opponent
  std::vector<std::string> opponents;
  std::vector<double> weights;
  std::vector<BatchRow> rows;
};

// Throws StoreError when the store holds no batch evaluation.
BatchTable ReadBatchTable(const RunStore& store);

// table     the matrix "goal_diff ± std_error" per cell plus the fitness, then one line per cell
//           with games, wins, draws, losses and mean points; 5 decimals, points 3
// csv       one line per cell: variant,test,design,opponent,weight,games,goal_diff,std_error,
//           wins,draws,losses,points,fitness,fitness_std_error,fitness_points (exact numbers)
// json      an array with one object per variant, its cells under "opponents"
// markdown  the paper's Table 1 (Version, Goal diff. and Std. error per opponent, Fitness),
//           then a table of games, W, D, L and points per cell
std::string FormatBatchTable(const BatchTable& table, Format format);

}  // namespace dca
