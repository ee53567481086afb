// The outlier check (master/broker/outliers.h) on runs drawn as common random numbers make them:
// how often it flags an honest worker, with workers that play a fair share of every test and with
// the weather of issue 26 (workers that die, stop and come back, so that each one's games are
// not a random sample of the seeds), and how many games of the run it takes to flag a worker
// whose games are biased by 0.1 or 0.3 goals. docs/benchmarks.md gives the table.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <CLI/CLI.hpp>

#include "master/broker/outliers.h"

namespace dca {
namespace {

constexpr int kWorkers = 3;
constexpr int kOpponents = 2;
constexpr int kSeeds = 2000;  // game indices per opponent: the longest test's

// A run of `tests` tests of 40 to 400 games per opponent on the same seeds, as a sequential
// search plays them. With `weather`, every test has a chance that a worker is gone for a block
// of its games, whose games go to the next worker (the retries go first, to whoever has a free
// slot), and the workers take games in bursts of their slots rather than one by one.
class RunDrawer {
 public:
  explicit RunDrawer(uint64_t seed) : random_(seed) {
    std::normal_distribution<double> effect(0.0, 1.5);
    for (auto& opponent : seed_effects_) {
      opponent.resize(kSeeds);
      for (double& e : opponent) {
        e = effect(random_);
      }
    }
  }

  // Plays `tests` more tests into `run`; the worker `biased` gets a goal more in a share `bias`
  // of its games.
  void Play(WorkerGames& run, int tests, bool weather, int biased, double bias) {
    std::uniform_int_distribution<int> size(40, 400), worker(0, kWorkers - 1), burst(1, 8);
    std::normal_distribution<double> noise(0.0, 1.0), level(0.0, 0.5);
    std::bernoulli_distribution gone(0.3), extra(bias);
    for (int t = 0; t < tests; ++t) {
      const int64_t test = next_test_++;
      const double test_level = level(random_);
      const int games = size(random_);
      int down = gone(random_) && weather ? worker(random_) : -1;
      const int down_from = std::uniform_int_distribution<int>(0, games)(random_);
      const int down_to = down_from + std::uniform_int_distribution<int>(0, games / 2)(random_);
      for (int opponent = 0; opponent < kOpponents; ++opponent) {
        int current = worker(random_), left = weather ? burst(random_) : 1;
        for (int g = 0; g < games; ++g) {
          if (left-- == 0) {
            current = (current + 1) % kWorkers;
            left = weather ? burst(random_) - 1 : 0;
          }
          int w = current;
          if (w == down && g >= down_from && g < down_to) {
            w = (w + 1) % kWorkers;  // its leases went to the next worker
          }
          double goals = test_level + seed_effects_[opponent][g] + noise(random_);
          if (w == biased && extra(random_)) {
            goals += 1.0;
          }
          run.games.push_back({test, opponent, g, w, static_cast<int>(std::lround(goals))});
        }
      }
    }
  }

 private:
  std::mt19937_64 random_;
  std::vector<double> seed_effects_[kOpponents];
  int64_t next_test_ = 0;
};

WorkerGames NewRun() {
  WorkerGames run;
  for (int w = 0; w < kWorkers; ++w) {
    run.workers.push_back("w" + std::to_string(w));
  }
  return run;
}

bool AnyFlagged(const WorkerGames& run, int except) {
  const std::vector<WorkerOutlier> outliers = FindOutliers(run);
  for (int w = 0; w < kWorkers; ++w) {
    if (w != except && outliers[static_cast<size_t>(w)].flagged()) {
      return true;
    }
  }
  return false;
}

}  // namespace
}  // namespace dca

int main(int argc, char** argv) {
  CLI::App app("dca-bench-outliers: false alarms and power of the outlier check");
  int runs = 200;
  int tests = 300;
  app.add_option("--runs", runs, "runs per row")->check(CLI::Range(1, 100000));
  app.add_option("--tests", tests, "tests per honest run")->check(CLI::Range(1, 100000));
  CLI11_PARSE(app, argc, argv);

  std::printf("| honest workers | runs | runs with a worker flagged | games per run |\n");
  std::printf("|---|--:|--:|--:|\n");
  for (const bool weather : {false, true}) {
    int flagged = 0;
    size_t games = 0;
    for (int r = 0; r < runs; ++r) {
      dca::RunDrawer drawer(1000 + static_cast<uint64_t>(r) + (weather ? 500000 : 0));
      dca::WorkerGames run = dca::NewRun();
      // Checked every 10 tests, as the master checks about once a minute: any check counts.
      bool any = false;
      for (int t = 0; t < tests && !any; t += 10) {
        drawer.Play(run, 10, weather, -1, 0.0);
        any = dca::AnyFlagged(run, -1);
      }
      flagged += any;
      games += run.games.size();
    }
    std::printf("| %s | %d | %d (%.1f%%) | %zu |\n",
                weather ? "killed, stopped, bursts" : "a fair share", runs, flagged,
                100.0 * flagged / runs, games / static_cast<size_t>(runs));
  }

  std::printf("\n| bias (goals per game) | runs | flagged | median games of the run to flag |\n");
  std::printf("|---|--:|--:|--:|\n");
  for (const double bias : {0.1, 0.3}) {
    std::vector<size_t> to_flag;
    for (int r = 0; r < runs / 4; ++r) {
      dca::RunDrawer drawer(7000 + static_cast<uint64_t>(r));
      dca::WorkerGames run = dca::NewRun();
      for (int t = 0; t < 3000; t += 10) {
        drawer.Play(run, 10, true, 2, bias);
        if (dca::FindOutliers(run)[2].flagged()) {
          to_flag.push_back(run.games.size());
          break;
        }
      }
    }
    std::sort(to_flag.begin(), to_flag.end());
    std::printf("| %.1f | %d | %zu | %zu |\n", bias, runs / 4, to_flag.size(),
                to_flag.empty() ? 0 : to_flag[to_flag.size() / 2]);
  }
  return 0;
}
