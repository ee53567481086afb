#include "master/broker/outliers.h"

#include <array>
#include <cmath>
#include <unordered_map>

namespace dca {

namespace {

using Key = std::array<int64_t, 3>;
struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int64_t v : k) {
      h = (h ^ static_cast<uint64_t>(v)) * 1099511628211ull;
    }
    return static_cast<size_t>(h);
  }
};
struct Sum {
  int64_t n = 0;
  double total = 0.0;
};
using Sums = std::unordered_map<Key, Sum, KeyHash>;

// The part of `all` that is not `own`'s, which counted in `all` only if `own_counted`.
std::optional<double> MeanOfOthers(const Sum& all, const Sum& own, bool own_counted) {
  const int64_t n = all.n - (own_counted ? own.n : 0);
  if (n <= 0) {
    return std::nullopt;
  }
  return (all.total - (own_counted ? own.total : 0.0)) / static_cast<double>(n);
}

// Every worker's residuals against the other workers' games, leaving the workers in `excluded`
// out of every reference (their own residuals are still computed).
std::vector<WorkerOutlier> Residuals(const WorkerGames& data, const std::vector<bool>& excluded) {
  const auto counted = [&](const WorkerGames::Game& g) { return !excluded[g.worker]; };
  // The references: each cell's (test, opponent) mean, and each seed's (opponent, game) mean of
  // the games less their cell's mean; each also per worker, to leave the worker's own out.
  Sums cells, own_cells;
  for (const WorkerGames::Game& g : data.games) {
    Sum& own = own_cells[{g.test, g.opponent, g.worker}];
    ++own.n;
    own.total += g.goal_diff;
    if (counted(g)) {
      Sum& cell = cells[{g.test, g.opponent, 0}];
      ++cell.n;
      cell.total += g.goal_diff;
    }
  }
  const auto cell_mean = [&](const WorkerGames::Game& g) {
    const Sum& cell = cells[{g.test, g.opponent, 0}];
    return cell.total / static_cast<double>(cell.n);
  };
  Sums seeds, own_seeds;
  for (const WorkerGames::Game& g : data.games) {
    if (counted(g)) {
      const double centred = g.goal_diff - cell_mean(g);
      Sum& seed = seeds[{g.opponent, g.game, 0}];
      ++seed.n;
      seed.total += centred;
      Sum& own = own_seeds[{g.opponent, g.game, g.worker}];
      ++own.n;
      own.total += centred;
    }
  }

  struct Book {
    Sum residuals;
    Sums by_seed;
  };
  std::vector<Book> books(data.workers.size());
  for (const WorkerGames::Game& g : data.games) {
    const std::optional<double> cell = MeanOfOthers(
        cells[{g.test, g.opponent, 0}], own_cells[{g.test, g.opponent, g.worker}], counted(g));
    const auto seed_of_others = seeds.find({g.opponent, g.game, 0});
    if (!cell || seed_of_others == seeds.end()) {
      continue;  // no other worker played this test or this seed: nothing to pair with
    }
    const Sum no_games;
    const auto own_seed = own_seeds.find({g.opponent, g.game, g.worker});
    const std::optional<double> seed =
        MeanOfOthers(seed_of_others->second,
                     own_seed != own_seeds.end() ? own_seed->second : no_games, counted(g));
    if (!seed) {
      continue;
    }
    const double residual = g.goal_diff - *cell - *seed;
    Book& book = books[g.worker];
    ++book.residuals.n;
    book.residuals.total += residual;
    Sum& cluster = book.by_seed[{g.opponent, g.game, 0}];
    ++cluster.n;
    cluster.total += residual;
  }

  std::vector<WorkerOutlier> outliers;
  for (size_t w = 0; w < data.workers.size(); ++w) {
    const Book& book = books[w];
    WorkerOutlier o;
    o.worker = data.workers[w];
    o.games = book.residuals.n;
    o.seeds = static_cast<int64_t>(book.by_seed.size());
    if (o.games > 0) {
      const double n = static_cast<double>(o.games);
      o.mean_residual = book.residuals.total / n;
      if (o.seeds >= 2) {
        // The cluster-robust variance of the mean: seeds are independent, games of one seed
        // are not.
        double spread = 0.0;
        for (const auto& [seed, cluster] : book.by_seed) {
          const double deviation = cluster.total - static_cast<double>(cluster.n) * o.mean_residual;
          spread += deviation * deviation;
        }
        const double clusters = static_cast<double>(o.seeds);
        const double variance = clusters / (clusters - 1.0) * spread / (n * n);
        if (variance > 0.0) {
          o.z = o.mean_residual / std::sqrt(variance);
        }
      }
    }
    outliers.push_back(o);
  }
  return outliers;
}

}  // namespace

std::vector<WorkerOutlier> FindOutliers(const WorkerGames& games) {
  // A worker far out of line drags the others' references its way, so that with few workers
  // the healthy ones look out of line too. So the worst flagged worker leaves the references
  // and everyone is compared again, until no other worker is flagged (an iterated Grubbs test).
  std::vector<bool> excluded(games.workers.size(), false);
  size_t excluded_count = 0;
  while (true) {
    std::vector<WorkerOutlier> outliers = Residuals(games, excluded);
    int worst = -1;
    for (size_t w = 0; w < outliers.size(); ++w) {
      const WorkerOutlier& o = outliers[w];
      if (o.flagged() && !excluded[w] &&
          (worst < 0 || std::abs(*o.z) > std::abs(*outliers[static_cast<size_t>(worst)].z))) {
        worst = static_cast<int>(w);
      }
    }
    if (worst < 0 || excluded_count + 2 >= outliers.size()) {
      return outliers;  // nothing more to take out, or too few left to compare with
    }
    excluded[static_cast<size_t>(worst)] = true;
    ++excluded_count;
  }
}

nlohmann::json OutliersJson(const std::vector<WorkerOutlier>& outliers) {
  nlohmann::json json = nlohmann::json::array();
  for (const WorkerOutlier& o : outliers) {
    json.push_back({{"worker", o.worker},
                    {"games", o.games},
                    {"seeds", o.seeds},
                    {"mean_residual", o.mean_residual},
                    {"z", o.z ? nlohmann::json(*o.z) : nlohmann::json()}});
  }
  return json;
}

std::vector<WorkerOutlier> OutliersFromJson(const nlohmann::json& json) {
  std::vector<WorkerOutlier> outliers;
  for (const nlohmann::json& entry : json) {
    WorkerOutlier o;
    o.worker = entry.at("worker").get<std::string>();
    o.games = entry.at("games").get<int64_t>();
    o.seeds = entry.value("seeds", int64_t{0});
    o.mean_residual = entry.at("mean_residual").get<double>();
    if (entry.contains("z") && entry.at("z").is_number()) {
      o.z = entry.at("z").get<double>();
    }
    outliers.push_back(o);
  }
  return outliers;
}

}  // namespace dca
