// Dynamic Nash weights (docs/evaluation.md "Dynamic Nash weights"): the opponents' weights of
// the max-entropy Nash equilibrium of the meta-game made of their round robin and the optimised
// team's own row, so an opponent weighs more when it beats the team, and what beats it.
#pragma once

#include <vector>

namespace dca {

struct MetaGameWeights {
  // The equilibrium's weights of the opponents, renormalised to sum 1: the fitness weighs them
  // so, since a candidate plays the opponents, never the best design point itself.
  std::vector<double> opponents;
  double team_share = 0.0;  // the equilibrium's weight of the team itself
  // The team loses to no opponent, so the equilibrium is the team alone: the opponents' weights
  // are then the Nash weights of their round robin alone.
  bool team_dominates = false;
};

// The max-entropy Nash equilibrium of the antisymmetric game
//     [ 0      team_row ]
//     [ -row^T  payoff  ]
// with payoff[i][j] the mean goal difference of opponent i against j and team_row[j] the team's
// against opponent j. An empty team_row solves the opponents' round robin alone. Throws
// std::invalid_argument when the sizes disagree or a value is not finite.
MetaGameWeights DynamicNashWeights(const std::vector<std::vector<double>>& payoff,
                                   const std::vector<double>& team_row);

}  // namespace dca
