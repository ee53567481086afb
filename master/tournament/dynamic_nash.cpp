#include "master/tournament/dynamic_nash.h"

#include <numeric>
#include <stdexcept>

#include "master/tournament/nash.h"

namespace dca {

namespace {

// A team share this close to 1 is the team alone, up to the solver's tolerances.
constexpr double kAlone = 1e-6;

}  // namespace

MetaGameWeights DynamicNashWeights(const std::vector<std::vector<double>>& payoff,
                                   const std::vector<double>& team_row) {
  const size_t n = payoff.size();
  MetaGameWeights out;
  if (!team_row.empty()) {
    if (team_row.size() != n) {
      throw std::invalid_argument("the team's row has " + std::to_string(team_row.size()) +
                                  " entries for " + std::to_string(n) + " opponents");
    }
    std::vector<std::vector<double>> game(n + 1, std::vector<double>(n + 1, 0.0));
    for (size_t j = 0; j < n; ++j) {
      game[0][j + 1] = team_row[j];
      game[j + 1][0] = -team_row[j];
      for (size_t k = 0; k < n; ++k) {
        game[j + 1][k + 1] = payoff.at(j).at(k);
      }
    }
    const NashResult nash = MaxEntropyNash(game);
    out.team_share = nash.weights[0];
    if (out.team_share < 1.0 - kAlone) {
      out.opponents.assign(nash.weights.begin() + 1, nash.weights.end());
      const double sum = std::accumulate(out.opponents.begin(), out.opponents.end(), 0.0);
      for (double& w : out.opponents) {
        w /= sum;
      }
      return out;
    }
    out.team_dominates = true;
  }
  out.opponents = MaxEntropyNash(payoff).weights;
  return out;
}

}  // namespace dca
