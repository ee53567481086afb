// Nash averaging (Balduzzi, Tuyls, Perolat, Graepel, "Re-evaluating Evaluation", NeurIPS 2018):
// the maximum-entropy Nash equilibrium of the symmetric zero-sum game whose payoff is a
// tournament's antisymmetrised matrix. Equilibria come from linear programs solved by GLPK;
// docs/evaluation.md describes the method and its tolerances.
#pragma once

#include <cstddef>
#include <vector>

namespace dca {

struct NashOptions {
  // Slack of the equilibrium set, relative to the largest |payoff| (at least 1): p is an
  // equilibrium when p^T A >= v - slack in every column.
  double equilibrium_tolerance = 1e-9;
  // A strategy whose largest weight over the equilibrium set is below this is outside the
  // support and gets weight 0.
  double support_tolerance = 1e-6;
  // Frank-Wolfe stops when its duality gap (an upper bound of the entropy still to gain) is
  // below this, or after max_iterations.
  double entropy_tolerance = 1e-10;
  int max_iterations = 10000;
};

struct NashResult {
  std::vector<double> weights;  // the max-entropy equilibrium p, sums to 1
  std::vector<double> rating;   // the Nash average (A p)_i of every strategy, <= value
  double value = 0.0;           // the game's value (0 for an antisymmetric matrix)
  double entropy = 0.0;         // of weights, in nats
  double gap = 0.0;             // final Frank-Wolfe duality gap
  int iterations = 0;           // Frank-Wolfe iterations
  int linear_programs = 0;      // LPs solved in all
  bool unique = false;          // the equilibrium set is one point (up to the tolerances)
};

// A = (M - M^T) / 2 of a square matrix M (rows against columns).
std::vector<std::vector<double>> Antisymmetrise(const std::vector<std::vector<double>>& m);

// The max-entropy Nash equilibrium of the game with payoff Antisymmetrise(payoff) for the row
// player. Throws std::invalid_argument for an empty or non-square or non-finite matrix and
// std::runtime_error when GLPK fails.
NashResult MaxEntropyNash(const std::vector<std::vector<double>>& payoff,
                          const NashOptions& options = {});

}  // namespace dca
