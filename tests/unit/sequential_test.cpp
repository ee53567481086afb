#include "common/sequential.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "common/match.h"
#include "common/random.h"
#include "common/surrogate.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

// A normal draw by Box-Muller from our own generator, so the simulation is the same everywhere.
double Normal(Rng& rng, double mean, double sd) {
  const double u = 1.0 - rng.NextDouble();  // (0, 1]
  const double v = rng.NextDouble();
  return mean + sd * std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
}

struct Outcome {
  Verdict verdict = Verdict::kUndecided;
  int64_t games = 0;
};

// One staged test as the search runs it: looks after `first` games, then every `stage` games,
// and never plays more than `max` (then it is left undecided).
Outcome RunStaged(const SequentialTestConfig& config, uint64_t seed, double mean, double sd,
                  int first, int stage, int max) {
  Rng rng(seed);
  RunningStats sample;
  for (int look = first; look <= max; look += stage) {
    while (sample.count() < look) {
      sample.Add(Normal(rng, mean, sd));
    }
    if (const Verdict v = SprtVerdict(config, sample, 0.0); v != Verdict::kUndecided) {
      return {v, sample.count()};
    }
  }
  return {Verdict::kUndecided, sample.count()};
}

struct Rates {
  double above = 0, below = 0, undecided = 0, mean_games = 0;
};

Rates Simulate(const SequentialTestConfig& config, double mean, int replications) {
  Rates rates;
  for (int i = 0; i < replications; ++i) {
    // Per-game goal differences have a standard deviation near 2 (the paper's tables).
    const Outcome o = RunStaged(config, Mix64(1000 + i), mean, 2.0, 50, 50, 20000);
    rates.above += o.verdict == Verdict::kAbove;
    rates.below += o.verdict == Verdict::kBelow;
    rates.undecided += o.verdict == Verdict::kUndecided;
    rates.mean_games += static_cast<double>(o.games);
  }
  for (double* r : {&rates.above, &rates.below, &rates.undecided, &rates.mean_games}) {
    *r /= replications;
  }
  return rates;
}

// Wald's bounds: the error rates are at most alpha / (1 - beta) and beta / (1 - alpha); looking
// only after whole stages overshoots the boundaries and errs less, never more.
TEST(Sprt, ErrorRatesStayWithinTheirNominalValues) {
  const SequentialTestConfig config{0.05, 0.10, 0.1};
  constexpr int kReplications = 3000;
  const double se_alpha = std::sqrt(0.05 * 0.95 / kReplications);
  const double se_beta = std::sqrt(0.10 * 0.90 / kReplications);

  const Rates at_lower = Simulate(config, -config.indifference, kReplications);
  std::printf("mean -delta: above %.4f (nominal 0.05), %.0f games on average\n", at_lower.above,
              at_lower.mean_games);
  EXPECT_LE(at_lower.above, 0.05 / 0.90 + 3 * se_alpha);
  EXPECT_GT(at_lower.above, 0.05 / 4);  // the test does err: the bound is not vacuous
  EXPECT_EQ(at_lower.undecided, 0.0);

  const Rates at_upper = Simulate(config, config.indifference, kReplications);
  std::printf("mean +delta: below %.4f (nominal 0.10), %.0f games on average\n", at_upper.below,
              at_upper.mean_games);
  EXPECT_LE(at_upper.below, 0.10 / 0.95 + 3 * se_beta);
  EXPECT_GT(at_upper.below, 0.10 / 4);
  EXPECT_EQ(at_upper.undecided, 0.0);

  // Far from the threshold it decides right, and fast.
  const Rates far = Simulate(config, 5 * config.indifference, 500);
  EXPECT_EQ(far.below, 0.0);
  EXPECT_LT(far.mean_games, at_upper.mean_games / 3);
}

TEST(Sprt, NeedsAFewGamesBeforeItStops) {
  RunningStats sample;
  for (double x : {5.0, 5.1, 4.9}) {
    sample.Add(x);
  }
  EXPECT_EQ(SprtVerdict({}, sample, 0.0), Verdict::kUndecided);
  EXPECT_EQ(SprtVerdict({}, sample, 0.0, 3), Verdict::kAbove);
  EXPECT_EQ(SprtVerdict({}, sample, 10.0, 3), Verdict::kBelow);
}

TEST(Sprt, ASampleWithoutSpreadIsDecidedBySign) {
  RunningStats same;
  for (int i = 0; i < 20; ++i) {
    same.Add(0.5);
  }
  EXPECT_EQ(SprtLogLikelihoodRatio(same, 0.0, 0.1), std::numeric_limits<double>::infinity());
  EXPECT_EQ(SprtVerdict({}, same, 1.0), Verdict::kBelow);
  EXPECT_EQ(SprtLogLikelihoodRatio(same, 0.5, 0.1), 0.0);
  EXPECT_EQ(SprtVerdict({}, same, 0.5), Verdict::kUndecided);
}

TEST(Sprt, RefusesBadParameters) {
  RunningStats sample;
  EXPECT_THROW(SprtLogLikelihoodRatio(sample, 0.0, 0.0), std::invalid_argument);
  EXPECT_THROW(SprtVerdict({0.0, 0.05, 0.1}, sample, 0.0), std::invalid_argument);
  EXPECT_THROW(SprtVerdict({0.05, 0.5, 0.1}, sample, 0.0), std::invalid_argument);
}

TEST(PairedDifferences, UseOnlyTheGamesBothHave) {
  const RunningStats d = PairedDifferences({1, 2, 3, 10}, {0, 0, 1});
  EXPECT_EQ(d.count(), 3);
  EXPECT_DOUBLE_EQ(d.mean(), (1 + 2 + 2) / 3.0);
}

// With common random numbers two candidates meet the same player types in game g, so the
// paired difference has far less variance than the difference of two independent samples.
TEST(PairedDifferences, CommonRandomNumbersReduceTheVarianceOnTheSurrogate) {
  const Config config = LoadConfig(testing::SourcePath("configs/demo.json"));
  const SurrogateModel model(config.surrogate, config.opponents);
  const DesignPoint a = config.initial;
  const DesignPoint b({2, 11, 3, 10, 9, 6, 4, 5, 7, 8});
  constexpr int kGames = 4000;
  std::vector<double> shared_a, shared_b, independent_b;
  for (int g = 0; g < kGames; ++g) {
    MatchJob job;
    job.opponent = 0;
    job.game_index = g;
    job.seed = GameSeed(config.seed, 0, g);
    job.test = 1;
    job.design = a;
    const GameOutcome oa = model.Play(job);
    shared_a.push_back(oa.goals_for - oa.goals_against);
    job.test = 2;
    job.design = b;
    const GameOutcome ob = model.Play(job);
    shared_b.push_back(ob.goals_for - ob.goals_against);
    job.seed = GameSeed(config.seed + 1, 0, g);  // other types: no common random numbers
    const GameOutcome oi = model.Play(job);
    independent_b.push_back(oi.goals_for - oi.goals_against);
  }
  const double paired = PairedDifferences(shared_a, shared_b).variance();
  const double unpaired = PairedDifferences(shared_a, independent_b).variance();
  std::printf("variance of the difference: paired %.3f, independent %.3f\n", paired, unpaired);
  EXPECT_LT(paired, 0.8 * unpaired);
  // Both estimate the same difference of true fitness.
  const double truth = model.TrueGoalDiff(a, 0) - model.TrueGoalDiff(b, 0);
  EXPECT_NEAR(PairedDifferences(shared_a, shared_b).mean(), truth, 4 * std::sqrt(paired / kGames));
}

}  // namespace
}  // namespace dca
