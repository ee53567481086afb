// dca-bench-landscape-game, the search benchmark's game program for the families the surrogate
// cannot express, through the real protocol (ProgramRunner, the process kind's runner): for
// each family, the truth it answers is the mean of its own games, its optimum is the best of
// every design point, and its games keep common random numbers; the intransitive family's
// tournament is the cycle it describes.
#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/match.h"
#include "common/process/program_runner.h"

namespace dca {
namespace {

using nlohmann::json;

constexpr int kElements = 6;  // 720 design points: every one can be asked its truth
constexpr uint64_t kRunSeed = 99;

class LandscapeProgram : public ::testing::TestWithParam<std::string> {
 protected:
  // The program of landscape `index`, described, with a config of its elements and opponents.
  void Start(int index) {
    const json command = {DCA_LANDSCAPE_GAME_BINARY,
                          "--family",
                          GetParam(),
                          "--seed",
                          "5",
                          "--index",
                          std::to_string(index),
                          "--elements",
                          std::to_string(kElements)};
    const json base = {{"run", {{"name", "landscape"}, {"seed", kRunSeed}}},
                       {"evaluation", {{"kind", "process"}}},
                       {"process", {{"command", command}, {"timeout_s", 60}}}};
    // Described by a first program; the config it gives plays on a second one.
    json describing = base;
    describing["design"] = {{"elements", {2, 3}}, {"initial", {2, 3}}};
    describing["opponents"] = json::array({{{"name", "any"}}});
    description_ = MakeRunner(ParseConfig(describing, "."))->Ask({{"id", "d"}, {"describe", true}});
    json document = base;
    document["design"] = {{"elements", description_.at("elements")},
                          {"initial", description_.at("initial")}};
    document["opponents"] = description_.at("opponents");
    config_ = ParseConfig(document, ".");
    runner_ = MakeRunner(config_);
  }

  static std::unique_ptr<ProgramRunner> MakeRunner(const Config& config) {
    return std::make_unique<ProgramRunner>(
        std::make_shared<const ProgramGames>(MakeProgramGames(config, BatchGames::kSearch)), 0);
  }

  double Truth(const DesignPoint& design) {
    return runner_->Ask({{"id", "t"}, {"truth", true}, {"design", design.order()}})
        .at("goal_difference")
        .get<double>();
  }

  MatchJob Job(const DesignPoint& design, int test, int opponent, int game) const {
    MatchJob job;
    job.test = test;
    job.opponent = opponent;
    job.game_index = game;
    job.seed = GameSeed(kRunSeed, opponent, game);
    job.design = design;
    return job;
  }

  DesignPoint Optimum() const {
    return DesignPoint(description_.at("optimum").get<std::vector<Element>>());
  }

  json description_;
  Config config_;
  std::unique_ptr<ProgramRunner> runner_;
};

TEST_P(LandscapeProgram, TruthIsTheMeanOfItsOwnGames) {
  constexpr int kGames = 6000;
  for (int index : {0, 1}) {
    Start(index);
    DesignPoint reversed = config_.initial;
    std::vector<Element> order = reversed.order();
    std::reverse(order.begin(), order.end());
    for (const DesignPoint& design : {config_.initial, Optimum(), DesignPoint(order)}) {
      // The weighted mean of the opponents' mean goal differences, and its standard error.
      double total_weight = 0.0, mean = 0.0, variance = 0.0;
      for (const OpponentConfig& o : config_.opponents) {
        total_weight += o.weight;
      }
      for (size_t o = 0; o < config_.opponents.size(); ++o) {
        double sum = 0.0, squares = 0.0;
        for (int g = 0; g < kGames; ++g) {
          const GameOutcome outcome = runner_->Play(Job(design, 1, static_cast<int>(o), g));
          const double d = outcome.goals_for - outcome.goals_against;
          sum += d;
          squares += d * d;
        }
        const double m = sum / kGames;
        const double share = config_.opponents[o].weight / total_weight;
        mean += share * m;
        variance += share * share * (squares / kGames - m * m) / kGames;
      }
      const double truth = Truth(design);
      EXPECT_NEAR(mean, truth, 4.0 * std::sqrt(variance))
          << GetParam() << " landscape " << index << ", " << design.ToString() << ": the mean of "
          << kGames << " games per opponent against the program's truth";
    }
  }
}

TEST_P(LandscapeProgram, ItsOptimumIsTheBestOfEveryDesignPoint) {
  Start(2);
  const double best = Truth(Optimum());
  std::vector<Element> order = config_.elements;
  std::sort(order.begin(), order.end());
  int designs = 0;
  do {
    ++designs;
    ASSERT_LE(Truth(DesignPoint(order)), best) << DesignPoint(order).ToString();
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(designs, 720);
  EXPECT_LT(Truth(config_.initial), best) << "the start leaves something to find";
}

TEST_P(LandscapeProgram, TheSameSeedGivesTheSameGameToEveryCandidate) {
  Start(3);
  const DesignPoint a = config_.initial;
  const DesignPoint b = Optimum();
  // A game is a function of its request alone: the same on a program started afresh.
  std::vector<GameOutcome> first;
  for (int g = 0; g < 50; ++g) {
    first.push_back(runner_->Play(Job(a, 7, 0, g)));
  }
  Start(3);
  for (int g = 0; g < 50; ++g) {
    const GameOutcome again = runner_->Play(Job(a, 7, 0, g));
    EXPECT_EQ(again.goals_for, first[g].goals_for) << "game " << g;
    EXPECT_EQ(again.goals_against, first[g].goals_against) << "game " << g;
  }
  // Two candidates' games of one index share the seed's draws (the day's form), so their goals
  // are correlated, as a search's paired comparisons need; games of other seeds are not.
  constexpr int kGames = 5000;
  auto correlation = [&](int shift) {
    std::vector<double> x, y;
    for (int g = 0; g < kGames; ++g) {
      const GameOutcome ga = runner_->Play(Job(a, 1, 0, g));
      const GameOutcome gb = runner_->Play(Job(b, 2, 0, g + shift));
      x.push_back(ga.goals_for + ga.goals_against);
      y.push_back(gb.goals_for + gb.goals_against);
    }
    const double mx = std::accumulate(x.begin(), x.end(), 0.0) / kGames;
    const double my = std::accumulate(y.begin(), y.end(), 0.0) / kGames;
    double sxy = 0.0, sxx = 0.0, syy = 0.0;
    for (int g = 0; g < kGames; ++g) {
      sxy += (x[g] - mx) * (y[g] - my);
      sxx += (x[g] - mx) * (x[g] - mx);
      syy += (y[g] - my) * (y[g] - my);
    }
    return sxy / std::sqrt(sxx * syy);
  };
  const double standard_error = 1.0 / std::sqrt(kGames);
  EXPECT_GT(correlation(0), 5.0 * standard_error) << "games of the same seed";
  EXPECT_LT(std::abs(correlation(kGames)), 4.0 * standard_error) << "games of other seeds";
}

TEST_P(LandscapeProgram, DrawsItsLandscapeFromSeedAndIndex) {
  Start(4);
  const json first = description_;
  Start(4);
  EXPECT_EQ(description_, first);
  Start(5);
  EXPECT_NE(description_, first);
}

TEST_P(LandscapeProgram, ItsTruthByOpponentWeighsToItsTruth) {
  Start(6);
  double total_weight = 0.0;
  for (const OpponentConfig& o : config_.opponents) {
    total_weight += o.weight;
  }
  std::vector<Element> order = config_.elements;
  for (int shift = 0; shift < kElements; ++shift) {
    std::rotate(order.begin(), order.begin() + 1, order.end());
    const json answer =
        runner_->Ask({{"id", "t"}, {"truth", true}, {"design", DesignPoint(order).order()}});
    const std::vector<double> by_opponent = answer.at("by_opponent").get<std::vector<double>>();
    ASSERT_EQ(by_opponent.size(), config_.opponents.size());
    double weighted = 0.0;
    for (size_t o = 0; o < by_opponent.size(); ++o) {
      weighted += config_.opponents[o].weight * by_opponent[o];
    }
    EXPECT_NEAR(weighted / total_weight, answer.at("goal_difference").get<double>(), 1e-12)
        << DesignPoint(order).ToString();
  }
}

// The intransitive family's pool: a cycle in the opponents' own duels, played through the
// tournament's requests (team against opponent, no design), and its optimise request.
class IntransitiveLandscapeProgram : public LandscapeProgram {};

TEST_P(IntransitiveLandscapeProgram, ItsTournamentIsACycle) {
  constexpr int kGames = 4000;
  for (int index : {0, 1, 2}) {
    Start(index);
    const std::vector<std::vector<double>> payoff =
        description_.at("payoff").get<std::vector<std::vector<double>>>();
    const size_t teams = config_.opponents.size();
    ASSERT_EQ(payoff.size(), teams);
    ASSERT_GE(teams, 3u);
    // 0 beats 1, 1 beats 2, 2 beats 0 in expectation.
    EXPECT_GT(payoff[0][1], 0.0) << "landscape " << index;
    EXPECT_GT(payoff[1][2], 0.0) << "landscape " << index;
    EXPECT_GT(payoff[2][0], 0.0) << "landscape " << index;
    ProgramRunner tournament(
        std::make_shared<const ProgramGames>(MakeProgramGames(config_, BatchGames::kTournament)),
        0);
    for (size_t i = 0; i < teams; ++i) {
      for (size_t j = 0; j < teams; ++j) {
        ASSERT_DOUBLE_EQ(payoff[i][j], -payoff[j][i]) << i << " against " << j;
        if (i >= j) {
          continue;
        }
        double sum = 0.0, squares = 0.0;
        for (int g = 0; g < kGames; ++g) {
          MatchJob job = Job(config_.initial, static_cast<int>(i), static_cast<int>(j), g);
          job.side = g % 2 == 0 ? Side::kLeft : Side::kRight;
          const GameOutcome outcome = tournament.Play(job);
          const double d = outcome.goals_for - outcome.goals_against;
          sum += d;
          squares += d * d;
        }
        const double mean = sum / kGames;
        const double standard_error = std::sqrt((squares / kGames - mean * mean) / kGames);
        EXPECT_NEAR(mean, payoff[i][j], 4.0 * standard_error)
            << "landscape " << index << ": team " << i << " against " << j << " over " << kGames
            << " duels";
        if (j == i + 1 || (i == 0 && j == 2)) {  // an edge of the cycle: the sign shows
          EXPECT_GT(std::abs(mean), 4.0 * standard_error) << i << " against " << j;
          EXPECT_EQ(mean > 0.0, payoff[i][j] > 0.0) << i << " against " << j;
        }
      }
    }
  }
}

TEST_P(IntransitiveLandscapeProgram, NoDesignPointBeatsEveryOpponent) {
  Start(3);
  const json worst_case = runner_->Ask({{"id", "o"}, {"optimise", {{"worst_case", true}}}});
  const std::vector<double> by_opponent = worst_case.at("by_opponent").get<std::vector<double>>();
  EXPECT_LE(*std::min_element(by_opponent.begin(), by_opponent.end()), 0.0);
  EXPECT_DOUBLE_EQ(worst_case.at("value").get<double>(),
                   *std::min_element(by_opponent.begin(), by_opponent.end()));
  // Optimised under the search's own weights, it is the described optimum.
  std::vector<double> weights;
  for (const OpponentConfig& o : config_.opponents) {
    weights.push_back(o.weight);
  }
  const json best = runner_->Ask({{"id", "o"}, {"optimise", {{"weights", weights}}}});
  EXPECT_EQ(best.at("design"), description_.at("optimum"));
  EXPECT_DOUBLE_EQ(best.at("value").get<double>(), Truth(Optimum()));
}

std::string FamilyName(const ::testing::TestParamInfo<std::string>& family) {
  std::string name = family.param;
  std::erase(name, '-');
  return name;
}

INSTANTIATE_TEST_SUITE_P(Families, LandscapeProgram,
                         ::testing::Values("triples", "saturating", "weakest-line", "intransitive"),
                         FamilyName);
INSTANTIATE_TEST_SUITE_P(Families, IntransitiveLandscapeProgram, ::testing::Values("intransitive"),
                         FamilyName);

}  // namespace
}  // namespace dca
