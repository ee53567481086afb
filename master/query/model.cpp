#include "master/query/model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "common/config.h"
#include "common/statistics.h"
#include "master/query/text.h"

namespace dca {

namespace {

// The forecasts refit the model on every prefix of the tests; a run of thousands of tests is
// forecast at this many of them, evenly spread.
constexpr int kMostForecasts = 60;

// Each test's scores by game index, from its done jobs: sum_o w_o (goals_for - goals_against)
// / sum_o w_o over the opponents of positive weight `weights`, up to the games it counted, and only
// as far as every game index has all of them.
std::vector<ModelTest> StoredGames(const RunStore& store, const std::vector<double>& weights,
                                   const std::vector<TestRecord>& tests) {
  const int opponents = static_cast<int>(weights.size());
  double total_weight = 0.0;
  int positive = 0;
  for (double w : weights) {
    total_weight += std::max(w, 0.0);
    positive += w > 0.0;
  }
  struct Partial {
    std::vector<double> sum;
    std::vector<int> seen;
  };
  std::map<int64_t, Partial> partial;
  // The done games' goal differences, as the outlier check reads them: no attempt is joined.
  for (const WorkerGames::Game& game : store.LoadWorkerGames().games) {
    if (game.test >= static_cast<int64_t>(tests.size()) || game.opponent >= opponents ||
        weights[game.opponent] <= 0.0) {
      continue;
    }
    const int64_t counted = tests[game.test].fitness.games / std::max(opponents, 1);
    if (game.game >= counted) {
      continue;  // played (speculatively) but never pooled into the test
    }
    Partial& p = partial[game.test];
    if (p.sum.size() <= static_cast<size_t>(game.game)) {
      p.sum.resize(game.game + 1, 0.0);
      p.seen.resize(game.game + 1, 0);
    }
    p.sum[game.game] += weights[game.opponent] * game.goal_diff;
    ++p.seen[game.game];
  }
  std::vector<ModelTest> games;
  for (const TestRecord& test : tests) {
    ModelTest t{test.design, {}};
    if (auto it = partial.find(test.index); it != partial.end()) {
      for (size_t g = 0; g < it->second.sum.size() && it->second.seen[g] == positive; ++g) {
        t.scores.push_back(it->second.sum[g] / total_weight);
      }
    }
    games.push_back(std::move(t));
  }
  return games;
}

double PairedMean(const ModelTest& a, const ModelTest& b, double* std_error) {
  RunningStats differences;
  for (size_t g = 0; g < std::min(a.scores.size(), b.scores.size()); ++g) {
    differences.Add(a.scores[g] - b.scores[g]);
  }
  *std_error = differences.std_error();
  return differences.mean();
}

}  // namespace

bool RunModel::Forecast::within() const {
  return std::abs(measured - predicted) <= 2.0 * std_error;
}

double RunModel::ShareForecastWithin() const {
  if (forecasts.empty()) {
    return 0.0;
  }
  const auto within = std::count_if(forecasts.begin(), forecasts.end(),
                                    [](const Forecast& f) { return f.within(); });
  return static_cast<double>(within) / static_cast<double>(forecasts.size());
}

std::vector<Format> ModelFormats() {
  return {Format::kTable, Format::kCsv, Format::kJson};
}

RunModel ReadRunModel(const RunStore& store, bool forecasts) {
  RunModel out;
  Config config;
  store.ReadConsistently([&] {
    const std::optional<nlohmann::json> stored = store.StoredConfig();
    if (!stored) {
      throw std::runtime_error("the database holds no run (no config is stored)");
    }
    const std::optional<nlohmann::json> kind = store.Info("kind");
    if (kind && kind->is_string() && kind->get<std::string>() != "search") {
      throw std::runtime_error("the database holds a " + kind->get<std::string>() +
                               ", not a search: the model is of a search's tests");
    }
    config = ParseConfig(*stored, ".");
    out.tests = store.LoadTests();
    // Dynamic Nash weights: the latest, which every stored test's fitness is under.
    const std::vector<WeightsRecord> history = store.LoadWeights();
    out.games = StoredGames(
        store, history.empty() ? config.OpponentWeights() : history.back().weights, out.tests);
  });
  out.run = config.name;
  const bool any = std::any_of(out.games.begin(), out.games.end(),
                               [](const ModelTest& t) { return !t.scores.empty(); });
  if (out.tests.empty() || !any) {
    throw std::runtime_error(
        out.tests.empty() ? "the run has no tests yet"
                          : "the run keeps no games (a run played --in-process stores only each "
                            "test's summary); play it with workers, e.g. --local-workers 1, to "
                            "fit a model of it");
  }
  out.model = FitnessModel::Fit(out.games, config.elements);
  if (const TestRecord* answer = BestOfLatestPhase(out.tests)) {
    out.answer = answer->index;
  }
  const DesignPoint best = out.model.Best();
  out.best_over_initial = out.model.Difference(best, out.tests.front().design);
  out.best_over_answer = out.model.Difference(best, out.tests[out.answer].design);

  const int n = forecasts ? static_cast<int>(out.tests.size()) : 0;
  const int first = std::max(2, n / 10);
  const int step = std::max(1, (n - first) / kMostForecasts);
  for (int t = first; t < n; t += step) {
    if (out.games[t].scores.empty() || out.tests[t].design == out.tests.front().design) {
      continue;
    }
    const std::vector<ModelTest> before(out.games.begin(), out.games.begin() + t);
    const FitnessModel earlier = FitnessModel::Fit(before, config.elements);
    if (!earlier.identified()) {
      continue;
    }
    RunModel::Forecast forecast;
    forecast.test = t;
    double measured_error = 0.0;
    forecast.measured = PairedMean(out.games[t], out.games.front(), &measured_error);
    const Estimate predicted = earlier.Difference(out.tests[t].design, out.tests.front().design);
    forecast.predicted = predicted.mean;
    forecast.std_error = std::hypot(measured_error, predicted.std_error);
    out.forecasts.push_back(forecast);
  }
  return out;
}

std::string FormatRunModel(const RunModel& m, Format format) {
  const FitnessModel& model = m.model;
  const std::vector<Element>& elements = model.elements();
  const int ranks = static_cast<int>(elements.size());
  if (format == Format::kCsv) {
    std::string out = CsvLine({"element", "rank", "effect", "std_error"});
    for (Element e : elements) {
      for (int r = 1; r <= ranks; ++r) {
        const Estimate effect = model.Effect(e, r);
        out += CsvLine({std::to_string(e), std::to_string(r), Shortest(effect.mean),
                        Shortest(effect.std_error)});
      }
    }
    return out;
  }
  const DesignPoint best = model.Best();
  if (format == Format::kJson) {
    nlohmann::ordered_json json;
    json["run"] = m.run;
    json["tests"] = m.tests.size();
    json["games"] = model.games();
    json["identified"] = model.identified();
    json["residual_sd"] = model.residual_sd();
    json["share_within_two_errors"] = model.ShareWithinTwoErrors();
    json["effects"] = nlohmann::ordered_json::array();
    for (Element e : elements) {
      for (int r = 1; r <= ranks; ++r) {
        const Estimate effect = model.Effect(e, r);
        json["effects"].push_back({{"element", e},
                                   {"rank", r},
                                   {"effect", effect.mean},
                                   {"std_error", effect.std_error}});
      }
    }
    json["best"] = {
        {"design", best.order()},
        {"over_initial",
         {{"mean", m.best_over_initial.mean}, {"std_error", m.best_over_initial.std_error}}},
        {"over_answer",
         {{"mean", m.best_over_answer.mean}, {"std_error", m.best_over_answer.std_error}}},
        {"answer_test", m.answer}};
    json["forecasts"] = nlohmann::ordered_json::array();
    for (const RunModel::Forecast& f : m.forecasts) {
      json["forecasts"].push_back({{"test", f.test},
                                   {"measured", f.measured},
                                   {"predicted", f.predicted},
                                   {"std_error", f.std_error},
                                   {"within", f.within()}});
    }
    json["share_forecast_within"] = m.ShareForecastWithin();
    // Infinite standard errors of an unidentified model are not JSON numbers: null.
    std::string text = json.dump();
    return text + "\n";
  }
  if (format != Format::kTable) {
    throw std::invalid_argument("FormatRunModel: unsupported format");
  }
  std::ostringstream out;
  out << "Fitness model of run " << m.run << ": f(d) = sum_r v_r u_{d[r]}, game indices as blocks\n"
      << m.tests.size() << " tests, " << model.games() << " game indices fitted";
  if (!model.identified()) {
    out << "; too few shared game indices to identify the model\n";
    return out.str();
  }
  out << fmt::format(", residual sd {:.3f} goals per game\n", model.residual_sd());
  out << fmt::format("tests within two standard errors of the fit: {:.0f}%\n",
                     100.0 * model.ShareWithinTwoErrors());
  if (!m.forecasts.empty()) {
    out << fmt::format(
        "tests within two standard errors of the prediction made before they were played: "
        "{:.0f}% of {}\n",
        100.0 * m.ShareForecastWithin(), m.forecasts.size());
  }
  out << "\nEffects of element x rank (goals per game, centred; standard error below):\n";
  std::vector<Column> columns = {{"element", true}};
  for (int r = 1; r <= ranks; ++r) {
    columns.push_back({"rank " + std::to_string(r), true});
  }
  std::vector<std::vector<std::string>> rows;
  for (Element e : elements) {
    std::vector<std::string> values = {std::to_string(e)}, errors = {""};
    for (int r = 1; r <= ranks; ++r) {
      const Estimate effect = model.Effect(e, r);
      values.push_back(fmt::format("{:+.3f}", effect.mean));
      errors.push_back(fmt::format("({:.3f})", effect.std_error));
    }
    rows.push_back(values);
    rows.push_back(errors);
  }
  out << AlignedTable(columns, rows);
  out << "\nThe model's best design point: " << best.ToString() << "\n"
      << fmt::format("  predicted {:+.4f} (se {:.4f}) over test 0, the initial design point\n",
                     m.best_over_initial.mean, m.best_over_initial.std_error)
      << fmt::format("  predicted {:+.4f} (se {:.4f}) over test {}, the run's answer\n",
                     m.best_over_answer.mean, m.best_over_answer.std_error, m.answer);
  return out.str();
}

}  // namespace dca
