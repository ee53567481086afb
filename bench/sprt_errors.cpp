// dca-bench-sprt: the sequential test's error rates on the surrogate's own games
// (docs/statistics.md "Error rates on the surrogate's games"). Wald's bounds assume a normal mean;
// goal differences are discrete and, at the goal rates of short games, mostly 0. So for
// each landscape of a family it takes two neighbouring design points a and b, with true
// difference d = f(b) - f(a), and asks the question the search asks ("is the paired mean above
// t?") at t = d - delta, where the right answer is "above", and at t = d + delta, where it is
// "below": many times, each with fresh game seeds, in stages as the search plays them. The
// share of wrong answers is the test's error rate at its indifference, beside Wald's bound.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench/landscape.h"
#include "bench/support.h"
#include "common/sequential.h"
#include "master/evaluation/sharding.h"

namespace dca::bench {
namespace {

struct Options {
  std::vector<std::string> families = {"mixed", "low-scoring"};
  std::vector<double> indifferences = {0.05, 0.15};
  int landscapes = 20;
  int trials = 200;  // questions per landscape, threshold and indifference
  int stage = 30;    // games per opponent per look, the sequential default
  int max_pairs = 20000;
  double alpha = 0.05;
  double beta = 0.05;
};

// The scores of games first..first+games-1 of `design` as test `test` (one per game index).
std::vector<double> Scores(const Config& config, MatchRunner& runner, int test,
                           const DesignPoint& design, int first, int games) {
  const EvaluationRequest request{test, design, games, 1, first};
  GamePool pool(config, request);
  for (const MatchJob& job : ShardTest(config, request)) {
    pool.Add(job, runner.Play(job));
  }
  return pool.Finish().scores;
}

struct Tally {
  int questions = 0;
  int wrong = 0;
  int at_cap = 0;  // reached max_pairs: the sign of the mean answered
  double pairs = 0;
  int draws = 0;  // paired games whose scores were equal
  int games = 0;
};

// One staged question on fresh seeds: returns whether it answered "above".
bool Ask(Config config, MatchRunner& runner, const DesignPoint& a, const DesignPoint& b,
         double threshold, const SequentialTestConfig& test, const Options& options, uint64_t seed,
         Tally& tally) {
  config.seed = seed;
  std::vector<double> xa, xb;
  for (;;) {
    const int first = static_cast<int>(xa.size());
    for (double x : Scores(config, runner, 1, b, first, options.stage)) {
      xb.push_back(x);
    }
    for (double x : Scores(config, runner, 2, a, first, options.stage)) {
      xa.push_back(x);
    }
    const RunningStats differences = PairedDifferences(xb, xa);
    const Verdict verdict = SprtVerdict(test, differences, threshold);
    const bool capped = static_cast<int>(xa.size()) >= options.max_pairs;
    if (verdict != Verdict::kUndecided || capped) {
      tally.pairs += static_cast<double>(xa.size());
      tally.at_cap += verdict == Verdict::kUndecided;
      for (size_t g = 0; g < xa.size(); ++g) {
        tally.draws += xa[g] == xb[g];
      }
      tally.games += static_cast<int>(xa.size());
      return verdict == Verdict::kAbove ||
             (verdict == Verdict::kUndecided && differences.mean() > threshold);
    }
  }
}

std::vector<std::string> Split(const std::string& list) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t end = std::min(list.find(',', start), list.size());
    out.push_back(list.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

int Run(int argc, char** argv) {
  CLI::App app{"The sequential test's error rates on the surrogate's games, by family"};
  Options options;
  std::string families = "mixed,low-scoring", indifferences = "0.05,0.15", csv;
  app.add_option("--families", families, "comma list of landscape families");
  app.add_option("--indifferences", indifferences, "comma list of indifferences (goals/game)");
  app.add_option("--landscapes", options.landscapes, "landscapes per family")
      ->check(CLI::PositiveNumber);
  app.add_option("--trials", options.trials, "questions per landscape, side and indifference")
      ->check(CLI::PositiveNumber);
  app.add_option("--stage", options.stage, "games per opponent per look")
      ->check(CLI::PositiveNumber);
  app.add_option("--alpha", options.alpha, "the test's alpha")->check(CLI::Range(0.001, 0.5));
  app.add_option("--beta", options.beta, "the test's beta")->check(CLI::Range(0.001, 0.5));
  app.add_option("--csv", csv, "write the table as CSV to this file");
  CLI11_PARSE(app, argc, argv);
  options.families = Split(families);
  options.indifferences.clear();
  for (const std::string& item : Split(indifferences)) {
    const double delta = std::stod(item);
    if (!(delta > 0.0)) {
      throw std::invalid_argument("--indifferences: each must be above 0, got " + item);
    }
    options.indifferences.push_back(delta);
  }

  std::cerr << "machine: " << MachineFacts().dump() << "\n";
  Table table({"family", "indifference", "answer", "questions", "wrong", "error_rate", "wald_bound",
               "mean_pairs", "at_cap", "zero_share"});
  for (const std::string& key : options.families) {
    LandscapeOptions landscape_options;
    landscape_options.family = FamilyOf(key);
    landscape_options.search = PaperSearch();
    landscape_options.program = DCA_LANDSCAPE_GAME_BINARY;
    for (double delta : options.indifferences) {
      const SequentialTestConfig test{options.alpha, options.beta, delta};
      Tally above, below;  // questions whose right answer is "above", "below"
      for (int i = 0; i < options.landscapes; ++i) {
        const Landscape landscape = DrawLandscape(1, i, landscape_options);
        const DesignPoint a = landscape.config.initial;
        const DesignPoint b = a.WithMoved(a.order().front(), 2);
        const double d = landscape.Truth(b) - landscape.Truth(a);
        for (int t = 0; t < options.trials; ++t) {
          const uint64_t seed = 1000003ULL * static_cast<uint64_t>(i + 1) + t;
          ++above.questions;
          above.wrong += !Ask(landscape.config, landscape.runner(), a, b, d - delta, test, options,
                              seed, above);
          ++below.questions;
          below.wrong += Ask(landscape.config, landscape.runner(), a, b, d + delta, test, options,
                             seed + 7777777ULL, below);
        }
      }
      for (const auto& [answer, tally, bound] :
           {std::tuple{"above", above, options.beta / (1.0 - options.alpha)},
            std::tuple{"below", below, options.alpha / (1.0 - options.beta)}}) {
        table.Add({key, Fixed(delta, 3), answer, std::to_string(tally.questions),
                   std::to_string(tally.wrong),
                   Fixed(static_cast<double>(tally.wrong) / tally.questions, 4), Fixed(bound, 4),
                   Fixed(tally.pairs / tally.questions, 0), std::to_string(tally.at_cap),
                   Fixed(static_cast<double>(tally.draws) / std::max(tally.games, 1), 3)});
      }
    }
  }
  std::cout << table.Text();
  WriteIfAsked(csv, table.Csv());
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Run, argc, argv);
}
