#include "master/model/fitness_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace dca {

namespace {

// The tests in blocks of game indices. Tests play prefixes of the game indices, so sorted by
// game count, most first, the tests that played game index g are the first k for every g in
// [count[k], count[k - 1]): the k-th layer. Within a layer the set of tests is fixed, which is
// what lets the blocked normal equations be summed over tests rather than over games.
struct Layers {
  std::vector<int> order;         // test positions, most games first
  std::vector<int> count;         // games of order[k]
  std::vector<double> total;      // sum of order[k]'s scores
  std::vector<double> layer_sum;  // sum of the scores of layer k's game indices, every test
  std::vector<double> level;      // mean score of each game index over the tests that played it
  double within_squares = 0.0;    // sum over game indices of the scores' squared deviations
  double within_df = 0.0;         // sum over game indices of (tests that played it - 1)
  int64_t games = 0;
};

Layers MakeLayers(const std::vector<ModelTest>& tests) {
  Layers layers;
  layers.order.resize(tests.size());
  std::iota(layers.order.begin(), layers.order.end(), 0);
  std::stable_sort(layers.order.begin(), layers.order.end(),
                   [&](int a, int b) { return tests[a].scores.size() > tests[b].scores.size(); });
  const size_t most = tests.empty() ? 0 : tests[layers.order[0]].scores.size();
  std::vector<double> column(most, 0.0), squares(most, 0.0);
  std::vector<int> players(most, 0);
  for (int t : layers.order) {
    const std::vector<double>& scores = tests[t].scores;
    layers.count.push_back(static_cast<int>(scores.size()));
    layers.total.push_back(std::accumulate(scores.begin(), scores.end(), 0.0));
    for (size_t g = 0; g < scores.size(); ++g) {
      column[g] += scores[g];
      squares[g] += scores[g] * scores[g];
      ++players[g];
    }
    layers.games += static_cast<int64_t>(scores.size());
  }
  layers.level.resize(most);
  for (size_t g = 0; g < most; ++g) {
    layers.level[g] = column[g] / players[g];
    layers.within_squares += squares[g] - column[g] * layers.level[g];
    layers.within_df += players[g] - 1;
  }
  const int n = static_cast<int>(layers.order.size());
  layers.layer_sum.assign(n, 0.0);
  for (int k = 0; k < n; ++k) {
    const int end = layers.count[k];
    const int begin = k + 1 < n ? layers.count[k + 1] : 0;
    for (int g = begin; g < end; ++g) {
      layers.layer_sum[k] += column[g];
    }
  }
  return layers;
}

// The normal equations of the scores on features x_t, with a free level per game index:
// A = sum_g sum_t (x_t - mean_g x)(x_t - mean_g x)', b = sum_g sum_t (x_t - mean_g x) y_tg.
struct NormalEquations {
  SymmetricMatrix a;
  std::vector<double> b;
};

NormalEquations Blocked(const Layers& layers, const std::vector<std::vector<double>>& features) {
  const int p = features.empty() ? 0 : static_cast<int>(features[0].size());
  NormalEquations out{SymmetricMatrix(p), std::vector<double>(p, 0.0)};
  SymmetricMatrix products(p);
  std::vector<double> sum(p, 0.0);
  const int n = static_cast<int>(layers.order.size());
  for (int k = 0; k < n; ++k) {
    const std::vector<double>& x = features[layers.order[k]];
    products.AddOuter(x, 1.0);
    for (int i = 0; i < p; ++i) {
      sum[i] += x[i];
      out.b[i] += x[i] * layers.total[k];
    }
    const int length = layers.count[k] - (k + 1 < n ? layers.count[k + 1] : 0);
    const double tests = k + 1;
    if (length > 0) {
      out.a.Add(products, length);
      out.a.AddOuter(sum, -length / tests);
    }
    for (int i = 0; i < p; ++i) {
      out.b[i] -= sum[i] / tests * layers.layer_sum[k];
    }
  }
  return out;
}

// Least squares with a ridge far below the data's scale: only the directions the blocks leave
// unidentified (a common shift) are decided by it, towards zero.
std::vector<double> SolveLeastSquares(const NormalEquations& equations) {
  double trace = 0.0;
  for (int i = 0; i < equations.a.size(); ++i) {
    trace += equations.a.at(i, i);
  }
  const double ridge = 1e-9 * trace / std::max(equations.a.size(), 1) + 1e-300;
  return equations.a.Solve(equations.b, ridge);
}

double Norm(const std::vector<double>& x) {
  return std::sqrt(std::inner_product(x.begin(), x.end(), x.begin(), 0.0));
}

}  // namespace

FitnessModel FitnessModel::Fit(const std::vector<ModelTest>& tests,
                               const std::vector<Element>& elements) {
  FitnessModel model;
  model.elements_ = elements;
  std::sort(model.elements_.begin(), model.elements_.end());
  const int n = static_cast<int>(elements.size());
  // ranks[t][i]: the rank - 1 of element i in test t; at[t][r]: the element position at rank r.
  std::vector<std::vector<int>> ranks(tests.size(), std::vector<int>(n));
  std::vector<std::vector<int>> at(tests.size(), std::vector<int>(n));
  for (size_t t = 0; t < tests.size(); ++t) {
    try {
      tests[t].design.Validate(model.elements_);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("FitnessModel: test " + std::to_string(t) + ": " + e.what());
    }
    for (int r = 0; r < n; ++r) {
      const auto position = std::lower_bound(model.elements_.begin(), model.elements_.end(),
                                             tests[t].design.order()[r]) -
                            model.elements_.begin();
      ranks[t][position] = r;
      at[t][r] = static_cast<int>(position);
    }
  }
  model.quality_.assign(n, 0.0);
  model.weight_.resize(n);
  for (int r = 0; r < n; ++r) {
    model.weight_[r] = 1.0 - (r + 1.0) / (n + 1.0);  // the shape of E[q_r]: a start, not a prior
  }
  model.covariance_ = SymmetricMatrix(2 * n);
  model.identified_ = false;
  const Layers layers = MakeLayers(tests);
  model.games_ = layers.games;
  const double free_parameters = 2.0 * n - 3.0;  // u, v less two shifts and a scale
  if (tests.empty() || n < 2 || layers.within_df <= free_parameters + 1.0) {
    return model;
  }

  // Alternating least squares: with v fixed f is linear in u, and with u fixed in v.
  std::vector<std::vector<double>> features(tests.size(), std::vector<double>(n));
  double previous = std::numeric_limits<double>::infinity();
  for (int iteration = 0; iteration < 200; ++iteration) {
    for (size_t t = 0; t < tests.size(); ++t) {
      for (int i = 0; i < n; ++i) {
        features[t][i] = model.weight_[ranks[t][i]];
      }
    }
    model.quality_ = SolveLeastSquares(Blocked(layers, features));
    for (size_t t = 0; t < tests.size(); ++t) {
      for (int r = 0; r < n; ++r) {
        features[t][r] = model.quality_[at[t][r]];
      }
    }
    const NormalEquations equations = Blocked(layers, features);
    model.weight_ = SolveLeastSquares(equations);
    // The scale is free: keep |v| = 1 so that the iterations neither grow nor shrink it.
    const double scale = Norm(model.weight_);
    if (!(scale > 0.0)) {
      return model;  // the games show no difference between ranks
    }
    for (int i = 0; i < n; ++i) {
      model.weight_[i] /= scale;
      model.quality_[i] *= scale;
    }
    const double squares =
        layers.within_squares -
        std::inner_product(model.weight_.begin(), model.weight_.end(), equations.b.begin(), 0.0) *
            scale;
    if (std::abs(previous - squares) <= 1e-12 * std::max(1.0, std::abs(squares))) {
      break;
    }
    previous = squares;
  }

  // The residual sum of squares of f itself, exact whatever the iterations left.
  std::vector<std::vector<double>> value(tests.size(), std::vector<double>(1));
  std::vector<std::vector<double>> gradient(tests.size());
  for (size_t t = 0; t < tests.size(); ++t) {
    value[t][0] = model.Value(tests[t].design);
    gradient[t] = model.Gradient(tests[t].design);
  }
  const NormalEquations of_value = Blocked(layers, value);
  const double residual_squares =
      std::max(layers.within_squares - 2.0 * of_value.b[0] + of_value.a.at(0, 0), 0.0);
  const double variance = residual_squares / (layers.within_df - free_parameters);
  model.residual_sd_ = std::sqrt(variance);
  // Gauss-Newton: the covariance of (u, v) from the blocked normal equations of f's gradient.
  model.covariance_ = Blocked(layers, gradient).a.PseudoInverse();
  for (int i = 0; i < 2 * n; ++i) {
    for (int j = 0; j < 2 * n; ++j) {
      model.covariance_.at(i, j) *= variance;
    }
  }
  model.identified_ = variance > 0.0;

  // Each test's mean against f plus the mean level of its game indices, the levels estimated
  // as each game index's mean residual.
  std::vector<double> level_sum(layers.level.size() + 1, 0.0);
  {
    std::vector<double> f_sum(layers.level.size(), 0.0);
    std::vector<int> players(layers.level.size(), 0);
    for (size_t t = 0; t < tests.size(); ++t) {
      for (size_t g = 0; g < tests[t].scores.size(); ++g) {
        f_sum[g] += value[t][0];
        ++players[g];
      }
    }
    for (size_t g = 0; g < layers.level.size(); ++g) {
      level_sum[g + 1] = level_sum[g] + layers.level[g] - f_sum[g] / players[g];
    }
  }
  for (size_t t = 0; t < tests.size(); ++t) {
    const size_t count = tests[t].scores.size();
    const auto games = static_cast<double>(count);
    TestFit fit;
    if (count > 0) {
      fit.measured = std::accumulate(tests[t].scores.begin(), tests[t].scores.end(), 0.0) / games;
      fit.predicted = value[t][0] + level_sum[count] / games;
      fit.std_error = model.residual_sd_ / std::sqrt(games);
    }
    model.test_fits_.push_back(fit);
  }
  return model;
}

double FitnessModel::Value(const DesignPoint& d) const {
  double f = 0.0;
  for (int r = 0; r < static_cast<int>(d.size()); ++r) {
    const auto position =
        std::lower_bound(elements_.begin(), elements_.end(), d.order()[r]) - elements_.begin();
    f += weight_[r] * quality_[position];
  }
  return f;
}

std::vector<double> FitnessModel::Gradient(const DesignPoint& d) const {
  const int n = static_cast<int>(elements_.size());
  std::vector<double> gradient(2 * n);
  for (int r = 0; r < n; ++r) {
    const auto position =
        std::lower_bound(elements_.begin(), elements_.end(), d.order()[r]) - elements_.begin();
    gradient[position] = weight_[r];
    gradient[n + r] = quality_[position];
  }
  return gradient;
}

Estimate FitnessModel::Difference(const DesignPoint& a, const DesignPoint& b) const {
  if (!identified_) {
    return {0.0, std::numeric_limits<double>::infinity()};
  }
  a.Validate(elements_);
  b.Validate(elements_);
  std::vector<double> gradient = Gradient(a);
  const std::vector<double> of_b = Gradient(b);
  for (size_t i = 0; i < gradient.size(); ++i) {
    gradient[i] -= of_b[i];
  }
  return {Value(a) - Value(b), std::sqrt(std::max(covariance_.Quadratic(gradient, gradient), 0.0))};
}

Estimate FitnessModel::Effect(Element e, int rank) const {
  const int n = static_cast<int>(elements_.size());
  const auto found = std::lower_bound(elements_.begin(), elements_.end(), e);
  if (found == elements_.end() || *found != e || rank < 1 || rank > n) {
    throw std::invalid_argument("FitnessModel::Effect: no element " + std::to_string(e) +
                                " at rank " + std::to_string(rank));
  }
  if (!identified_) {
    return {0.0, std::numeric_limits<double>::infinity()};
  }
  const int i = static_cast<int>(found - elements_.begin());
  const double mean_u = std::accumulate(quality_.begin(), quality_.end(), 0.0) / n;
  const double mean_v = std::accumulate(weight_.begin(), weight_.end(), 0.0) / n;
  const double du = quality_[i] - mean_u, dv = weight_[rank - 1] - mean_v;
  std::vector<double> gradient(2 * n);
  for (int k = 0; k < n; ++k) {
    gradient[k] = dv * ((k == i) - 1.0 / n);
    gradient[n + k] = du * ((k == rank - 1) - 1.0 / n);
  }
  return {dv * du, std::sqrt(std::max(covariance_.Quadratic(gradient, gradient), 0.0))};
}

DesignPoint FitnessModel::Best() const {
  const int n = static_cast<int>(elements_.size());
  std::vector<int> by_quality(n), by_weight(n);
  std::iota(by_quality.begin(), by_quality.end(), 0);
  std::iota(by_weight.begin(), by_weight.end(), 0);
  // Stable, so that equal estimates keep the elements' and the ranks' order.
  std::stable_sort(by_quality.begin(), by_quality.end(),
                   [&](int a, int b) { return quality_[a] > quality_[b]; });
  std::stable_sort(by_weight.begin(), by_weight.end(),
                   [&](int a, int b) { return weight_[a] > weight_[b]; });
  std::vector<Element> order(n);
  for (int k = 0; k < n; ++k) {
    order[by_weight[k]] = elements_[by_quality[k]];
  }
  return DesignPoint(std::move(order));
}

double FitnessModel::ShareWithinTwoErrors() const {
  int tests = 0, within = 0;
  for (const TestFit& fit : test_fits_) {
    if (fit.std_error > 0.0) {
      ++tests;
      within += fit.within_two_errors();
    }
  }
  return tests == 0 ? 0.0 : static_cast<double>(within) / tests;
}

}  // namespace dca
