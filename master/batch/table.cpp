#include "master/batch/table.h"

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "master/query/text.h"

namespace dca {
namespace {

using Json = nlohmann::ordered_json;

std::string GoalDiffCell(const OpponentResult& r) {
  return r.games() == 0 ? ""
                        : Fixed(r.goal_diff.mean(), 5) + " ± " + Fixed(r.goal_diff.std_error(), 5);
}

std::string FitnessCell(const std::optional<Fitness>& f) {
  return f ? Fixed(f->goal_diff, 5) + " ± " + Fixed(f->std_error, 5) : "";
}

std::string Mean(const RunningStats& stats, int decimals) {
  return stats.count() == 0 ? "" : Fixed(stats.mean(), decimals);
}

std::string ExactMean(const RunningStats& stats) {
  return stats.count() == 0 ? "" : Shortest(stats.mean());
}

std::string ExactStdError(const RunningStats& stats) {
  return stats.count() == 0 ? "" : Shortest(stats.std_error());
}

Json NumberOrNull(const RunningStats& stats, bool std_error) {
  if (stats.count() == 0) {
    return nullptr;
  }
  return std_error ? stats.std_error() : stats.mean();
}

std::string Table(const BatchTable& t) {
  std::vector<Column> columns = {{"variant", false}, {"design", false}};
  for (const std::string& o : t.opponents) {
    columns.push_back({o, true});
  }
  columns.push_back({"fitness", true});
  std::vector<std::vector<std::string>> rows;
  for (const BatchRow& r : t.rows) {
    std::vector<std::string> row = {r.variant, r.design.ToString()};
    for (const OpponentResult& cell : r.cells) {
      row.push_back(GoalDiffCell(cell));
    }
    row.push_back(FitnessCell(r.fitness));
    rows.push_back(std::move(row));
  }
  std::string out = AlignedTable(columns, rows);

  const std::vector<Column> detail = {{"variant", false}, {"opponent", false}, {"weight", true},
                                      {"games", true},    {"goal_diff", true}, {"std_error", true},
                                      {"wins", true},     {"draws", true},     {"losses", true},
                                      {"points", true}};
  std::vector<std::vector<std::string>> lines;
  for (const BatchRow& r : t.rows) {
    for (size_t o = 0; o < r.cells.size(); ++o) {
      const OpponentResult& c = r.cells[o];
      lines.push_back({r.variant, t.opponents[o], Shortest(t.weights[o]), std::to_string(c.games()),
                       Mean(c.goal_diff, 5), c.games() ? Fixed(c.goal_diff.std_error(), 5) : "",
                       std::to_string(c.wins), std::to_string(c.draws), std::to_string(c.losses),
                       Mean(c.points, 3)});
    }
  }
  return out + "\n" + AlignedTable(detail, lines);
}

std::string Csv(const BatchTable& t) {
  std::string csv = CsvLine({"variant", "test", "design", "opponent", "weight", "games",
                             "goal_diff", "std_error", "wins", "draws", "losses", "points",
                             "fitness", "fitness_std_error", "fitness_points"});
  for (const BatchRow& r : t.rows) {
    for (size_t o = 0; o < r.cells.size(); ++o) {
      const OpponentResult& c = r.cells[o];
      csv += CsvLine({r.variant, std::to_string(r.test), r.design.ToString(), t.opponents[o],
                      Shortest(t.weights[o]), std::to_string(c.games()), ExactMean(c.goal_diff),
                      ExactStdError(c.goal_diff), std::to_string(c.wins), std::to_string(c.draws),
                      std::to_string(c.losses), ExactMean(c.points),
                      r.fitness ? Shortest(r.fitness->goal_diff) : "",
                      r.fitness ? Shortest(r.fitness->std_error) : "",
                      r.fitness ? Shortest(r.fitness->points) : ""});
    }
  }
  return csv;
}

std::string JsonText(const BatchTable& t) {
  Json array = Json::array();
  for (const BatchRow& r : t.rows) {
    Json row;
    row["variant"] = r.variant;
    row["test"] = r.test;
    row["design"] = r.design.order();
    if (r.fitness) {
      row["fitness"] = {{"goal_diff", r.fitness->goal_diff},
                        {"std_error", r.fitness->std_error},
                        {"points", r.fitness->points},
                        {"games", r.fitness->games}};
    } else {
      row["fitness"] = nullptr;
    }
    Json cells = Json::array();
    for (size_t o = 0; o < r.cells.size(); ++o) {
      const OpponentResult& c = r.cells[o];
      cells.push_back({{"opponent", t.opponents[o]},
                       {"weight", t.weights[o]},
                       {"games", c.games()},
                       {"goal_diff", NumberOrNull(c.goal_diff, false)},
                       {"std_error", NumberOrNull(c.goal_diff, true)},
                       {"wins", c.wins},
                       {"draws", c.draws},
                       {"losses", c.losses},
                       {"points", NumberOrNull(c.points, false)}});
    }
    row["opponents"] = std::move(cells);
    array.push_back(std::move(row));
  }
  return JsonLines(array);
}

std::string Markdown(const BatchTable& t) {
  std::vector<std::string> header = {"Version"};
  std::string rule = "|:---|";
  for (const std::string& o : t.opponents) {
    header.push_back(o + " Goal diff.");
    header.push_back(o + " Std. error");
    rule += "---:|---:|";
  }
  header.push_back("Fitness");
  header.push_back("Std. error");
  rule += "---:|---:|\n";
  std::string md = MarkdownLine(header) + rule;
  for (const BatchRow& r : t.rows) {
    std::vector<std::string> line = {r.variant};
    for (const OpponentResult& c : r.cells) {
      line.push_back(Mean(c.goal_diff, 5));
      line.push_back(c.games() ? Fixed(c.goal_diff.std_error(), 5) : "");
    }
    line.push_back(r.fitness ? Fixed(r.fitness->goal_diff, 5) : "");
    line.push_back(r.fitness ? Fixed(r.fitness->std_error, 5) : "");
    md += MarkdownLine(line);
  }
  md +=
      "\n| Version | Opponent | Weight | Games | W | D | L | Points |\n"
      "|:---|:---|---:|---:|---:|---:|---:|---:|\n";
  for (const BatchRow& r : t.rows) {
    for (size_t o = 0; o < r.cells.size(); ++o) {
      const OpponentResult& c = r.cells[o];
      md += MarkdownLine({r.variant, t.opponents[o], Shortest(t.weights[o]),
                          std::to_string(c.games()), std::to_string(c.wins),
                          std::to_string(c.draws), std::to_string(c.losses), Mean(c.points, 3)});
    }
  }
  return md;
}

}  // namespace

BatchTable ReadBatchTable(const RunStore& store) {
  BatchTable table;
  store.ReadConsistently([&] {
    const std::optional<nlohmann::json> kind = store.Info("kind");
    const std::optional<nlohmann::json> stored = store.StoredConfig();
    if (!stored || !kind || *kind != "evaluate") {
      throw StoreError(store.path().string() + ": holds no batch evaluation (dca-master evaluate)");
    }
    const Config config = ParseConfig(*stored, ".");
    const EvaluateConfig evaluate = EvaluateOrDefault(config);
    table.run = config.name;
    table.games = evaluate.games;
    table.weights = config.OpponentWeights();
    for (const OpponentConfig& o : config.opponents) {
      table.opponents.push_back(o.name);
    }
    for (size_t v = 0; v < evaluate.variants.size(); ++v) {
      BatchRow row;
      row.variant = evaluate.variants[v].name;
      row.test = static_cast<int>(v);
      row.design = evaluate.variants[v].design;
      row.cells.assign(table.opponents.size(), OpponentResult{});
      JobFilter filter;
      filter.test = static_cast<int64_t>(v);
      filter.state = "done";
      store.ForEachJob(filter, [&](const JobRecord& job) {
        row.cells.at(job.match.opponent)
            .AddGame(job.outcome->goals_for, job.outcome->goals_against);
      });
      try {
        row.fitness = PoolFitness(row.cells, table.weights);
      } catch (const std::invalid_argument&) {
        // An opponent with weight > 0 has no game yet: no fitness to show.
      }
      table.rows.push_back(std::move(row));
    }
  });
  return table;
}

std::string FormatBatchTable(const BatchTable& table, Format format) {
  switch (format) {
    case Format::kTable:
      return Table(table);
    case Format::kCsv:
      return Csv(table);
    case Format::kJson:
      return JsonText(table);
    case Format::kMarkdown:
      return Markdown(table);
    default:
      throw std::invalid_argument("the batch table has no " + std::string(FormatName(format)) +
                                  " format");
  }
}

}  // namespace dca
