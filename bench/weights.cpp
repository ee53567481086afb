// dca-bench-weights: what the opponents' weights buy (issue 31) on landscapes whose pool is
// intransitive, the intransitive family of dca-bench-landscape-game: 3-4 opponents that beat
// each other in a cycle, each beaten by another line of the optimised team, so that no design
// point beats them all and the weights decide which design point is best.
//
//   1. Draws N landscapes of the family (bench/landscape.h).
//   2. Plays the opponents' round robin through the program's tournament requests, the jobs of
//      `dca-master tournament` (ShardTournament), and summarises it as `tournament` does
//      (Summarise): its points weights, its Nash weights and the JSON of `dca-master table
//      --format json`, written to a temporary folder for the dynamic weights.
//   3. Runs the same budgeted sequential search (the same games budget, the same run seed and so
//      the same games) under each weighting: static points weights, static Nash weights, and
//      dynamic Nash weights (`"fitness": {"weights": "dynamic-nash", "tournament": FILE}`).
//   4. Scores each answer from the program's exact truth by opponent: its worst case, its Nash
//      payoff in the exact meta-game of the opponents and itself, its payoff against the pool's
//      own Nash mixture and its points-weighted payoff, with shares of the possible improvement
//      where the optimum is known (the program's exhaustive search).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/landscape.h"
#include "bench/searches.h"
#include "bench/support.h"
#include "common/process/program_runner.h"
#include "master/batch/plan.h"
#include "master/query/formats.h"
#include "master/query/text.h"
#include "master/tournament/format.h"
#include "master/tournament/nash.h"
#include "master/tournament/results.h"

namespace dca::bench {
namespace {

using nlohmann::json;

enum class Weighting { kPoints, kNash, kDynamic };

struct WeightingInfo {
  Weighting weighting;
  const char* key;    // --weightings name
  const char* label;  // in the tables
};

const std::vector<WeightingInfo> kWeightings = {{Weighting::kPoints, "points", "static points"},
                                                {Weighting::kNash, "nash", "static Nash"},
                                                {Weighting::kDynamic, "dynamic", "dynamic Nash"}};

const WeightingInfo& InfoOf(Weighting weighting) {
  for (const WeightingInfo& info : kWeightings) {
    if (info.weighting == weighting) {
      return info;
    }
  }
  throw std::logic_error("a weighting without a name");
}

struct Plan {
  uint64_t seed = 1;
  LandscapeOptions landscape;
  int tournament_games = 10000;  // per pair of opponents
  int64_t games_per_opponent = 100000;
  json search;  // merged over the landscape's; the budget is added per landscape
  std::vector<Weighting> weightings;
  std::string folder;  // where the tournaments' JSON files go
};

// The pool's round robin as played, and its exact counterpart from the program.
struct Pool {
  TournamentSummary played;
  std::string file;                        // `dca-master table --format json` of the games
  std::vector<std::vector<double>> exact;  // expected duel goal differences, row against column
  std::vector<double> exact_nash;          // the max-entropy Nash mixture of `exact`
};

Pool PlayRoundRobin(const Plan& plan, const Landscape& landscape) {
  const Config tournament = TournamentPlan(landscape.config, plan.tournament_games);
  ProgramRunner runner(
      std::make_shared<const ProgramGames>(MakeProgramGames(tournament, BatchGames::kTournament)),
      0);
  TournamentResults results;
  results.run = tournament.name;
  results.games = plan.tournament_games;
  const size_t teams = tournament.opponents.size();
  for (const OpponentConfig& o : tournament.opponents) {
    results.teams.push_back(o.name);
  }
  results.pairs.assign(teams, std::vector<OpponentResult>(teams));
  for (const MatchJob& job : ShardTournament(tournament)) {
    const GameOutcome outcome = runner.Play(job);
    AddDuel(results, static_cast<int>(job.test), job.opponent, outcome.goals_for,
            outcome.goals_against);
  }
  Pool pool;
  pool.played = Summarise(results);
  pool.file = plan.folder + "/tournament" + std::to_string(landscape.index) + ".json";
  testing::WriteFile(pool.file, FormatTournament(results, pool.played, Format::kJson));
  pool.exact = landscape.description.at("payoff").get<std::vector<std::vector<double>>>();
  pool.exact_nash = MaxEntropyNash(pool.exact).weights;
  return pool;
}

double Dot(const std::vector<double>& weights, const std::vector<double>& row) {
  double sum = 0.0, total = 0.0;
  for (size_t o = 0; o < row.size(); ++o) {
    sum += weights[o] * row[o];
    total += weights[o];
  }
  return sum / total;
}

// What a design point is worth against the pool, from its exact goal differences `row`.
struct Measures {
  double worst = 0.0;        // against its hardest opponent
  double meta_nash = 0.0;    // against the opponents' part of the meta-game's Nash mixture
  double meta_weight = 0.0;  // its own weight in that mixture
  double pool_nash = 0.0;    // against the pool's own Nash mixture (the opponents alone)
  double points = 0.0;       // against the points weights of the round robin
};

// The meta-game is the pool's exact payoff with the design point's row (and its mirror as the
// column) added. Its max-entropy Nash mixture holds no weight on the opponents when the design
// point beats them all; its payoff there is its worst case, which is where the payoff against
// the opponents' part tends as the last opponent it loses to is beaten.
Measures Measure(const std::vector<double>& row, const Pool& pool) {
  const size_t k = row.size();
  std::vector<std::vector<double>> meta(k + 1, std::vector<double>(k + 1, 0.0));
  for (size_t i = 0; i < k; ++i) {
    for (size_t j = 0; j < k; ++j) {
      meta[i][j] = pool.exact[i][j];
    }
    meta[k][i] = row[i];
    meta[i][k] = -row[i];
  }
  const std::vector<double> p = MaxEntropyNash(meta).weights;
  // The solver's noise is about 1e-9 (docs/evaluation.md): rounded off as `tournament` does, so
  // that a design point in the equilibrium's support gets its exact payoff of 0.
  const auto round = [](double x) { return std::round(x * 1e7) / 1e7 + 0.0; };
  Measures m;
  m.worst = *std::min_element(row.begin(), row.end());
  m.meta_weight = round(p[k]);
  const std::vector<double> opponents(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(k));
  m.meta_nash = round(1.0 - p[k] > 1e-6 ? Dot(opponents, row) : m.worst);
  m.pool_nash = Dot(pool.exact_nash, row);
  m.points = Dot(pool.played.points_weights, row);
  return m;
}

// The measures that have an optimum to share against: each the best over every design point.
struct Optima {
  double worst = 0.0, pool_nash = 0.0, points = 0.0;
};

double OptimumOf(Landscape& landscape, const json& what) {
  return landscape.games->Ask({{"id", "optimise"}, {"optimise", what}}).at("value").get<double>();
}

double Share(double found, double initial, double optimum) {
  return optimum > initial ? (found - initial) / (optimum - initial) : 1.0;
}

struct Run {
  Weighting weighting = Weighting::kPoints;
  SearchOutcome outcome;
  Measures measures;
  double share_worst = 0.0, share_pool_nash = 0.0, share_points = 0.0;
  // Dynamic Nash weights: how often they moved, and the last ones (the answer's).
  int weight_changes = 0;
  WeightsRecord final_weights;
};

struct LandscapeResult {
  int index = 0;
  int opponents = 0;
  int64_t budget = 0;
  std::vector<double> points_weights, nash_weights, exact_nash;
  Measures initial;
  Optima optima;
  std::vector<Run> runs;
  double seconds = 0.0;
};

std::string Weights(const std::vector<double>& weights) {
  std::string text;
  for (double w : weights) {
    text += (text.empty() ? "" : " ") + Fixed(w, 3);
  }
  return text;
}

// The landscape's config under `weighting`, with `search` merged over its search section.
Config WeightedConfig(const Landscape& landscape, const json& search, Weighting weighting,
                      const Pool& pool) {
  json document = landscape.document;
  document["search"].merge_patch(search);
  if (weighting == Weighting::kDynamic) {
    // The weights are solved from the tournament file: the opponents carry none of their own.
    for (json& opponent : document["opponents"]) {
      opponent.erase("weight");
    }
    document["fitness"] = {{"weights", "dynamic-nash"}, {"tournament", pool.file}};
    Config config = ParseConfig(document, ".");
    config.fitness.tournament_payoff = LoadTournamentPayoff(config);  // as `dca-master run` does
    return config;
  }
  const std::vector<double>& weights =
      weighting == Weighting::kPoints ? pool.played.points_weights : pool.played.nash.weights;
  for (size_t o = 0; o < weights.size(); ++o) {
    document["opponents"][o]["weight"] = weights[o];
  }
  return ParseConfig(document, ".");
}

LandscapeResult RunLandscape(const Plan& plan, int index) {
  const Clock::time_point start = Clock::now();
  Landscape landscape = DrawLandscape(plan.seed, index, plan.landscape);
  const Pool pool = PlayRoundRobin(plan, landscape);
  LandscapeResult result;
  result.index = index;
  result.opponents = static_cast<int>(landscape.config.opponents.size());
  result.budget = plan.games_per_opponent * result.opponents;
  result.points_weights = pool.played.points_weights;
  result.nash_weights = pool.played.nash.weights;
  result.exact_nash = pool.exact_nash;
  result.initial = Measure(landscape.games->TruthByOpponent(landscape.config.initial), pool);
  result.optima = {.worst = OptimumOf(landscape, {{"worst_case", true}}),
                   .pool_nash = OptimumOf(landscape, {{"weights", pool.exact_nash}}),
                   .points = OptimumOf(landscape, {{"weights", pool.played.points_weights}})};
  json search = plan.search;
  search["budget"]["games"] = result.budget;
  for (Weighting weighting : plan.weightings) {
    Run run;
    run.weighting = weighting;
    run.outcome = RunDca(WeightedConfig(landscape, search, weighting, pool), landscape.runner(),
                         result.budget);
    run.measures = Measure(landscape.games->TruthByOpponent(run.outcome.found), pool);
    run.share_worst = Share(run.measures.worst, result.initial.worst, result.optima.worst);
    run.share_pool_nash =
        Share(run.measures.pool_nash, result.initial.pool_nash, result.optima.pool_nash);
    run.share_points = Share(run.measures.points, result.initial.points, result.optima.points);
    if (!run.outcome.weights.empty()) {
      run.weight_changes = static_cast<int>(run.outcome.weights.size()) - 1;
      run.final_weights = run.outcome.weights.back();
    }
    result.runs.push_back(std::move(run));
  }
  result.seconds = Seconds(Clock::now() - start);
  return result;
}

// Runs the landscapes on `threads` threads, each landscape's numbers a function of its index
// alone, and shows progress on stderr.
std::vector<LandscapeResult> RunAll(const Plan& plan, int landscapes, int threads) {
  std::vector<LandscapeResult> results(landscapes);
  std::atomic<int> next = 0;
  int done = 0;
  std::mutex mutex;  // guards done, failure and stderr
  std::exception_ptr failure;
  const Clock::time_point start = Clock::now();
  auto work = [&] {
    for (int i = next++; i < landscapes; i = next++) {
      try {
        results[i] = RunLandscape(plan, i);
      } catch (...) {
        std::lock_guard lock(mutex);
        failure = failure ? failure : std::current_exception();
        next = landscapes;  // the others stop after their current landscape
        return;
      }
      std::lock_guard lock(mutex);
      ++done;
      const double elapsed = Seconds(Clock::now() - start);
      const LandscapeResult& r = results[i];
      std::cerr << "landscape " << i << " (" << done << "/" << landscapes << "): " << r.opponents
                << " opponents, points weights " << Weights(r.points_weights) << ", Nash "
                << Weights(r.nash_weights) << "; worst case";
      for (const Run& run : r.runs) {
        std::cerr << " " << InfoOf(run.weighting).key << " " << Fixed(run.measures.worst, 3);
      }
      std::cerr << " (optimum " << Fixed(r.optima.worst, 3) << "); " << Fixed(r.seconds, 1)
                << " s, ETA " << Fixed(elapsed / done * (landscapes - done), 0) << " s\n";
    }
  };
  OnThreads(threads, work);
  if (failure) {
    std::rethrow_exception(failure);
  }
  return results;
}

// A measure of a design point, its name in the tables, and for the measures whose optimum is
// known, that optimum and a run's share of the possible improvement.
struct MeasureColumn {
  const char* key;
  double (*of)(const Measures&);
  double (*optimum)(const Optima&) = nullptr;
  double (*share)(const Run&) = nullptr;
};

const std::vector<MeasureColumn> kMeasures = {
    {"worst_case", [](const Measures& m) { return m.worst; },
     [](const Optima& o) { return o.worst; }, [](const Run& r) { return r.share_worst; }},
    {"meta_nash", [](const Measures& m) { return m.meta_nash; }},
    {"meta_weight", [](const Measures& m) { return m.meta_weight; }},
    {"pool_nash", [](const Measures& m) { return m.pool_nash; },
     [](const Optima& o) { return o.pool_nash; }, [](const Run& r) { return r.share_pool_nash; }},
    {"points", [](const Measures& m) { return m.points; }, [](const Optima& o) { return o.points; },
     [](const Run& r) { return r.share_points; }},
};

const Run* RunOf(const LandscapeResult& r, Weighting weighting) {
  for (const Run& run : r.runs) {
    if (run.weighting == weighting) {
      return &run;
    }
  }
  return nullptr;
}

std::string Quartiles(const std::vector<double>& values, int decimals) {
  return Fixed(Quantile(values, 0.5), decimals) + " (" + Fixed(Quantile(values, 0.25), decimals) +
         " to " + Fixed(Quantile(values, 0.75), decimals) + ")";
}

// Per measure and weighting: the median and quartiles over landscapes, of the value and of
// its share of the possible improvement, between the start's and the optimum's.
Table SummaryTable(const Plan& plan, const std::vector<LandscapeResult>& results) {
  Table table({"measure", "design point", "median (q1 to q3)", "share median (q1 to q3)"});
  for (const MeasureColumn& measure : kMeasures) {
    std::vector<double> start, optimum;
    for (const LandscapeResult& r : results) {
      start.push_back(measure.of(r.initial));
      if (measure.optimum) {
        optimum.push_back(measure.optimum(r.optima));
      }
    }
    table.Add({measure.key, "start", Quartiles(start, 3), ""});
    for (Weighting weighting : plan.weightings) {
      std::vector<double> values, shares;
      for (const LandscapeResult& r : results) {
        const Run* run = RunOf(r, weighting);
        values.push_back(measure.of(run->measures));
        if (measure.share) {
          shares.push_back(measure.share(*run));
        }
      }
      table.Add({measure.key, InfoOf(weighting).label, Quartiles(values, 3),
                 measure.share ? Quartiles(shares, 3) : ""});
    }
    if (measure.optimum) {
      table.Add({measure.key, "optimum", Quartiles(optimum, 3), ""});
    }
  }
  return table;
}

// Per measure: each weighting against the others, landscape by landscape.
Table PairedTable(const Plan& plan, const std::vector<LandscapeResult>& results) {
  Table table({"measure", "comparison", "median difference", "better", "same", "worse"});
  for (const MeasureColumn& measure : kMeasures) {
    for (size_t a = 0; a < plan.weightings.size(); ++a) {
      for (size_t b = a + 1; b < plan.weightings.size(); ++b) {
        const Weighting wa = plan.weightings[b], wb = plan.weightings[a];  // the later first
        std::vector<double> differences;
        int better = 0, same = 0, worse = 0;
        for (const LandscapeResult& r : results) {
          const double d = measure.of(RunOf(r, wa)->measures) - measure.of(RunOf(r, wb)->measures);
          differences.push_back(d);
          better += d > 1e-9;
          worse += d < -1e-9;
          same += std::abs(d) <= 1e-9;
        }
        table.Add({measure.key, std::string(InfoOf(wa).label) + " - " + InfoOf(wb).label,
                   Fixed(Quantile(differences, 0.5), 3), std::to_string(better),
                   std::to_string(same), std::to_string(worse)});
      }
    }
  }
  return table;
}

// Every run with every number, exactly.
Table RowsTable(const std::vector<LandscapeResult>& results) {
  Table table({"landscape",
               "opponents",
               "weighting",
               "budget",
               "games",
               "tests",
               "exhausted",
               "found",
               "worst_case",
               "meta_nash",
               "meta_weight",
               "pool_nash",
               "points",
               "share_worst_case",
               "share_pool_nash",
               "share_points",
               "initial_worst_case",
               "initial_pool_nash",
               "initial_points",
               "optimum_worst_case",
               "optimum_pool_nash",
               "optimum_points",
               "points_weights",
               "nash_weights",
               "exact_nash_weights",
               "weight_changes",
               "final_weights",
               "final_team_share"});
  auto list = [](const std::vector<double>& values) {
    std::string text;
    for (double v : values) {
      text += (text.empty() ? "" : " ") + Shortest(v);
    }
    return text;
  };
  for (const LandscapeResult& r : results) {
    for (const Run& run : r.runs) {
      const Measures& m = run.measures;
      table.Add({std::to_string(r.index),
                 std::to_string(r.opponents),
                 InfoOf(run.weighting).key,
                 std::to_string(r.budget),
                 std::to_string(run.outcome.games),
                 std::to_string(run.outcome.tests),
                 run.outcome.exhausted ? "1" : "0",
                 run.outcome.found.ToString(),
                 Shortest(m.worst),
                 Shortest(m.meta_nash),
                 Shortest(m.meta_weight),
                 Shortest(m.pool_nash),
                 Shortest(m.points),
                 Shortest(run.share_worst),
                 Shortest(run.share_pool_nash),
                 Shortest(run.share_points),
                 Shortest(r.initial.worst),
                 Shortest(r.initial.pool_nash),
                 Shortest(r.initial.points),
                 Shortest(r.optima.worst),
                 Shortest(r.optima.pool_nash),
                 Shortest(r.optima.points),
                 list(r.points_weights),
                 list(r.nash_weights),
                 list(r.exact_nash),
                 std::to_string(run.weight_changes),
                 list(run.final_weights.weights),
                 Shortest(run.final_weights.team_share)});
    }
  }
  return table;
}

std::vector<Weighting> ChooseWeightings(const std::string& text) {
  std::vector<Weighting> chosen;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    const auto it = std::find_if(kWeightings.begin(), kWeightings.end(),
                                 [&](const WeightingInfo& w) { return item == w.key; });
    if (it == kWeightings.end()) {
      throw std::invalid_argument("--weightings: unknown " + item + " (points, nash, dynamic)");
    }
    chosen.push_back(it->weighting);
  }
  if (chosen.empty()) {
    throw std::invalid_argument("--weightings: name at least one of points, nash, dynamic");
  }
  return chosen;
}

// A folder of its own under the system's temporary directory, removed when the run ends.
class Folder {
 public:
  Folder() : path_(testing::MakeTempDir("dca-bench-weights")) {}
  ~Folder() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  Folder(const Folder&) = delete;
  Folder& operator=(const Folder&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

int Main(int argc, char** argv) {
  CLI::App app{
      "dca-bench-weights: static points, static Nash and dynamic Nash weights on "
      "landscapes with an intransitive pool, at the same games"};
  int landscapes = 20, threads = 1, tests = 30;
  std::string weightings = "points,nash,dynamic", format = "table";
  Plan plan;
  app.add_option("--landscapes", landscapes, "landscapes to draw (default 20)");
  app.add_option("--seed", plan.seed, "seed of the landscapes (default 1)");
  app.add_option("--elements", plan.landscape.elements,
                 "design elements per landscape, 2..elements+1 (default 10: the paper's)");
  plan.landscape.program = DCA_LANDSCAPE_GAME_BINARY;
  app.add_option("--landscape-program", plan.landscape.program, "dca-bench-landscape-game");
  app.add_option("--games-per-opponent", plan.games_per_opponent,
                 "the search's games budget per opponent (default 100000)");
  app.add_option("--tournament-games", plan.tournament_games,
                 "games per pair of the opponents' round robin (default 10000)");
  app.add_option("--tests", tests, "phase-2 tests of the sequential search (default 30)");
  app.add_option("--weightings", weightings,
                 "comma list of points, nash, dynamic (default all three)");
  app.add_option("--threads", threads, "landscapes run in parallel (default 1)");
  std::string csv;
  app.add_option("--format", format, "table (default) or csv: every run, exactly");
  app.add_option("--csv", csv, "also write every run, exactly, as CSV here");
  CLI11_PARSE(app, argc, argv);

  spdlog::set_level(spdlog::level::warn);  // the evaluator's progress lines are noise here
  if (landscapes < 1 || threads < 1 || tests < 1 || plan.games_per_opponent < 1 ||
      plan.tournament_games < 2) {
    throw std::invalid_argument(
        "need --landscapes, --threads, --tests, --games-per-opponent >= 1 and "
        "--tournament-games >= 2");
  }
  if (format != "table" && format != "csv") {
    throw std::invalid_argument("--format: expected table or csv, got " + format);
  }
  plan.landscape.family = Family::kIntransitive;
  plan.landscape.search = PaperSearch();
  // dca-bench-search's budgeted DCA: sequential decisions with their defaults, `tests` phase-2
  // tests with the schedule stretched to them.
  plan.search = {{"sequential", {{"enabled", true}}},
                 {"phase2", {{"tests", tests}, {"t_step", 0.1 / tests}}}};
  plan.weightings = ChooseWeightings(weightings);
  const Folder folder;
  plan.folder = folder.path();

  const json machine = MachineFacts();
  std::cerr << "machine: " << machine.dump() << "\n";
  const Clock::time_point start = Clock::now();
  const std::vector<LandscapeResult> results = RunAll(plan, landscapes, threads);
  const double seconds = Seconds(Clock::now() - start);

  const Table rows = RowsTable(results);
  WriteIfAsked(csv, rows.Csv());
  if (format == "csv") {
    std::cout << rows.Csv();
    return 0;
  }
  std::vector<double> budgets;
  for (const LandscapeResult& r : results) {
    budgets.push_back(static_cast<double>(r.budget));
  }
  std::cout << landscapes << " landscapes of " << plan.landscape.elements
            << " elements, family intransitive (games and truth from " << plan.landscape.program
            << "), seed " << plan.seed << "; round robin " << plan.tournament_games
            << " games a pair; budgeted sequential DCA at " << plan.games_per_opponent
            << " games per opponent (median " << Fixed(Quantile(budgets, 0.5), 0) << "); "
            << Fixed(seconds, 1) << " s\n\n"
            << "The answer's exact payoff against the pool, quartiles over landscapes:\n"
            << SummaryTable(plan, results).Text()
            << "\nLandscape by landscape (better: a higher value for the first weighting):\n"
            << PairedTable(plan, results).Text();
  std::vector<double> changes, team_shares;
  for (const LandscapeResult& r : results) {
    if (const Run* run = RunOf(r, Weighting::kDynamic)) {
      changes.push_back(run->weight_changes);
      team_shares.push_back(run->final_weights.team_share);
    }
  }
  if (!changes.empty()) {
    std::cout << "\nDynamic Nash weights moved " << Quartiles(changes, 0)
              << " times a run; the answer's own weight in the last meta-game (its measured "
                 "row): "
              << Quartiles(team_shares, 3) << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
