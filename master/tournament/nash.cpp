#include "master/tournament/nash.h"

#include <glpk.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace dca {
namespace {

using Matrix = std::vector<std::vector<double>>;

// The equilibria of the row player over strategies 0..n-1 as one GLPK problem whose objective
// and fixed columns change between solves. Columns are p_0..p_{n-1} (and v in the first LP).
class EquilibriumLp {
 public:
  // With `value` unset: max v s.t. sum_i p_i A_ij - v >= 0 for every column j, sum p = 1,
  // p >= 0. With `value` set: the set {p : sum_i p_i A_ij >= value for every j, sum p = 1,
  // p >= 0}, over which Maximise optimises a linear objective.
  EquilibriumLp(const Matrix& a, std::optional<double> value)
      : lp_(glp_create_prob(), glp_delete_prob), n_(static_cast<int>(a.size())) {
    glp_prob* lp = lp_.get();
    const bool with_v = !value.has_value();
    glp_set_obj_dir(lp, GLP_MAX);
    glp_add_cols(lp, n_ + (with_v ? 1 : 0));
    for (int i = 1; i <= n_; ++i) {
      glp_set_col_bnds(lp, i, GLP_LO, 0.0, 0.0);
    }
    if (with_v) {
      glp_set_col_bnds(lp, n_ + 1, GLP_FR, 0.0, 0.0);
      glp_set_obj_coef(lp, n_ + 1, 1.0);
    }
    glp_add_rows(lp, n_ + 1);
    std::vector<int> ia = {0}, ja = {0};
    std::vector<double> ar = {0.0};
    for (int j = 0; j < n_; ++j) {
      glp_set_row_bnds(lp, j + 1, GLP_LO, with_v ? 0.0 : *value, 0.0);
      for (int i = 0; i < n_; ++i) {
        if (a[i][j] != 0.0) {
          ia.push_back(j + 1);
          ja.push_back(i + 1);
          ar.push_back(a[i][j]);
        }
      }
      if (with_v) {
        ia.push_back(j + 1);
        ja.push_back(n_ + 1);
        ar.push_back(-1.0);
      }
    }
    glp_set_row_bnds(lp, n_ + 1, GLP_FX, 1.0, 1.0);
    for (int i = 0; i < n_; ++i) {
      ia.push_back(n_ + 1);
      ja.push_back(i + 1);
      ar.push_back(1.0);
    }
    glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  }

  // Strategy i held at 0 (outside the support).
  void Exclude(int i) { glp_set_col_bnds(lp_.get(), i + 1, GLP_FX, 0.0, 0.0); }

  // Solves with objective c . p (and v, if the LP has it). Returns p, clamped to >= 0 and
  // renormalised against the solver's rounding.
  std::vector<double> Maximise(const std::vector<double>& c) {
    glp_prob* lp = lp_.get();
    for (int i = 0; i < n_ && !c.empty(); ++i) {
      glp_set_obj_coef(lp, i + 1, c[i]);
    }
    glp_smcp parameters;
    glp_init_smcp(&parameters);
    parameters.msg_lev = GLP_MSG_OFF;
    const int code = glp_simplex(lp, &parameters);
    ++solved_;
    if (code != 0 || glp_get_status(lp) != GLP_OPT) {
      throw std::runtime_error("GLPK could not solve the equilibrium LP (glp_simplex code " +
                               std::to_string(code) + ", status " +
                               std::to_string(glp_get_status(lp)) + ")");
    }
    std::vector<double> p(n_);
    double sum = 0.0;
    for (int i = 0; i < n_; ++i) {
      p[i] = std::max(0.0, glp_get_col_prim(lp, i + 1));
      sum += p[i];
    }
    for (double& x : p) {
      x /= sum;
    }
    return p;
  }

  double Objective() const { return glp_get_obj_val(lp_.get()); }
  int solved() const { return solved_; }

 private:
  std::unique_ptr<glp_prob, void (*)(glp_prob*)> lp_;
  int n_;
  int solved_ = 0;
};

double Entropy(const std::vector<double>& p) {
  double h = 0.0;
  for (double x : p) {
    if (x > 0.0) {
      h -= x * std::log(x);
    }
  }
  return h;
}

double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    s += a[i] * b[i];
  }
  return s;
}

// The step in [0, limit] along d that maximises the entropy of p + step d: the entropy is
// concave along a line, so bisect on the sign of its derivative -sum d_i (log x_i + 1).
double LineSearch(const std::vector<double>& p, const std::vector<double>& d, double limit) {
  auto slope = [&](double step) {
    double s = 0.0;
    for (size_t i = 0; i < p.size(); ++i) {
      if (d[i] != 0.0) {
        const double x = p[i] + step * d[i];
        s -= d[i] * (x > 0.0 ? std::log(x) + 1.0 : -std::numeric_limits<double>::infinity());
      }
    }
    return s;
  };
  if (slope(limit) >= 0.0) {
    return limit;
  }
  double lo = 0.0, hi = limit;
  for (int k = 0; k < 200 && hi - lo > 1e-17; ++k) {
    const double mid = (lo + hi) / 2.0;
    (slope(mid) > 0.0 ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

Matrix Antisymmetrise(const Matrix& m) {
  Matrix a(m.size(), std::vector<double>(m.size()));
  for (size_t i = 0; i < m.size(); ++i) {
    for (size_t j = 0; j < m.size(); ++j) {
      a[i][j] = (m[i][j] - m[j][i]) / 2.0;
    }
  }
  return a;
}

NashResult MaxEntropyNash(const Matrix& payoff, const NashOptions& options) {
  const size_t n = payoff.size();
  if (n == 0) {
    throw std::invalid_argument("the payoff matrix is empty");
  }
  double scale = 1.0;
  for (const auto& row : payoff) {
    if (row.size() != n) {
      throw std::invalid_argument("the payoff matrix is not square");
    }
    for (double x : row) {
      if (!std::isfinite(x)) {
        throw std::invalid_argument("the payoff matrix has a value that is not finite");
      }
      scale = std::max(scale, std::abs(x));
    }
  }
  const Matrix a = Antisymmetrise(payoff);
  NashResult result;

  // 1. The game's value: max v s.t. p^T A >= v (0 for an antisymmetric A, up to rounding).
  EquilibriumLp value_lp(a, std::nullopt);
  value_lp.Maximise({});
  result.value = value_lp.Objective();
  result.linear_programs += value_lp.solved();

  // 2. The support: strategies with positive weight in some equilibrium, from max p_k over the
  // equilibrium set.
  const double lowest = result.value - options.equilibrium_tolerance * scale;
  std::vector<bool> in_support(n, false);
  {
    EquilibriumLp set(a, lowest);
    for (size_t k = 0; k < n; ++k) {
      std::vector<double> c(n, 0.0);
      c[k] = 1.0;
      in_support[k] = set.Maximise(c)[k] > options.support_tolerance;
    }
    result.linear_programs += set.solved();
  }

  // 3. The max-entropy point of the equilibria on the support, by away-step Frank-Wolfe
  // (Lacoste-Julien and Jaggi 2015; linear convergence for the strongly concave entropy). It
  // starts from the mean of the support's maximisers, which are vertices of the set and give
  // every support strategy a positive weight.
  EquilibriumLp face(a, lowest);
  for (size_t i = 0; i < n; ++i) {
    if (!in_support[i]) {
      face.Exclude(static_cast<int>(i));
    }
  }
  std::vector<std::vector<double>> atoms;  // active vertices
  std::vector<double> alpha;               // their weights
  for (size_t k = 0; k < n; ++k) {
    if (in_support[k]) {
      std::vector<double> c(n, 0.0);
      c[k] = 1.0;
      atoms.push_back(face.Maximise(c));
    }
  }
  result.unique = true;
  for (const auto& atom : atoms) {
    for (size_t i = 0; i < n; ++i) {
      result.unique = result.unique && std::abs(atom[i] - atoms[0][i]) < options.support_tolerance;
    }
  }
  alpha.assign(atoms.size(), 1.0 / static_cast<double>(atoms.size()));
  std::vector<double> p(n, 0.0);
  for (size_t t = 0; t < atoms.size(); ++t) {
    for (size_t i = 0; i < n; ++i) {
      p[i] += alpha[t] * atoms[t][i];
    }
  }

  while (!result.unique && result.iterations < options.max_iterations) {
    std::vector<double> gradient(n, 0.0);
    for (size_t i = 0; i < n; ++i) {
      gradient[i] = in_support[i] && p[i] > 0.0 ? -(std::log(p[i]) + 1.0) : 0.0;
    }
    const std::vector<double> s = face.Maximise(gradient);
    const double g_p = Dot(gradient, p);
    result.gap = Dot(gradient, s) - g_p;
    if (result.gap <= options.entropy_tolerance) {
      break;
    }
    ++result.iterations;
    size_t away = 0;
    for (size_t t = 1; t < atoms.size(); ++t) {
      if (Dot(gradient, atoms[t]) < Dot(gradient, atoms[away])) {
        away = t;
      }
    }
    const double away_gain = g_p - Dot(gradient, atoms[away]);
    std::vector<double> d(n);
    if (result.gap >= away_gain || alpha[away] >= 1.0) {
      for (size_t i = 0; i < n; ++i) {
        d[i] = s[i] - p[i];
      }
      const double step = LineSearch(p, d, 1.0);
      for (double& w : alpha) {
        w *= 1.0 - step;
      }
      const auto same = std::find_if(atoms.begin(), atoms.end(), [&](const auto& atom) {
        for (size_t i = 0; i < n; ++i) {
          if (std::abs(atom[i] - s[i]) > 1e-12) {
            return false;
          }
        }
        return true;
      });
      if (same == atoms.end()) {
        atoms.push_back(s);
        alpha.push_back(step);
      } else {
        alpha[static_cast<size_t>(same - atoms.begin())] += step;
      }
    } else {
      for (size_t i = 0; i < n; ++i) {
        d[i] = p[i] - atoms[away][i];
      }
      const double step = LineSearch(p, d, alpha[away] / (1.0 - alpha[away]));
      for (double& w : alpha) {
        w *= 1.0 + step;
      }
      alpha[away] -= step;
    }
    // p is the atoms' mixture; recomputing it keeps rounding from drifting out of the set.
    std::fill(p.begin(), p.end(), 0.0);
    for (size_t t = 0; t < atoms.size();) {
      if (alpha[t] <= 1e-15) {
        atoms.erase(atoms.begin() + static_cast<std::ptrdiff_t>(t));
        alpha.erase(alpha.begin() + static_cast<std::ptrdiff_t>(t));
        continue;
      }
      for (size_t i = 0; i < n; ++i) {
        p[i] += alpha[t] * atoms[t][i];
      }
      ++t;
    }
    double sum = 0.0;
    for (double x : p) {
      sum += x;
    }
    for (double& x : p) {
      x /= sum;
    }
  }
  result.linear_programs += face.solved();
  result.weights = p;
  result.entropy = Entropy(p);
  result.rating.assign(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      result.rating[i] += a[i][j] * p[j];
    }
  }
  return result;
}

}  // namespace dca
