// A model of the fitness over all design points, fitted to every game of a run's tests
// (docs/statistics.md "The fitness model"). Each element e has a quality u_e and each rank r a
// weight v_r, and the fitness of design point d is
//
//   f(d) = sum_r v_r u_{d[r]} + (the level of game index g, shared by every test's game g),
//
// the structure phase 1's insertion sort assumes: under it the best design point puts the
// element of the highest quality at the rank of the highest weight, and so on down. Game
// indices are blocks (common random numbers): only differences between tests within a game
// index inform the fit, so the seeds' luck cancels as it does in the paired decisions.
#pragma once

#include <cmath>
#include <vector>

#include "common/design_point.h"
#include "master/model/symmetric_matrix.h"

namespace dca {

// One test as the model sees it: its design point and the score of each of its game indices
// 0, 1, ... (Evaluation::scores: the goal difference weighted over the opponents).
struct ModelTest {
  DesignPoint design;
  std::vector<double> scores;
};

struct Estimate {
  double mean = 0.0;
  double std_error = 0.0;
};

class FitnessModel {
 public:
  // Fits the model to `tests` (any order; a design point may appear in several) over
  // `elements`, the design's elements in any order. Throws std::invalid_argument for a test
  // whose design is not a permutation of `elements`.
  static FitnessModel Fit(const std::vector<ModelTest>& tests,
                          const std::vector<Element>& elements);

  // Whether the games identify the model: at least two tests share a game index and the
  // residual variance is estimated. Without, every estimate is 0 with an infinite error.
  bool identified() const { return identified_; }

  // f(a) - f(b), with its standard error.
  Estimate Difference(const DesignPoint& a, const DesignPoint& b) const;
  // The effect of element e at rank r, centred so that only what the data identify is left:
  // (v_r - mean v)(u_e - mean u); f(d) is their sum over d's ranks plus a constant.
  Estimate Effect(Element e, int rank) const;
  // The design point the model predicts best (exact: the rearrangement of u by v).
  DesignPoint Best() const;

  // Test i of the fit's tests: its measured mean and what the model predicts for that mean
  // (its design's f plus the mean level of the game indices it played), with the residual's
  // standard error.
  struct TestFit {
    double measured = 0.0;
    double predicted = 0.0;
    double std_error = 0.0;  // 0 for a test without games
    bool within_two_errors() const { return std::abs(measured - predicted) <= 2.0 * std_error; }
  };
  const std::vector<TestFit>& test_fits() const { return test_fits_; }
  // Share of tests with at least two games whose measured mean lies within two standard errors
  // of the prediction; about 0.95 or more where the model's form holds.
  double ShareWithinTwoErrors() const;

  double residual_sd() const { return residual_sd_; }
  int64_t games() const { return games_; }
  const std::vector<Element>& elements() const { return elements_; }

 private:
  // The gradient of f(d) with respect to (u, v): v at each element's rank, then u at each rank.
  std::vector<double> Gradient(const DesignPoint& d) const;
  double Value(const DesignPoint& d) const;

  std::vector<Element> elements_;  // ascending
  std::vector<double> quality_;    // u, by position in elements_
  std::vector<double> weight_;     // v, by rank - 1
  SymmetricMatrix covariance_;     // of (u, v)
  std::vector<TestFit> test_fits_;
  double residual_sd_ = 0.0;
  int64_t games_ = 0;
  bool identified_ = false;
};

}  // namespace dca
