#include "master/query/formats.h"

#include <algorithm>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

#include "master/query/text.h"

namespace dca {
namespace {

constexpr Format kAllFormats[] = {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown,
                                  Format::kDot};

std::string RhoLess(const Constraint& c) {
  return "rho(" + std::to_string(c.before) + ") < rho(" + std::to_string(c.after) + ")";
}

nlohmann::ordered_json OptionalNumber(const std::optional<double>& value) {
  return value ? nlohmann::ordered_json(*value) : nlohmann::ordered_json(nullptr);
}

// Whether any test was played in stages: only then do the tables a person reads show why each
// stopped, so a paper-faithful run's tables keep the paper's columns.
bool AnyStaged(const std::vector<TestRecord>& tests) {
  return std::any_of(tests.begin(), tests.end(),
                     [](const TestRecord& t) { return !t.stopped.empty(); });
}

std::string TestsTable(const std::vector<TestRecord>& tests,
                       const std::vector<WeightsRecord>& weights) {
  std::vector<Column> columns = {{"test", true},   {"phase", true},     {"assignment", false},
                                 {"games", true},  {"goal_diff", true}, {"std_error", true},
                                 {"points", true}, {"T", true},         {"P", true},
                                 {"mark", false},  {"note", false}};
  const bool staged = AnyStaged(tests);
  if (staged) {
    columns.push_back({"stopped", false});
  }
  if (!weights.empty()) {
    columns.push_back({"weights", true});
  }
  std::vector<std::vector<std::string>> rows;
  for (const TestRecord& t : tests) {
    rows.push_back({std::to_string(t.index), std::to_string(t.phase), t.design.ToString(),
                    std::to_string(t.fitness.games), Fixed(t.fitness.goal_diff, 5),
                    Fixed(t.fitness.std_error, 5), Fixed(t.fitness.points, 3),
                    Fixed(t.temperature, 2), Fixed(t.acceptance, 5), t.mark, t.note});
    if (staged) {
      rows.back().push_back(t.stopped);
    }
    if (!weights.empty()) {
      rows.back().push_back(std::to_string(WeightsOfTest(weights, t.index)));
    }
  }
  return AlignedTable(columns, rows);
}

std::string TestsCsv(const std::vector<TestRecord>& tests,
                     const std::vector<WeightsRecord>& weights) {
  std::vector<std::string> header = {"test",       "phase",     "assignment", "games",
                                     "goal_diff",  "std_error", "points",     "temperature",
                                     "acceptance", "mark",      "note",       "stopped"};
  if (!weights.empty()) {
    header.push_back("weights");
  }
  std::string csv = CsvLine(header);
  for (const TestRecord& t : tests) {
    std::vector<std::string> fields = {std::to_string(t.index),
                                       std::to_string(t.phase),
                                       t.design.ToString(),
                                       std::to_string(t.fitness.games),
                                       Shortest(t.fitness.goal_diff),
                                       Shortest(t.fitness.std_error),
                                       Shortest(t.fitness.points),
                                       Shortest(t.temperature),
                                       Shortest(t.acceptance),
                                       t.mark,
                                       t.note,
                                       t.stopped};
    if (!weights.empty()) {
      fields.push_back(std::to_string(WeightsOfTest(weights, t.index)));
    }
    csv += CsvLine(fields);
  }
  return csv;
}

std::string TestsJson(const std::vector<TestRecord>& tests,
                      const std::vector<WeightsRecord>& weights) {
  nlohmann::ordered_json array = nlohmann::ordered_json::array();
  for (const TestRecord& t : tests) {
    nlohmann::ordered_json object;
    object["test"] = t.index;
    object["phase"] = t.phase;
    object["assignment"] = t.design.order();
    object["games"] = t.fitness.games;
    object["goal_diff"] = t.fitness.goal_diff;
    object["std_error"] = t.fitness.std_error;
    object["points"] = t.fitness.points;
    object["temperature"] = OptionalNumber(t.temperature);
    object["acceptance"] = OptionalNumber(t.acceptance);
    object["mark"] = t.mark;
    object["note"] = t.note;
    object["stopped"] = t.stopped;
    if (!weights.empty()) {
      object["weights"] = WeightsOfTest(weights, t.index);
    }
    array.push_back(std::move(object));
  }
  return JsonLines(array);
}

std::string TestsMarkdown(const std::vector<TestRecord>& tests,
                          const std::vector<WeightsRecord>& weights) {
  const bool staged = AnyStaged(tests);
  std::string header = "| Test | Assignment | Goal diff. | Std. error | Games | T | P | Mark |";
  std::string rule = "|---:|:---|---:|---:|---:|---:|---:|:---:|";
  if (staged) {
    header += " Stopped |";
    rule += ":---|";
  }
  if (!weights.empty()) {
    header += " Weights |";
    rule += "---:|";
  }
  std::string markdown = header + "\n" + rule + "\n";
  for (const TestRecord& t : tests) {
    std::vector<std::string> cells = {
        std::to_string(t.index),         t.design.ToString(),
        Fixed(t.fitness.goal_diff, 5),   Fixed(t.fitness.std_error, 5),
        std::to_string(t.fitness.games), Fixed(t.temperature, 2),
        Fixed(t.acceptance, 5),          t.mark};
    if (staged) {
      cells.push_back(t.stopped);
    }
    if (!weights.empty()) {
      cells.push_back(std::to_string(WeightsOfTest(weights, t.index)));
    }
    markdown += MarkdownLine(cells);
  }
  return markdown;
}

std::string ConstraintsTable(const std::vector<InducedConstraint>& constraints) {
  const std::vector<Column> columns = {{"#", true},     {"constraint", false}, {"better", true},
                                       {"worse", true}, {"difference", true},  {"threshold", true},
                                       {"added", false}};
  std::vector<std::vector<std::string>> rows;
  for (size_t i = 0; i < constraints.size(); ++i) {
    const InducedConstraint& c = constraints[i];
    rows.push_back({std::to_string(i + 1), RhoLess(c.constraint), std::to_string(c.test_better),
                    std::to_string(c.test_worse), Fixed(c.difference, 5), Fixed(c.threshold, 5),
                    c.added ? "yes" : "no"});
  }
  return AlignedTable(columns, rows);
}

std::string ConstraintsCsv(const std::vector<InducedConstraint>& constraints) {
  std::string csv = CsvLine({"before", "after", "test_a", "test_b", "difference", "threshold"});
  for (const InducedConstraint& c : constraints) {
    if (c.added) {
      csv += CsvLine({std::to_string(c.constraint.before), std::to_string(c.constraint.after),
                      std::to_string(c.test_better), std::to_string(c.test_worse),
                      Shortest(c.difference), Shortest(c.threshold)});
    }
  }
  return csv;
}

std::string ConstraintsJson(const std::vector<InducedConstraint>& constraints) {
  nlohmann::ordered_json array = nlohmann::ordered_json::array();
  for (const InducedConstraint& c : constraints) {
    nlohmann::ordered_json object;
    object["before"] = c.constraint.before;
    object["after"] = c.constraint.after;
    object["test_better"] = c.test_better;
    object["test_worse"] = c.test_worse;
    object["difference"] = c.difference;
    object["threshold"] = c.threshold;
    object["added"] = c.added;
    array.push_back(std::move(object));
  }
  return JsonLines(array);
}

std::string ConstraintsMarkdown(const std::vector<InducedConstraint>& constraints) {
  std::string markdown =
      "| # | Induced constraint | Better test | Worse test | Difference | Threshold |\n"
      "|---:|:---|---:|---:|---:|---:|\n";
  int number = 0;
  for (const InducedConstraint& c : constraints) {
    if (c.added) {
      markdown += MarkdownLine({std::to_string(++number), RhoLess(c.constraint),
                                std::to_string(c.test_better), std::to_string(c.test_worse),
                                Fixed(c.difference, 5), Fixed(c.threshold, 5)});
    }
  }
  return markdown;
}

using Graph = std::map<Element, std::set<Element>>;

// Depth-first search; the graphs are a handful of elements.
bool Reaches(const Graph& graph, Element from, Element to) {
  std::set<Element> seen = {from};
  std::vector<Element> stack = {from};
  while (!stack.empty()) {
    const Element node = stack.back();
    stack.pop_back();
    const auto it = graph.find(node);
    if (it == graph.end()) {
      continue;
    }
    for (Element next : it->second) {
      if (next == to) {
        return true;
      }
      if (seen.insert(next).second) {
        stack.push_back(next);
      }
    }
  }
  return false;
}

// The transitive reduction: an edge is dropped when its head is still reachable without it.
// Dropping edges one at a time, in sorted order, keeps every reachability even when
// contradicting constraints form a cycle (where the reduction is not unique), and is the
// unique reduction when they do not.
std::string ConstraintsDot(const std::vector<InducedConstraint>& constraints) {
  Graph graph;
  std::set<Element> nodes;
  for (const InducedConstraint& c : constraints) {
    if (c.added && c.constraint.before != c.constraint.after) {
      graph[c.constraint.before].insert(c.constraint.after);
      nodes.insert(c.constraint.before);
      nodes.insert(c.constraint.after);
    }
  }
  const Graph full = graph;
  std::vector<std::pair<Element, Element>> edges;
  for (const auto& [from, heads] : full) {
    for (Element to : heads) {
      edges.emplace_back(from, to);
    }
  }
  std::vector<std::pair<Element, Element>> kept;
  for (const auto& [from, to] : edges) {
    graph[from].erase(to);
    if (!Reaches(graph, from, to)) {
      graph[from].insert(to);
      kept.emplace_back(from, to);
    }
  }

  std::string dot =
      "digraph constraints {\n"
      "  // i -> j: rho(i) < rho(j), i gets the better player type\n"
      "  node [shape=circle];\n";
  for (Element node : nodes) {
    dot += "  " + std::to_string(node) + ";\n";
  }
  for (const auto& [from, to] : kept) {
    dot += "  " + std::to_string(from) + " -> " + std::to_string(to);
    // On a cycle the constraints contradict each other and no assignment satisfies them all.
    dot += Reaches(full, to, from) ? " [color=red];\n" : ";\n";
  }
  return dot + "}\n";
}

}  // namespace

std::string_view FormatName(Format format) {
  switch (format) {
    case Format::kTable:
      return "table";
    case Format::kCsv:
      return "csv";
    case Format::kJson:
      return "json";
    case Format::kMarkdown:
      return "markdown";
    case Format::kDot:
      return "dot";
  }
  return "unknown";
}

std::string TestsCaption(const nlohmann::json& effective) {
  const nlohmann::json evaluation = effective.value("evaluation", nlohmann::json::object());
  const bool crn = evaluation.value("common_random_numbers", true);
  const nlohmann::json search = effective.value("search", nlohmann::json::object());
  std::string games = "fixed, as in the paper";
  if (search.contains("sequential")) {
    const nlohmann::json& s = search["sequential"];
    games = "sequential (SPRT alpha " + Shortest(s.value("alpha", 0.0)) + ", beta " +
            Shortest(s.value("beta", 0.0)) + ", indifference " +
            Shortest(s.value("indifference", 0.0)) + "; first stage " +
            std::to_string(s.value("first_stage", 0)) + ", then " +
            std::to_string(s.value("stage", 0)) + " games per opponent)";
  }
  return "games per test: " + games + "; common random numbers: " + (crn ? "on" : "off");
}

Format ParseFormat(std::string_view text, const std::vector<Format>& allowed) {
  for (Format format : kAllFormats) {
    if (FormatName(format) == text &&
        std::find(allowed.begin(), allowed.end(), format) != allowed.end()) {
      return format;
    }
  }
  std::string names;
  for (Format format : allowed) {
    names += names.empty() ? "" : ", ";
    names += FormatName(format);
  }
  throw std::invalid_argument("--format: expected one of " + names + ", got '" + std::string(text) +
                              "'");
}

std::vector<Format> TestFormats() {
  return {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown};
}

std::vector<Format> ConstraintFormats() {
  return {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown, Format::kDot};
}

std::string FormatTests(const std::vector<TestRecord>& tests, Format format,
                        const std::vector<WeightsRecord>& weights) {
  switch (format) {
    case Format::kTable:
      return TestsTable(tests, weights);
    case Format::kCsv:
      return TestsCsv(tests, weights);
    case Format::kJson:
      return TestsJson(tests, weights);
    case Format::kMarkdown:
      return TestsMarkdown(tests, weights);
    case Format::kDot:
      break;
  }
  throw std::invalid_argument("tests cannot be written as " + std::string(FormatName(format)));
}

std::string FormatConstraints(const std::vector<InducedConstraint>& constraints, Format format) {
  switch (format) {
    case Format::kTable:
      return ConstraintsTable(constraints);
    case Format::kCsv:
      return ConstraintsCsv(constraints);
    case Format::kJson:
      return ConstraintsJson(constraints);
    case Format::kMarkdown:
      return ConstraintsMarkdown(constraints);
    case Format::kDot:
      return ConstraintsDot(constraints);
  }
  throw std::invalid_argument("unknown format");
}

int WeightsOfTest(const std::vector<WeightsRecord>& weights, int test) {
  int number = -1;
  for (const WeightsRecord& w : weights) {
    if (w.from_test <= test) {
      number = w.number;
    }
  }
  return number;
}

std::string WeightsText(const std::vector<std::string>& opponents,
                        const std::vector<double>& weights) {
  std::string text;
  for (size_t o = 0; o < weights.size(); ++o) {
    text += (o ? ", " : "") + (o < opponents.size() ? opponents[o] : "#" + std::to_string(o)) +
            " " + Fixed(weights[o], 4);
  }
  return text;
}

std::vector<std::string> WeightsLines(const std::vector<WeightsRecord>& weights,
                                      const std::vector<std::string>& opponents) {
  std::vector<std::string> lines;
  for (const WeightsRecord& w : weights) {
    const std::string origin =
        w.best < 0 ? "the round robin alone"
                   : "from test " + std::to_string(w.best) + " (phase " + std::to_string(w.phase) +
                         (w.team_dominates ? ", the team loses to no opponent: the round robin's)"
                                           : ", team share " + Fixed(w.team_share, 3) + ")");
    lines.push_back("weights " + std::to_string(w.number) + "  " + origin + ": " +
                    WeightsText(opponents, w.weights));
  }
  return lines;
}

std::vector<std::string> WeightsByPhase(const std::vector<WeightsRecord>& weights,
                                        const std::vector<std::string>& opponents) {
  std::vector<std::string> phases;
  for (size_t first = 0, last = 0; first < weights.size(); first = ++last) {
    while (last + 1 < weights.size() && weights[last + 1].phase == weights[first].phase) {
      ++last;
    }
    const std::string numbers = std::to_string(weights[first].number) +
                                (last == first ? "" : "-" + std::to_string(weights[last].number));
    phases.push_back("phase " + std::to_string(weights[first].phase) + ": weights " + numbers +
                     ", the last " + WeightsText(opponents, weights[last].weights));
  }
  return phases;
}

}  // namespace dca
