// The search with sequential stopping (master/search/judge.h) on the surrogate: decisions settle
// in few games where the difference is clear, never play beyond a test's game count, keep the
// two tests of a comparison on the same game indices, and the whole search needs a fraction of
// the paper's games.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "common/sequential.h"
#include "common/surrogate.h"
#include "master/evaluation/local_evaluator.h"
#include "master/evaluation/sharding.h"
#include "master/search/dca_search.h"
#include "master/search/judge.h"
#include "master/search/ledger.h"
#include "tests/support/recording.h"

namespace dca {
namespace {

using testing::CountingRunner;
using testing::RecordingObserver;
using testing::SourcePath;

Config StagedDemoConfig(uint64_t seed) {
  Config config = LoadConfig(SourcePath("configs/demo.json"));
  config.seed = seed;
  config.sequential.enabled = true;
  config.sequential.first_stage = 20;
  config.sequential.stage = 20;
  config.sequential.test = {0.05, 0.05, 0.1};
  return config;
}

struct Bench {
  explicit Bench(const Config& config)
      : model(config.surrogate, config.opponents),
        runner(model),
        evaluator(config, runner),
        ledger(evaluator, observer, config.OpponentWeights(),
               TestLedger::Staging{config.sequential.first_stage, config.sequential.stage}),
        judge(config.sequential, config.phase1.threshold_se, ledger) {}

  int Test(const DesignPoint& design, int cap) {
    TestRecord record = ledger.Evaluate(1, design, cap, "");
    ledger.Publish(record);
    return record.index;
  }

  SurrogateModel model;
  CountingRunner runner;
  LocalEvaluator evaluator;
  RecordingObserver observer;
  TestLedger ledger;
  Judge judge;
};

TEST(SequentialJudge, AClearDifferenceSettlesInTheFirstStages) {
  const Config config = StagedDemoConfig(1);
  Bench bench(config);
  const SurrogateModel& model = bench.model;
  const DesignPoint best = model.Optimum();
  const DesignPoint worst(std::vector<Element>(best.order().rbegin(), best.order().rend()));
  ASSERT_GT(model.TrueFitness(best) - model.TrueFitness(worst), 0.5);
  const int good = bench.Test(best, 1000);
  const int bad = bench.Test(worst, 1000);

  EXPECT_TRUE(bench.judge.Beats(good, bad));
  EXPECT_FALSE(bench.judge.Beats(bad, good));
  EXPECT_EQ(bench.judge.Compare(good, bad), Judge::Step::kDrop);
  EXPECT_LE(bench.ledger.GamesOf(good), 100);
  EXPECT_EQ(bench.ledger.GamesOf(good), bench.ledger.GamesOf(bad));
  const std::optional<Judge::Difference> difference = bench.judge.Differ(bad, good);
  ASSERT_TRUE(difference.has_value());
  EXPECT_EQ(difference->better, good);
  EXPECT_EQ(difference->threshold, config.sequential.test.indifference);
  EXPECT_GT(difference->difference, 0.5);
}

TEST(SequentialJudge, ANullDifferencePlaysBothTestsInStepUpToTheirGameCount) {
  const Config config = StagedDemoConfig(2);
  Bench bench(config);
  const DesignPoint design = config.initial;
  const int a = bench.Test(design, 200);
  const int b = bench.Test(design.WithMoved(design.at_rank(10), 9), 120);
  const int64_t before = bench.runner.games;
  bench.judge.Beats(a, b);
  const int games = bench.ledger.GamesOf(a);
  EXPECT_LE(games, 120) << "never beyond the smaller game count";
  EXPECT_EQ(bench.ledger.GamesOf(b), games);
  EXPECT_EQ(bench.runner.games - before,
            static_cast<int64_t>(2 * (games - 20) * config.opponents.size()));
  // The two differ by a swap at the bottom ranks: far less than the indifference, so most
  // seeds run to the cap, and the test says which way it stopped.
  const std::string stopped = bench.ledger.Test(a).stopped;
  EXPECT_TRUE(stopped.find("(max games)") != std::string::npos ||
              stopped.find("(sprt)") != std::string::npos)
      << stopped;
  EXPECT_EQ(bench.ledger.Test(b).stopped.rfind("compared by " + std::to_string(a), 0), 0u)
      << bench.ledger.Test(b).stopped;
  // Fitness after further stages is the fitness of all games so far.
  EXPECT_EQ(bench.ledger.Test(a).fitness.games,
            static_cast<int64_t>(games * config.opponents.size()));
}

// With common random numbers game g against o has one seed for every test; without, each test
// draws its own. Staged requests continue the game indices.
TEST(CommonRandomNumbers, SeedsAreSharedByTestsUnlessTurnedOff) {
  Config config = StagedDemoConfig(7);
  const EvaluationRequest a{3, config.initial, 5, 1, 0};
  const EvaluationRequest b{4, config.initial, 5, 1, 0};
  const EvaluationRequest later{4, config.initial, 5, 1, 5};
  EXPECT_EQ(ShardTest(config, a)[2].seed, ShardTest(config, b)[2].seed);
  EXPECT_EQ(ShardTest(config, later)[0].game_index, 5);
  EXPECT_EQ(ShardTest(config, later)[0].seed, GameSeed(config.seed, 0, 5));
  config.common_random_numbers = false;
  EXPECT_NE(ShardTest(config, a)[2].seed, ShardTest(config, b)[2].seed);
  EXPECT_EQ(ShardTest(config, a)[2].seed, TestGameSeed(config.seed, 3, 0, 2));
}

// The score of a game index is the weighted goal difference over the pool; an index missing a
// game (failed, with allow_failed_games) has none and is left out of paired differences.
TEST(GamePool, ScoresEachGameIndexAndMarksTheIncompleteOnes) {
  const Config config = StagedDemoConfig(1);  // weights 1.0, 0.6, 0.3
  const EvaluationRequest request{2, config.initial, 2, 1, 10};
  const std::vector<MatchJob> jobs = ShardTest(config, request);
  ASSERT_EQ(jobs.size(), 6u);
  GamePool pool(config, request);
  for (const MatchJob& job : jobs) {
    if (job.opponent == 2 && job.game_index == 11) {
      continue;  // this game failed
    }
    pool.Add(job, {job.opponent, 0, 0.0});  // goal difference = the opponent's index
  }
  const Evaluation evaluation = pool.Finish();
  ASSERT_EQ(evaluation.scores.size(), 2u);
  EXPECT_DOUBLE_EQ(evaluation.scores[0], (0 * 1.0 + 1 * 0.6 + 2 * 0.3) / 1.9);
  EXPECT_TRUE(std::isnan(evaluation.scores[1]));
  EXPECT_EQ(PairedDifferences(evaluation.scores, {0.0, 0.0}).count(), 1);
  EXPECT_EQ(evaluation.fitness.games, 5);
}

// A sequential phase names its best by its decisions (the last "*"), not by the highest mean,
// which a test of few games can show by luck.
TEST(SequentialSearch, TheBestOfASequentialPhaseIsItsLastStar) {
  std::vector<TestRecord> tests(4);
  for (int i = 0; i < 4; ++i) {
    tests[i].index = i;
    tests[i].phase = 2;
    tests[i].stopped = "first stage";
  }
  tests[0].mark = "*";
  tests[1].mark = "*";
  tests[1].fitness.goal_diff = -1.0;
  tests[2].mark = "r";
  tests[2].fitness.goal_diff = 2.0;  // the highest mean, rejected after 30 games
  tests[3].mark = "a";
  EXPECT_EQ(BestOfLatestPhase(tests)->index, 1);
  for (TestRecord& test : tests) {
    test.stopped.clear();  // the same numbers from fixed samples: the highest fitness
  }
  EXPECT_EQ(BestOfLatestPhase(tests)->index, 2);
}

// Plays what LocalEvaluator plays and keeps, for each look-ahead, the guess at the next new test
// (a request from game 0 under the number no test has yet) beside the designs evaluated so far.
class LookAheadEvaluator : public Evaluator {
 public:
  explicit LookAheadEvaluator(Evaluator& inner) : inner_(inner) {}

  Evaluation Evaluate(const EvaluationRequest& request) override {
    if (request.first_game == 0) {
      evaluated.push_back(request.design);
    }
    return inner_.Evaluate(request);
  }
  void Anticipate(std::vector<EvaluationRequest> likely) override {
    ++anticipations;
    for (const EvaluationRequest& request : likely) {
      if (request.first_game == 0 && request.test == static_cast<int>(evaluated.size())) {
        guesses.push_back({request, evaluated});
      }
    }
  }

  struct Guess {
    EvaluationRequest request;
    std::vector<DesignPoint> evaluated_before;
  };
  std::vector<DesignPoint> evaluated;  // the design of each new test, by index
  std::vector<Guess> guesses;
  int anticipations = 0;

 private:
  Evaluator& inner_;
};

// The search's look-ahead: with stages, while a decision plays, the first stage of the likeliest
// next new test is anticipated; a phase-1 guess is never a design evaluated before, most guesses
// are right, and fixed samples (the paper) anticipate nothing at all.
TEST(SequentialSearch, GuessesItsNextNewTestWhileDecisionsPlay) {
  for (const bool sequential : {true, false}) {
    SCOPED_TRACE(sequential ? "sequential" : "fixed samples");
    Config config = StagedDemoConfig(1);
    config.sequential.enabled = sequential;
    const SurrogateModel model(config.surrogate, config.opponents);
    CountingRunner runner(model);
    LocalEvaluator local(config, runner);
    LookAheadEvaluator evaluator(local);
    RecordingObserver observer;
    RunDcaSearch(config, evaluator, observer);
    if (!sequential) {
      EXPECT_EQ(evaluator.anticipations, 0);
      continue;
    }
    ASSERT_FALSE(evaluator.guesses.empty());
    int right = 0;
    for (const LookAheadEvaluator::Guess& guess : evaluator.guesses) {
      const EvaluationRequest& request = guess.request;
      EXPECT_EQ(request.games, config.sequential.first_stage) << "test " << request.test;
      if (request.phase == 1) {
        EXPECT_EQ(std::count(guess.evaluated_before.begin(), guess.evaluated_before.end(),
                             request.design),
                  0)
            << "test " << request.test << " guessed " << request.design.ToString();
      }
      const size_t index = static_cast<size_t>(request.test);
      right += index < evaluator.evaluated.size() && evaluator.evaluated[index] == request.design;
    }
    EXPECT_GT(right * 2, static_cast<int>(evaluator.guesses.size()))
        << right << " of " << evaluator.guesses.size() << " guesses right";
  }
}

// The whole search: a fraction of the paper's games, every test within its game count, and
// the answer is the one status and the report name.
TEST(SequentialSearch, NeedsAFractionOfThePapersGames) {
  for (uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    Config paper = LoadConfig(SourcePath("configs/demo.json"));
    paper.seed = seed;
    const Config sequential = StagedDemoConfig(seed);
    int64_t games[2] = {0, 0};
    for (int mode = 0; mode < 2; ++mode) {
      const Config& config = mode == 0 ? paper : sequential;
      const SurrogateModel model(config.surrogate, config.opponents);
      CountingRunner runner(model);
      LocalEvaluator evaluator(config, runner);
      RecordingObserver observer;
      const TestRecord best = RunDcaSearch(config, evaluator, observer);
      games[mode] = runner.games;
      const std::vector<TestRecord> tests = observer.LatestTests();
      const TestRecord* named = BestOfLatestPhase(tests);
      ASSERT_NE(named, nullptr);
      EXPECT_EQ(named->index, best.index);
      if (mode == 1) {
        int64_t sum = 0;
        for (const TestRecord& test : tests) {
          EXPECT_FALSE(test.stopped.empty()) << "test " << test.index;
          const int cap = test.phase == 1 ? (test.index == 0 ? config.phase1.initial_games
                                                             : config.phase1.games)
                                          : config.phase2.games;
          EXPECT_LE(test.fitness.games, static_cast<int64_t>(cap * config.opponents.size()));
          sum += test.fitness.games;
        }
        EXPECT_EQ(sum, runner.games) << "every game played belongs to a test's fitness";
        EXPECT_EQ(best.mark, "*");
      }
    }
    EXPECT_LT(games[1] * 5, games[0]) << games[1] << " against " << games[0];
  }
}

}  // namespace
}  // namespace dca
