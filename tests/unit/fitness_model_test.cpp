// The fitness model (master/model/fitness_model.h) on the surrogate's games: on a landscape
// without couplings, whose fitness is exactly of the model's form, the fitted element x rank
// effects match the exact ones within their standard errors, its best design point is the
// optimum, and its differences are calibrated; the linear algebra under it is exact; the race
// proposes from it what games have not played, swaps included.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/random.h"
#include "common/surrogate.h"
#include "master/evaluation/local_evaluator.h"
#include "master/model/fitness_model.h"
#include "master/search/dca_search.h"
#include "master/search/model_race.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

using testing::SourcePath;

TEST(SymmetricMatrix, SolvesAndPseudoInverts) {
  SymmetricMatrix a(3);
  const double values[3][3] = {{4, 1, 2}, {1, 3, 0}, {2, 0, 5}};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      a.at(i, j) = values[i][j];
    }
  }
  const std::vector<double> x = a.Solve({1, 2, 3}, 0.0);
  for (int i = 0; i < 3; ++i) {
    double row = 0.0;
    for (int j = 0; j < 3; ++j) {
      row += values[i][j] * x[j];
    }
    EXPECT_NEAR(row, i + 1.0, 1e-12);
  }
  const SymmetricMatrix inverse = a.PseudoInverse();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double product = 0.0;
      for (int k = 0; k < 3; ++k) {
        product += values[i][k] * inverse.at(k, j);
      }
      EXPECT_NEAR(product, i == j ? 1.0 : 0.0, 1e-10);
    }
  }
  // Rank one: the pseudo-inverse of x x' is x x' / |x|^4.
  SymmetricMatrix singular(3);
  singular.AddOuter({1, 2, 2}, 1.0);
  const SymmetricMatrix pseudo = singular.PseudoInverse();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(pseudo.at(i, j), singular.at(i, j) / 81.0, 1e-12);
    }
  }
  EXPECT_THROW(singular.Solve({1, 0, 0}, 0.0), std::runtime_error);
}

struct Landscape {
  Config config;
  SurrogateModel model;
};

Landscape Demo(uint64_t seed) {
  Config config = LoadConfig(SourcePath("configs/demo.json"));  // no couplings
  config.seed = seed;
  SurrogateModel model(config.surrogate, config.opponents);
  return {std::move(config), std::move(model)};
}

// Tests as a search plays them: random design points, each on game indices 0.. of a count
// between 30 and 600, on the run's common seeds.
std::vector<ModelTest> PlayTests(const Landscape& landscape, int tests, uint64_t seed) {
  SurrogateRunner runner(landscape.model);
  LocalEvaluator evaluator(landscape.config, runner);
  Rng rng(seed);
  std::vector<ModelTest> out;
  std::vector<Element> order = landscape.config.initial.order();
  for (int t = 0; t < tests; ++t) {
    for (size_t i = order.size() - 1; i > 0; --i) {
      std::swap(order[i], order[rng.NextBelow(i + 1)]);
    }
    const int games = 30 + static_cast<int>(rng.NextBelow(571));
    Evaluation evaluation = evaluator.Evaluate({t, DesignPoint(order), games, 1, 0});
    out.push_back({DesignPoint(order), std::move(evaluation.scores)});
  }
  return out;
}

// The exact centred effects: the surrogate without couplings is f(d) = c sum_r m_r w(d[r]) +
// const, m_r = E[r-th best of the types' qualities]; c comes from its exact fitness.
double ExactEffect(const Landscape& landscape, Element e, int rank) {
  const std::map<Element, double> weights = DefaultRoleWeights();
  const int n = static_cast<int>(weights.size());
  const int types = landscape.config.surrogate.player_types;
  auto m = [&](int r) { return (types + 1.0 - r) / (types + 1.0); };
  double mean_m = 0.0, mean_w = 0.0;
  for (int r = 1; r <= n; ++r) {
    mean_m += m(r) / n;
  }
  for (const auto& [element, w] : weights) {
    mean_w += w / n;
  }
  const DesignPoint a = landscape.config.initial;
  std::vector<Element> reversed(a.order().rbegin(), a.order().rend());
  const DesignPoint b(reversed);
  double linear = 0.0;
  for (int r = 1; r <= n; ++r) {
    linear += m(r) * (weights.at(a.at_rank(r)) - weights.at(b.at_rank(r)));
  }
  const double c = (landscape.model.TrueFitness(a) - landscape.model.TrueFitness(b)) / linear;
  return c * (m(rank) - mean_m) * (weights.at(e) - mean_w);
}

TEST(FitnessModel, RecoversTheExactEffectsOfALandscapeWithoutCouplings) {
  for (uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Landscape landscape = Demo(seed);
    const std::vector<ModelTest> tests = PlayTests(landscape, 60, seed);
    const FitnessModel model = FitnessModel::Fit(tests, landscape.config.elements);
    ASSERT_TRUE(model.identified());
    int cells = 0, within = 0;
    double squares = 0.0;
    for (Element e : landscape.config.elements) {
      for (int r = 1; r <= static_cast<int>(landscape.config.elements.size()); ++r) {
        const Estimate effect = model.Effect(e, r);
        ASSERT_GT(effect.std_error, 0.0);
        const double z = (effect.mean - ExactEffect(landscape, e, r)) / effect.std_error;
        ++cells;
        within += std::abs(z) <= 2.0;
        squares += z * z;
      }
    }
    // Calibrated: about 95% within two standard errors, mean z^2 about 1. A fit of the wrong
    // form, or standard errors a factor 2 off, fails one of these.
    EXPECT_GE(within, 0.85 * cells);
    EXPECT_LT(squares / cells, 2.0);
    EXPECT_GT(squares / cells, 0.3);
    EXPECT_GE(model.ShareWithinTwoErrors(), 0.85);
    // The model's best reaches nearly all of the possible improvement over the start.
    const double start = landscape.model.TrueFitness(landscape.config.initial);
    const double optimum = landscape.model.TrueFitness(landscape.model.Optimum());
    EXPECT_GT((landscape.model.TrueFitness(model.Best()) - start) / (optimum - start), 0.97);
  }
}

TEST(FitnessModel, ItsDifferencesAreCalibratedForDesignPointsNeverPlayed) {
  const Landscape landscape = Demo(7);
  int within = 0, checks = 0;
  for (uint64_t seed = 10; seed < 16; ++seed) {
    const FitnessModel model =
        FitnessModel::Fit(PlayTests(landscape, 40, seed), landscape.config.elements);
    Rng rng(seed * 31);
    std::vector<Element> order = landscape.config.initial.order();
    for (int k = 0; k < 10; ++k) {
      for (size_t i = order.size() - 1; i > 0; --i) {
        std::swap(order[i], order[rng.NextBelow(i + 1)]);
      }
      const DesignPoint fresh(order);
      const Estimate d = model.Difference(fresh, landscape.config.initial);
      const double truth = landscape.model.TrueFitness(fresh) -
                           landscape.model.TrueFitness(landscape.config.initial);
      ++checks;
      within += std::abs(d.mean - truth) <= 2.0 * d.std_error;
    }
  }
  EXPECT_GE(within, 0.85 * checks);
}

TEST(FitnessModel, IsUnidentifiedWithoutTwoTestsOnCommonGames) {
  const Landscape landscape = Demo(1);
  std::vector<ModelTest> tests = PlayTests(landscape, 1, 1);
  const FitnessModel model = FitnessModel::Fit(tests, landscape.config.elements);
  EXPECT_FALSE(model.identified());
  EXPECT_TRUE(std::isinf(model.Difference(tests[0].design, landscape.config.initial).std_error));
  tests[0].design = DesignPoint({2, 3});
  EXPECT_THROW(FitnessModel::Fit(tests, landscape.config.elements), std::invalid_argument);
}

TEST(FitnessModel, IsTheSameWhateverTheOrderOfItsTests) {
  const Landscape landscape = Demo(4);
  std::vector<ModelTest> tests = PlayTests(landscape, 30, 4);
  const FitnessModel forward = FitnessModel::Fit(tests, landscape.config.elements);
  std::reverse(tests.begin(), tests.end());
  const FitnessModel backward = FitnessModel::Fit(tests, landscape.config.elements);
  EXPECT_EQ(forward.Best(), backward.Best());
  for (Element e : landscape.config.elements) {
    EXPECT_NEAR(forward.Effect(e, 1).mean, backward.Effect(e, 1).mean, 1e-9);
  }
}

// A landscape of no structure: every design point's goal difference is a draw of its own, so
// no quality per element and weight per rank explains it.
class NeedleRunner : public MatchRunner {
 public:
  GameOutcome Play(const MatchJob& job) override {
    uint64_t h = 0;
    for (Element e : job.design.order()) {
      h = HashSeed(Stream::kGoals, {h, static_cast<uint64_t>(e)});
    }
    const int strength = static_cast<int>(h % 7);  // 0..6 goals for, of the design alone
    Rng noise(HashSeed(Stream::kGoals, {job.seed, static_cast<uint64_t>(job.test)}));
    return {strength + static_cast<int>(noise.NextBelow(2)), 3, 0.0};
  }
};

TEST(FitnessModel, SaysItFitsBadlyWhereTheFitnessIsNotOfItsForm) {
  Config config = LoadConfig(SourcePath("configs/demo.json"));
  NeedleRunner runner;
  LocalEvaluator evaluator(config, runner);
  std::vector<ModelTest> tests;
  Rng rng(5);
  std::vector<Element> order = config.initial.order();
  for (int t = 0; t < 40; ++t) {
    for (size_t i = order.size() - 1; i > 0; --i) {
      std::swap(order[i], order[rng.NextBelow(i + 1)]);
    }
    tests.push_back(
        {DesignPoint(order), evaluator.Evaluate({t, DesignPoint(order), 200, 1, 0}).scores});
  }
  const FitnessModel model = FitnessModel::Fit(tests, config.elements);
  ASSERT_TRUE(model.identified());
  EXPECT_LT(model.ShareWithinTwoErrors(), 0.5);

  // The model-guided search on it says so and races nothing: the answer rests on games alone.
  config.sequential.enabled = true;
  config.budget.games = 60000;
  config.model.enabled = true;
  testing::RecordingObserver observer;
  RunDcaSearch(config, evaluator, observer);
  for (const TestRecord& test : observer.LatestTests()) {
    EXPECT_EQ(test.note.find("model proposal"), std::string::npos) << test.note;
  }
  EXPECT_FALSE(observer.LatestTests().empty());
}

// Whether a and b differ at exactly two ranks: one is a swap of two elements of the other.
bool IsSwapOf(const DesignPoint& a, const DesignPoint& b) {
  int differ = 0;
  for (int r = 1; r <= static_cast<int>(a.size()); ++r) {
    differ += a.at_rank(r) != b.at_rank(r);
  }
  return differ == 2;
}

// The race proposes swaps as well as insertions: an answer whose best move is two insertions
// away (the model's best with its first and last ranks exchanged) still gets proposals when
// every design point one insertion from it or from the model's best has been played.
TEST(ModelRace, ProposesSwapsThatNoSingleInsertionReaches) {
  const Landscape landscape = Demo(1);
  const FitnessModel model =
      FitnessModel::Fit(PlayTests(landscape, 60, 1), landscape.config.elements);
  ASSERT_TRUE(model.identified());
  const DesignPoint best = model.Best();
  const DesignPoint answer =
      best.WithSwapped(best.at_rank(1), best.at_rank(static_cast<int>(best.size())));
  std::set<DesignPoint> played = {best};
  for (const DesignPoint& from : {best, answer}) {
    for (Element e : from.order()) {
      for (int r = 1; r <= static_cast<int>(from.size()); ++r) {
        played.insert(from.WithMoved(e, r));
      }
    }
  }
  const std::vector<ModelProposal> proposals =
      ProposeFromModel(model, answer, [&](const DesignPoint& d) { return played.contains(d); });
  ASSERT_FALSE(proposals.empty());
  EXPECT_LE(proposals.size(), 3u);
  for (const ModelProposal& proposal : proposals) {
    EXPECT_FALSE(played.contains(proposal.design)) << proposal.design.ToString();
    EXPECT_GT(proposal.over_answer.mean, 0.0) << proposal.design.ToString();
    EXPECT_TRUE(IsSwapOf(proposal.design, answer) || IsSwapOf(proposal.design, best))
        << proposal.design.ToString();
  }
  // With nothing played, the model's best comes first.
  const std::vector<ModelProposal> fresh =
      ProposeFromModel(model, answer, [](const DesignPoint&) { return false; });
  ASSERT_FALSE(fresh.empty());
  EXPECT_EQ(fresh.front().design, best);
}

}  // namespace
}  // namespace dca
