// dca-bench-search: how much of the possible improvement each search reaches for how many
// games, on random landscapes whose truth and optimum are known exactly.
//
//   1. Draws N landscapes of a family from --seed (bench/landscape.h): on the surrogate, role
//      weights, couplings of either sign (some dominant, so some landscapes are far from a sort
//      by role weight), 1-3 opponents of widely varied strength, a random initial design point;
//      or from a game program (dca-bench-landscape-game) for the families the surrogate cannot
//      express. The optimum by exhaustive search.
//   2. Runs paper-faithful DCA (master/search, the paper's fixed game counts) to its end: its
//      game count is the landscape's budget B.
//   3. Runs every algorithm at each fraction of B (--budgets): paper DCA, dca's efficient DCA
//      (the same search with the sequential section), phase 1 alone, plain annealing, random
//      search. Games are counted at the runner; at the budget the search stops and answers
//      with the best it has published.
//   4. Reports per algorithm and budget the games used and the share of the possible
//      improvement, (truth(found) - truth(initial)) / (truth(optimum) - truth(initial)):
//      medians and quartiles over landscapes, the smallest budget that reaches paper DCA's
//      median share, and whether issue 7's target holds.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/landscape.h"
#include "bench/searches.h"
#include "bench/support.h"
#include "master/query/text.h"

namespace dca::bench {
namespace {

using nlohmann::json;

struct Algorithm {
  std::string key;    // --algorithms name
  std::string label;  // in the tables
};

const std::vector<Algorithm> kAlgorithms = {
    {"paper", "paper DCA"},       {"exact", "exact DCA"},        {"efficient", "efficient DCA"},
    {"budgeted", "budgeted DCA"}, {"model", "model-guided DCA"}, {"hill", "hill climbing"},
    {"annealing", "annealing"},   {"random", "random search"}};

// The efficient DCA's search section, merged over the paper's: sequential decisions with their
// defaults (stages of 30, alpha = beta = 0.05, indifference 0.15), and `tests` phase-2 tests
// with the schedule stretched to them (the paper's section spells out its 10, so the
// sequential default of 30 has to be spelled out here too).
json EfficientSearch(int tests) {
  return {{"sequential", {{"enabled", true}}},
          {"phase2", {{"tests", tests}, {"t_step", 0.1 / tests}}}};
}

struct Row {
  std::string algorithm;  // key
  double fraction = 0.0;
  int64_t budget = 0;
  SearchOutcome outcome;
  double truth = 0.0;
  double share = 0.0;
  double share_phase1 = 0.0;
  // The best design point it played, in truth: what an exact choice among its tests would
  // have returned (its own answer when it keeps no tests).
  double share_best_played = 0.0;
  bool optimal = false;
};

// What is kept of a landscape once its searches are done.
struct LandscapeResult {
  int index = 0;
  int opponents = 0;
  int interactions = 0;
  double max_coupling_ratio = 0.0;
  double additive_share = 0.0;
  double truth_initial = 0.0;
  double truth_optimum = 0.0;
  std::string initial, optimum;
  int64_t paper_games = 0;    // B
  double draw_seconds = 0.0;  // drawing it, most of it the exhaustive search for the optimum
  double seconds = 0.0;
  std::vector<Row> rows;
};

struct Plan {
  uint64_t seed = 1;
  LandscapeOptions landscape;
  std::vector<std::string> algorithms;
  std::vector<double> fractions;  // ascending, ends with 1
  json efficient_search;
  json budgeted_search;  // merged over efficient_search, with the budget's games added
  json hill_search = {{"phase2", {{"enabled", false}}}};
};

// Algorithm `key` on `landscape` within `budget` games: each plays the landscape's games
// (landscape.runner()) under a config made from landscape.config, and is scored by its truth.
SearchOutcome RunAlgorithm(const Plan& plan, const std::string& key, const Landscape& landscape,
                           const std::map<std::string, Config>& configs, int64_t budget) {
  if (key == "budgeted" || key == "model") {
    json search = plan.efficient_search;
    search.merge_patch(plan.budgeted_search);
    search["budget"]["games"] = budget;
    if (key == "model") {
      search["model"]["enabled"] = true;
    }
    return RunDca(Variant(landscape, search), landscape.runner(), budget);
  }
  if (key == "annealing") {
    return RunAnnealing(landscape.config, landscape.runner(), budget);
  }
  if (key == "random") {
    return RunRandomSearch(landscape.config, landscape.runner(), budget);
  }
  if (key == "exact") {
    return RunExactDca(configs.at("efficient"),
                       [&](const DesignPoint& design) { return landscape.Truth(design); });
  }
  return RunDca(configs.at(key), landscape.runner(), budget);
}

LandscapeResult RunLandscape(const Plan& plan, int index) {
  const Clock::time_point start = Clock::now();
  const Landscape landscape = DrawLandscape(plan.seed, index, plan.landscape);
  const double draw_seconds = Seconds(Clock::now() - start);
  std::map<std::string, Config> configs = {{"paper", landscape.config}};
  configs.emplace("hill", Variant(landscape, plan.hill_search));
  if (std::count(plan.algorithms.begin(), plan.algorithms.end(), "efficient") ||
      std::count(plan.algorithms.begin(), plan.algorithms.end(), "exact")) {
    configs.emplace("efficient", Variant(landscape, plan.efficient_search));
  }

  LandscapeResult result;
  result.index = index;
  result.draw_seconds = draw_seconds;
  result.opponents = static_cast<int>(landscape.config.opponents.size());
  result.interactions = landscape.interactions;
  result.max_coupling_ratio = landscape.max_coupling_ratio;
  result.additive_share = landscape.additive_share;
  result.truth_initial = landscape.truth_initial;
  result.truth_optimum = landscape.truth_optimum;
  result.initial = landscape.config.initial.ToString();
  result.optimum = landscape.optimum.ToString();

  const SearchOutcome paper = RunDca(landscape.config, landscape.runner(), -1);
  result.paper_games = paper.games;
  auto add_row = [&](const std::string& key, double fraction, int64_t budget,
                     SearchOutcome outcome) {
    Row row;
    row.algorithm = key;
    row.fraction = fraction;
    row.budget = budget;
    row.outcome = std::move(outcome);
    row.truth = landscape.Truth(row.outcome.found);
    row.share = landscape.ShareOf(row.outcome.found);
    row.share_phase1 = landscape.ShareOf(row.outcome.phase1_found);
    row.share_best_played = row.share;
    std::set<DesignPoint> seen = {row.outcome.found};
    for (const TestRecord& test : row.outcome.records) {
      if (seen.insert(test.design).second) {
        row.share_best_played = std::max(row.share_best_played, landscape.ShareOf(test.design));
      }
    }
    row.optimal = row.outcome.found == landscape.optimum;
    result.rows.push_back(std::move(row));
  };
  for (double fraction : plan.fractions) {
    const auto budget =
        static_cast<int64_t>(std::llround(fraction * static_cast<double>(paper.games)));
    for (const std::string& key : plan.algorithms) {
      // Paper DCA at its own budget is the run that set it.
      add_row(key, fraction, budget,
              key == "paper" && budget == paper.games
                  ? paper
                  : RunAlgorithm(plan, key, landscape, configs, budget));
    }
  }
  if (std::find(plan.algorithms.begin(), plan.algorithms.end(), "paper") == plan.algorithms.end()) {
    add_row("paper", 1.0, paper.games, paper);  // every table's reference, asked for or not
  }
  result.seconds = Seconds(Clock::now() - start);
  return result;
}

// Runs the landscapes on `threads` threads; the results are in landscape order whatever the
// threads, and each landscape's numbers depend on its index alone.
std::vector<LandscapeResult> RunAll(const Plan& plan, int landscapes, int threads) {
  std::vector<LandscapeResult> results(landscapes);
  std::atomic<int> next = 0;
  std::mutex failure_mutex;
  std::exception_ptr failure;
  std::mutex log_mutex;
  auto work = [&] {
    for (int i = next++; i < landscapes; i = next++) {
      try {
        results[i] = RunLandscape(plan, i);
      } catch (...) {
        std::lock_guard lock(failure_mutex);
        failure = failure ? failure : std::current_exception();
        return;
      }
      const LandscapeResult& r = results[i];
      std::lock_guard lock(log_mutex);
      std::cerr << "landscape " << i << ": " << r.opponents << " opponent(s), ";
      if (FromProgram(plan.landscape.family)) {
        std::cerr << "from the landscape program";
      } else {
        std::cerr << r.interactions << " couplings (largest " << Fixed(r.max_coupling_ratio, 2)
                  << " x mean role weight), additive share " << Fixed(r.additive_share, 3);
      }
      std::cerr << ", truth " << Fixed(r.truth_initial, 3) << " -> " << Fixed(r.truth_optimum, 3)
                << ", B = " << r.paper_games << " games; drawn in " << Fixed(r.draw_seconds, 2)
                << " s, all in " << Fixed(r.seconds, 1) << " s\n";
    }
  };
  OnThreads(threads, work);
  if (failure) {
    std::rethrow_exception(failure);
  }
  return results;
}

struct Cell {
  std::vector<double> games, shares, best_played;
  int optimal = 0;
};

using Cells = std::map<std::pair<std::string, double>, Cell>;

Cells Collect(const std::vector<LandscapeResult>& results) {
  Cells cells;
  for (const LandscapeResult& r : results) {
    for (const Row& row : r.rows) {
      Cell& cell = cells[{row.algorithm, row.fraction}];
      cell.games.push_back(static_cast<double>(row.outcome.games));
      cell.shares.push_back(row.share);
      cell.best_played.push_back(row.share_best_played);
      cell.optimal += row.optimal;
    }
  }
  return cells;
}

std::string LabelOf(const std::string& key) {
  for (const Algorithm& a : kAlgorithms) {
    if (a.key == key) {
      return a.label;
    }
  }
  return key;
}

std::vector<double> ParseFractions(const std::string& text) {
  std::vector<double> fractions;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    const double f = std::stod(item);
    if (!(f > 0.0 && f <= 10.0)) {
      throw std::invalid_argument("--budgets: fractions must lie in (0, 10], got " + item);
    }
    fractions.push_back(f);
  }
  fractions.push_back(1.0);  // the paper budget is the reference: always measured
  std::sort(fractions.begin(), fractions.end());
  fractions.erase(std::unique(fractions.begin(), fractions.end()), fractions.end());
  return fractions;
}

// The algorithms to run: the named ones (paper DCA always, as the reference), or all.
std::vector<std::string> ChooseAlgorithms(const std::string& text) {
  std::vector<std::string> chosen;
  const bool all = text.empty() || text == "all";
  if (all) {
    for (const Algorithm& a : kAlgorithms) {
      chosen.push_back(a.key);
    }
  } else {
    std::stringstream in(text);
    for (std::string item; std::getline(in, item, ',');) {
      const bool known = std::any_of(kAlgorithms.begin(), kAlgorithms.end(),
                                     [&](const Algorithm& a) { return a.key == item; });
      if (!known) {
        throw std::invalid_argument(
            "--algorithms: unknown " + item +
            " (paper, exact, efficient, budgeted, model, hill, annealing, random)");
      }
      chosen.push_back(item);
    }
  }
  return chosen;
}

// Every decision of every run, with the truth of both tests: which went wrong, at what cost.
Table DecisionRows(const Plan& plan, const std::vector<LandscapeResult>& results) {
  Table table({"landscape", "algorithm", "budget_fraction", "kind", "a", "b", "phase_a",
               "threshold", "above", "settled", "pairs", "mean", "games", "truth_difference",
               "right", "loss"});
  for (const LandscapeResult& r : results) {
    const Landscape landscape = DrawLandscape(plan.seed, r.index, plan.landscape);
    for (const Row& row : r.rows) {
      for (const DecisionRecord& d : row.outcome.decisions) {
        const auto published = static_cast<int>(row.outcome.records.size());
        if (d.a >= published || d.b >= published) {
          continue;  // a test the budget cut off before it was published
        }
        const TestRecord& a = row.outcome.records.at(d.a);
        const TestRecord& b = row.outcome.records.at(d.b);
        const double excess = landscape.Truth(a.design) - landscape.Truth(b.design) - d.threshold;
        const bool right = (excess > 0) == d.above || excess == 0.0;
        table.Add({std::to_string(r.index), row.algorithm, Shortest(row.fraction), d.kind,
                   std::to_string(d.a), std::to_string(d.b), std::to_string(a.phase),
                   Shortest(d.threshold), d.above ? "1" : "0", d.settled ? "1" : "0",
                   std::to_string(d.pairs), Shortest(d.mean), std::to_string(d.games),
                   Shortest(excess), right ? "1" : "0", Shortest(right ? 0.0 : std::abs(excess))});
      }
    }
  }
  return table;
}

// Every test of every run, with its truth.
Table TestRows(const Plan& plan, const std::vector<LandscapeResult>& results) {
  Table table({"landscape", "algorithm", "budget_fraction", "test", "phase", "design", "truth",
               "goal_diff", "games", "mark", "stopped", "note"});
  for (const LandscapeResult& r : results) {
    const Landscape landscape = DrawLandscape(plan.seed, r.index, plan.landscape);
    for (const Row& row : r.rows) {
      for (const TestRecord& t : row.outcome.records) {
        table.Add({std::to_string(r.index), row.algorithm, Shortest(row.fraction),
                   std::to_string(t.index), std::to_string(t.phase), t.design.ToString(),
                   Shortest(landscape.Truth(t.design)), Shortest(t.fitness.goal_diff),
                   std::to_string(t.fitness.games), t.mark, t.stopped, t.note});
      }
    }
  }
  return table;
}

std::string Verdict(bool holds) {
  return holds ? "holds" : "missed";
}

// docs/benchmarks.md "The game budget": what a budget buys, against paper DCA at B and exact
// DCA, and how often the answer is worse than the start.
std::vector<std::string> BudgetTargets(const Cells& cells,
                                       const std::vector<LandscapeResult>& results,
                                       double paper_median) {
  std::vector<std::string> lines;
  if (cells.contains({"budgeted", 0.2})) {
    const double median = Quantile(cells.at({"budgeted", 0.2}).shares, 0.5);
    lines.push_back("target " + Verdict(median >= paper_median) +
                    ": budgeted DCA at 0.2 B has at least paper DCA's median share at B (" +
                    Fixed(median, 3) + " vs " + Fixed(paper_median, 3) + ")");
  }
  if (cells.contains({"budgeted", 1.0})) {
    const Cell& cell = cells.at({"budgeted", 1.0});
    const double median = Quantile(cell.shares, 0.5);
    const double q1 = Quantile(cell.shares, 0.25);
    lines.push_back("target " + Verdict(median >= 0.95) +
                    ": budgeted DCA at B has a median share of at least 0.95 (" + Fixed(median, 3) +
                    ")");
    if (cells.contains({"exact", 1.0})) {
      const double exact = Quantile(cells.at({"exact", 1.0}).shares, 0.5);
      lines.push_back("target " + Verdict(median >= 0.97 * exact) +
                      ": budgeted DCA at B has at least 0.97 of exact DCA's median share (" +
                      Fixed(median, 3) + " vs 0.97 x " + Fixed(exact, 3) + ")");
    }
    lines.push_back("target " + Verdict(q1 >= 0.85) +
                    ": budgeted DCA at B has a lower quartile of at least 0.85 (" + Fixed(q1, 3) +
                    ")");
  }
  int runs = 0, worse = 0;
  double worst = 0.0;  // the largest loss of true fitness against the start
  for (const LandscapeResult& r : results) {
    for (const Row& row : r.rows) {
      if (row.algorithm != "budgeted") {
        continue;
      }
      ++runs;
      const double loss = r.truth_initial - row.truth;
      if (loss > 0.0) {
        ++worse;
        worst = std::max(worst, loss);
      }
    }
  }
  if (runs > 0) {
    const bool holds = worse <= 0.01 * runs && worst <= 0.05;
    lines.push_back("target " + Verdict(holds) + ": budgeted DCA ends worse than its start in " +
                    std::to_string(worse) + " of " + std::to_string(runs) +
                    " runs (at most 1%), by at most " + Fixed(worst, 4) +
                    " goals per game (at most 0.05)");
  }
  return lines;
}

// Why a median share missed `floor`: the choice among the tests played, if their best would have
// met it, or the proposals as well.
std::string WhyMissed(const Cell& cell, double floor) {
  const double best_played = Quantile(cell.best_played, 0.5);
  return "; the best tests played have a median share of " + Fixed(best_played, 3) +
         (best_played >= floor ? ": the choice among them missed it"
                               : ": the proposals fell short as well as the choice");
}

// Issue 27's targets for the model-guided DCA (docs/benchmarks.md "The model-guided search"):
// at 0.2 B at least paper DCA at B, and 0.90 where that reaches 0.80; at B a median of 0.97 and
// a lower quartile of 0.90 where exact DCA reaches 0.97; below the start in at most 1% of runs,
// never by more than 0.01; never a lower median than budgeted DCA at the same budget.
std::vector<std::string> ModelTargets(const Cells& cells,
                                      const std::vector<LandscapeResult>& results,
                                      double paper_median) {
  std::vector<std::string> lines;
  if (cells.contains({"model", 0.2})) {
    const Cell& cell = cells.at({"model", 0.2});
    const double median = Quantile(cell.shares, 0.5);
    const double floor = paper_median >= 0.80 ? std::max(paper_median, 0.90) : paper_median;
    lines.push_back("target " + Verdict(median >= floor) +
                    ": model-guided DCA at 0.2 B has a median share of at least " +
                    Fixed(floor, 3) + " (paper DCA's at B" +
                    (paper_median >= 0.80 ? ", and 0.90 as that reaches 0.80" : "") +
                    "): " + Fixed(median, 3) + (median >= floor ? "" : WhyMissed(cell, floor)));
  }
  if (cells.contains({"model", 1.0}) && cells.contains({"exact", 1.0})) {
    const double exact = Quantile(cells.at({"exact", 1.0}).shares, 0.5);
    const Cell& cell = cells.at({"model", 1.0});
    const double median = Quantile(cell.shares, 0.5), q1 = Quantile(cell.shares, 0.25);
    if (exact >= 0.97) {
      lines.push_back("target " + Verdict(median >= 0.97 && q1 >= 0.90) +
                      ": model-guided DCA at B has a median share of at least 0.97 (" +
                      Fixed(median, 3) + ") and a lower quartile of at least 0.90 (" +
                      Fixed(q1, 3) + ")" +
                      (median >= 0.97 && q1 >= 0.90 ? "" : WhyMissed(cell, 0.97)));
    } else {
      lines.push_back("target not applicable: exact DCA's median " + Fixed(exact, 3) +
                      " is below 0.97, so model-guided DCA at B has none (" + Fixed(median, 3) +
                      ")");
    }
  }
  for (const auto& [key, cell] : cells) {
    if (key.first != "model" || !cells.contains({"budgeted", key.second})) {
      continue;
    }
    const double model = Quantile(cell.shares, 0.5);
    const double budgeted = Quantile(cells.at({"budgeted", key.second}).shares, 0.5);
    lines.push_back("target " + Verdict(model >= budgeted) + ": model-guided DCA at " +
                    Fixed(key.second, 2) + " B has at least budgeted DCA's median share (" +
                    Fixed(model, 3) + " vs " + Fixed(budgeted, 3) + ")");
  }
  int runs = 0, worse = 0;
  double worst = 0.0;
  for (const LandscapeResult& r : results) {
    for (const Row& row : r.rows) {
      if (row.algorithm == "model") {
        ++runs;
        const double loss = r.truth_initial - row.truth;
        worse += loss > 0.0;
        worst = std::max(worst, loss);
      }
    }
  }
  if (runs > 0) {
    lines.push_back("target " + Verdict(worse <= 0.01 * runs && worst <= 0.01) +
                    ": model-guided DCA ends worse than its start in " + std::to_string(worse) +
                    " of " + std::to_string(runs) + " runs (at most 1%), by at most " +
                    Fixed(worst, 4) + " goals per game (at most 0.01)");
  }
  return lines;
}

int Main(int argc, char** argv) {
  CLI::App app{"dca-bench-search: games against share of the possible improvement, per search"};
  int landscapes = 20, threads = 1, efficient_tests = 30;
  std::string budgets = "0.05,0.1,0.2,0.5,1.0", algorithms, efficient_search, csv, json_file;
  Plan plan;
  bool quick = false;
  app.add_option("--landscapes", landscapes, "landscapes to draw (default 20)");
  app.add_option("--seed", plan.seed, "seed of the landscapes (default 1)");
  std::string family = "mixed";
  app.add_option("--family", family,
                 "landscape family (default mixed): mixed, neighbours, groups, deceptive, "
                 "one-opponent, many-opponents, low-scoring; from a game program: triples, "
                 "saturating, weakest-line, intransitive");
  plan.landscape.program = DCA_LANDSCAPE_GAME_BINARY;
  app.add_option("--landscape-program", plan.landscape.program,
                 "dca-bench-landscape-game, for the families from a program");
  app.add_option("--elements", plan.landscape.elements,
                 "design elements per landscape, 2..elements+1 (default 10: the paper's)");
  app.add_option("--budgets", budgets,
                 "fractions of paper DCA's games to run every algorithm at (1 always added)");
  app.add_option("--algorithms", algorithms,
                 "comma list of paper, exact, efficient, budgeted, model, hill, annealing, random "
                 "(default: all this build can configure)");
  app.add_option("--efficient-tests", efficient_tests,
                 "phase-2 tests of the efficient DCA (default 30; the paper has 10)");
  app.add_option("--efficient-search", efficient_search,
                 "JSON merged over the paper's search section for the efficient DCA (default: "
                 "sequential stages of 30, alpha = beta = 0.05, indifference 0.15)");
  std::string budgeted_search;
  app.add_option("--budgeted-search", budgeted_search,
                 "JSON merged over the efficient DCA's section for the budgeted DCA");
  app.add_option("--threads", threads, "landscapes run in parallel (default 1)");
  app.add_flag("--quick", quick, "a smoke run: 6 landscapes of 8 elements, budgets 0.1,0.2,1");
  app.add_option("--csv", csv, "write the per-landscape rows as CSV here");
  app.add_option("--json", json_file, "write everything as JSON here");
  std::string decisions_csv, tests_csv;
  app.add_option("--tests", tests_csv, "write every test of every run as CSV here, with the truth");
  app.add_option("--decisions", decisions_csv,
                 "write every sequential decision of every run as CSV here, with the truth");
  CLI11_PARSE(app, argc, argv);

  spdlog::set_level(spdlog::level::warn);  // the evaluator's progress lines are noise here
  if (quick) {
    landscapes = app.count("--landscapes") ? landscapes : 6;
    plan.landscape.elements = app.count("--elements") ? plan.landscape.elements : 8;
    budgets = app.count("--budgets") ? budgets : "0.1,0.2";
  }
  if (landscapes < 1 || threads < 1 || efficient_tests < 1 || plan.landscape.elements < 2 ||
      plan.landscape.elements > 12) {
    throw std::invalid_argument(
        "need --landscapes, --threads, --efficient-tests >= 1 and "
        "--elements within 2..12");
  }
  plan.landscape.search = PaperSearch();
  plan.landscape.family = FamilyOf(family);
  plan.fractions = ParseFractions(budgets);
  plan.efficient_search = EfficientSearch(efficient_tests);
  if (!efficient_search.empty()) {
    plan.efficient_search.merge_patch(json::parse(efficient_search));
  }
  plan.algorithms = ChooseAlgorithms(algorithms);
  plan.budgeted_search = budgeted_search.empty() ? json::object() : json::parse(budgeted_search);

  const json machine = MachineFacts();
  std::cerr << "machine: " << machine.dump() << "\n";
  const Clock::time_point start = Clock::now();
  const std::vector<LandscapeResult> results = RunAll(plan, landscapes, threads);
  const double seconds = Seconds(Clock::now() - start);
  const Cells cells = Collect(results);

  std::vector<double> paper_budgets;
  for (const LandscapeResult& r : results) {
    paper_budgets.push_back(static_cast<double>(r.paper_games));
  }
  // Exact DCA's median share: the ceiling of the search's moves, every median's yardstick.
  // 0 when exact DCA was not run.
  const double exact_median =
      cells.contains({"exact", 1.0}) ? Quantile(cells.at({"exact", 1.0}).shares, 0.5) : 0.0;
  Table summary({"algorithm", "budget", "games_median", "share_q1", "share_median", "share_q3",
                 "of_exact", "optimum_found", "best_played_median"});
  for (const std::string& key : plan.algorithms) {
    for (double fraction : plan.fractions) {
      const Cell& cell = cells.at({key, fraction});
      const double median = Quantile(cell.shares, 0.5);
      summary.Add({LabelOf(key), Fixed(fraction, 2), Fixed(Quantile(cell.games, 0.5), 0),
                   Fixed(Quantile(cell.shares, 0.25), 3), Fixed(median, 3),
                   Fixed(Quantile(cell.shares, 0.75), 3),
                   exact_median > 0.0 ? Fixed(median / exact_median, 3) : "",
                   std::to_string(cell.optimal) + "/" + std::to_string(landscapes),
                   Fixed(Quantile(cell.best_played, 0.5), 3)});
    }
  }

  // The reference: paper DCA's median share at its own budget.
  const double reference = Quantile(cells.at({"paper", 1.0}).shares, 0.5);
  Table reach({"algorithm", "smallest_budget", "games_median", "share_median"});
  std::map<std::string, double> smallest;
  for (const std::string& key : plan.algorithms) {
    for (double fraction : plan.fractions) {
      const Cell& cell = cells.at({key, fraction});
      if (Quantile(cell.shares, 0.5) >= reference) {
        smallest[key] = fraction;
        reach.Add({LabelOf(key), Fixed(fraction, 2), Fixed(Quantile(cell.games, 0.5), 0),
                   Fixed(Quantile(cell.shares, 0.5), 3)});
        break;
      }
    }
    if (!smallest.contains(key)) {
      reach.Add({LabelOf(key), "not reached", "", ""});
    }
  }

  std::cout << landscapes << " landscapes of " << plan.landscape.elements << " elements, family "
            << family
            << (FromProgram(plan.landscape.family)
                    ? " (games and truth from the game program " + plan.landscape.program + ")"
                    : std::string(" (the built-in surrogate)"))
            << ", seed " << plan.seed << "; paper DCA's budget B: median "
            << Fixed(Quantile(paper_budgets, 0.5), 0) << " games (" << Fixed(seconds, 1)
            << " s)\n\n"
            << "Share of the possible improvement by algorithm and budget (fraction of B), "
               "quartiles over landscapes:\n"
            << summary.Text() << "\nSmallest budget reaching paper DCA's median share ("
            << Fixed(reference, 3) << "):\n"
            << reach.Text() << "\n";
  std::vector<std::string> targets;
  if (cells.contains({"efficient", 1.0})) {
    const bool cheap = smallest.contains("efficient") && smallest["efficient"] <= 0.2 + 1e-12;
    const double at_paper = Quantile(cells.at({"efficient", 1.0}).shares, 0.5);
    const bool better = at_paper > reference;
    targets.push_back(
        std::string("target ") + (cheap && better ? "holds" : "missed") +
        ": efficient DCA reaches paper DCA's median share with <= 20% of its games: " +
        (cheap ? "yes" : "no") + "; at the paper budget a higher median share (" +
        Fixed(at_paper, 3) + " vs " + Fixed(reference, 3) + "): " + (better ? "yes" : "no"));
  }
  for (const std::string& line : BudgetTargets(cells, results, reference)) {
    targets.push_back(line);
  }
  for (const std::string& line : ModelTargets(cells, results, reference)) {
    targets.push_back(line);
  }
  if (targets.empty()) {
    targets.push_back("targets not measured: neither efficient nor budgeted DCA at B was run");
  }
  std::string target;
  for (const std::string& line : targets) {
    target += (target.empty() ? "" : "\n") + line;
  }
  std::cout << target << "\n";

  Table rows({"landscape",
              "algorithm",
              "budget_fraction",
              "budget_games",
              "games",
              "tests",
              "exhausted",
              "found",
              "truth_found",
              "truth_initial",
              "truth_optimum",
              "share",
              "optimal",
              "paper_games",
              "opponents",
              "interactions",
              "max_coupling_ratio",
              "additive_share",
              "share_phase1",
              "share_best_played"});
  for (const LandscapeResult& r : results) {
    for (const Row& row : r.rows) {
      rows.Add({std::to_string(r.index),
                row.algorithm,
                Shortest(row.fraction),
                std::to_string(row.budget),
                std::to_string(row.outcome.games),
                std::to_string(row.outcome.tests),
                row.outcome.exhausted ? "1" : "0",
                row.outcome.found.ToString(),
                Shortest(row.truth),
                Shortest(r.truth_initial),
                Shortest(r.truth_optimum),
                Shortest(row.share),
                row.optimal ? "1" : "0",
                std::to_string(r.paper_games),
                std::to_string(r.opponents),
                std::to_string(r.interactions),
                Shortest(r.max_coupling_ratio),
                Shortest(r.additive_share),
                Shortest(row.share_phase1),
                Shortest(row.share_best_played)});
    }
  }
  WriteIfAsked(csv, rows.Csv());
  WriteIfAsked(decisions_csv, DecisionRows(plan, results).Csv());
  WriteIfAsked(tests_csv, TestRows(plan, results).Csv());
  if (!json_file.empty()) {
    json landscape_list = json::array();
    for (const LandscapeResult& r : results) {
      landscape_list.push_back({{"index", r.index},
                                {"opponents", r.opponents},
                                {"interactions", r.interactions},
                                {"max_coupling_ratio", r.max_coupling_ratio},
                                {"additive_share", r.additive_share},
                                {"initial", r.initial},
                                {"optimum", r.optimum},
                                {"truth_initial", r.truth_initial},
                                {"truth_optimum", r.truth_optimum},
                                {"paper_games", r.paper_games},
                                {"draw_seconds", r.draw_seconds},
                                {"seconds", r.seconds}});
    }
    const json out = {{"machine", machine},
                      {"seed", plan.seed},
                      {"family", family},
                      {"from_program", FromProgram(plan.landscape.family)},
                      {"elements", plan.landscape.elements},
                      {"fractions", plan.fractions},
                      {"algorithms", plan.algorithms},
                      {"paper_search", plan.landscape.search},
                      {"efficient_search", plan.efficient_search},
                      {"seconds", seconds},
                      {"reference_share", reference},
                      {"target", target},
                      {"landscapes", landscape_list},
                      {"summary", summary.Json()},
                      {"reach", reach.Json()},
                      {"rows", rows.Json()}};
    WriteJsonIfAsked(json_file, out);
  }
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
