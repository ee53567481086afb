#include "master/query/formats.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

namespace dca {
namespace {

constexpr Format kAllFormats[] = {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown,
                                  Format::kDot};

// Fixed decimals, as the paper prints its tables.
std::string Fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string Fixed(const std::optional<double>& value, int decimals) {
  return value ? Fixed(*value, decimals) : std::string();
}

// The shortest text that parses back to the same double, so exports lose nothing.
std::string Shortest(double value) {
  char text[64];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

std::string Shortest(const std::optional<double>& value) {
  return value ? Shortest(*value) : std::string();
}

// RFC 4180: a field with a comma, quote or line break is quoted, its quotes doubled.
std::string CsvField(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) {
    return std::string(text);
  }
  std::string quoted = "\"";
  for (char c : text) {
    quoted += c;
    if (c == '"') {
      quoted += '"';
    }
  }
  return quoted + "\"";
}

std::string CsvLine(const std::vector<std::string>& fields) {
  std::string line;
  for (size_t i = 0; i < fields.size(); ++i) {
    line += (i == 0 ? "" : ",") + CsvField(fields[i]);
  }
  return line + "\n";
}

// A '|' inside a cell would end it.
std::string MarkdownCell(std::string_view text) {
  std::string cell;
  for (char c : text) {
    if (c == '|') {
      cell += '\\';
    }
    cell += c;
  }
  return cell;
}

std::string MarkdownLine(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& cell : cells) {
    line += " " + MarkdownCell(cell) + " |";
  }
  return line + "\n";
}

struct Column {
  std::string header;
  bool right_aligned;  // numbers
};

// Columns padded to their widest cell and separated by two spaces; no trailing blanks, so a
// blank last column does not leave invisible text behind.
std::string AlignedTable(const std::vector<Column>& columns,
                         const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> widths;
  for (const Column& column : columns) {
    widths.push_back(column.header.size());
  }
  for (const auto& row : rows) {
    for (size_t i = 0; i < row.size(); ++i) {
      widths[i] = std::max(widths[i], row[i].size());
    }
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string text;
    for (size_t i = 0; i < cells.size(); ++i) {
      const std::string padding(widths[i] - cells[i].size(), ' ');
      text += i == 0 ? "" : "  ";
      text += columns[i].right_aligned ? padding + cells[i] : cells[i] + padding;
    }
    text.erase(text.find_last_not_of(' ') + 1);
    return text + "\n";
  };
  std::vector<std::string> headers;
  for (const Column& column : columns) {
    headers.push_back(column.header);
  }
  std::string table = line(headers);
  for (const auto& row : rows) {
    table += line(row);
  }
  return table;
}

std::string RhoLess(const Constraint& c) {
  return "rho(" + std::to_string(c.before) + ") < rho(" + std::to_string(c.after) + ")";
}

nlohmann::ordered_json OptionalNumber(const std::optional<double>& value) {
  return value ? nlohmann::ordered_json(*value) : nlohmann::ordered_json(nullptr);
}

// One compact object per line: still one JSON document, and still readable with grep.
std::string JsonText(const nlohmann::ordered_json& array) {
  if (array.empty()) {
    return "[]\n";
  }
  std::string text = "[\n";
  for (size_t i = 0; i < array.size(); ++i) {
    text += "  " + array[i].dump() + (i + 1 < array.size() ? ",\n" : "\n");
  }
  return text + "]\n";
}

std::string TestsTable(const std::vector<TestRecord>& tests) {
  const std::vector<Column> columns = {{"test", true},   {"phase", true},     {"assignment", false},
                                       {"games", true},  {"goal_diff", true}, {"std_error", true},
                                       {"points", true}, {"T", true},         {"P", true},
                                       {"mark", false},  {"note", false}};
  std::vector<std::vector<std::string>> rows;
  for (const TestRecord& t : tests) {
    rows.push_back({std::to_string(t.index), std::to_string(t.phase), t.design.ToString(),
                    std::to_string(t.fitness.games), Fixed(t.fitness.goal_diff, 5),
                    Fixed(t.fitness.std_error, 5), Fixed(t.fitness.points, 3),
                    Fixed(t.temperature, 2), Fixed(t.acceptance, 5), t.mark, t.note});
  }
  return AlignedTable(columns, rows);
}

std::string TestsCsv(const std::vector<TestRecord>& tests) {
  std::string csv = CsvLine({"test", "phase", "assignment", "games", "goal_diff", "std_error",
                             "points", "temperature", "acceptance", "mark", "note"});
  for (const TestRecord& t : tests) {
    csv += CsvLine({std::to_string(t.index), std::to_string(t.phase), t.design.ToString(),
                    std::to_string(t.fitness.games), Shortest(t.fitness.goal_diff),
                    Shortest(t.fitness.std_error), Shortest(t.fitness.points),
                    Shortest(t.temperature), Shortest(t.acceptance), t.mark, t.note});
  }
  return csv;
}

std::string TestsJson(const std::vector<TestRecord>& tests) {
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
    array.push_back(std::move(object));
  }
  return JsonText(array);
}

std::string TestsMarkdown(const std::vector<TestRecord>& tests) {
  std::string markdown =
      "| Test | Assignment | Goal diff. | Std. error | Games | T | P | Mark |\n"
      "|---:|:---|---:|---:|---:|---:|---:|:---:|\n";
  for (const TestRecord& t : tests) {
    markdown +=
        MarkdownLine({std::to_string(t.index), t.design.ToString(), Fixed(t.fitness.goal_diff, 5),
                      Fixed(t.fitness.std_error, 5), std::to_string(t.fitness.games),
                      Fixed(t.temperature, 2), Fixed(t.acceptance, 5), t.mark});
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
  return JsonText(array);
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

std::string FormatTests(const std::vector<TestRecord>& tests, Format format) {
  switch (format) {
    case Format::kTable:
      return TestsTable(tests);
    case Format::kCsv:
      return TestsCsv(tests);
    case Format::kJson:
      return TestsJson(tests);
    case Format::kMarkdown:
      return TestsMarkdown(tests);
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

}  // namespace dca
