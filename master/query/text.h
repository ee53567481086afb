// Building blocks of the query commands' output: numbers exact for programs (CSV, JSON) and
// fixed for people (tables, Markdown), RFC 4180 CSV, Markdown cells, aligned columns and JSON
// arrays written one element per line.
#pragma once

#include <chrono>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace dca {

// The shortest text that parses back to the same double, so exports lose nothing.
std::string Shortest(double value);
std::string Shortest(const std::optional<double>& value);  // "" when absent

// Fixed decimals, as the paper prints its tables.
std::string Fixed(double value, int decimals);
std::string Fixed(const std::optional<double>& value, int decimals);  // "" when absent

// A duration for people: "45s", "12m 05s", "3h 07m", "2d 04h"; "0s" for anything below 1 s.
std::string HumanDuration(std::chrono::duration<double> duration);

// A stored timestamp to the second for people: "2019-07-02T08:15:30.125Z" becomes
// "2019-07-02T08:15:30Z"; anything else stays as it is.
std::string ToTheSecond(const std::string& timestamp);

// Line breaks and tabs as spaces: a cell of an aligned table or a Markdown table is one line.
std::string OneLine(std::string_view text);

// RFC 4180: a field with a comma, quote or line break is quoted, its quotes doubled.
std::string CsvField(std::string_view text);
std::string CsvLine(const std::vector<std::string>& fields);  // ends with "\n"

// "| a | b |\n", with '|' inside a cell escaped.
std::string MarkdownLine(const std::vector<std::string>& cells);

struct Column {
  std::string header;
  bool right_aligned = false;  // numbers
};

// Columns padded to their widest cell and separated by two spaces, without trailing blanks
// (a blank last column leaves no invisible text behind). Rows are measured first, then
// written, so a caller with millions of rows can read them twice instead of keeping them.
class AlignedColumns {
 public:
  explicit AlignedColumns(std::vector<Column> columns);
  void Measure(const std::vector<std::string>& cells);
  std::string Header() const;
  std::string Line(const std::vector<std::string>& cells) const;

 private:
  std::vector<Column> columns_;
  std::vector<size_t> widths_;
};

// All rows at once: the header line, then one line per row.
std::string AlignedTable(const std::vector<Column>& columns,
                         const std::vector<std::vector<std::string>>& rows);

// A JSON array with one compact element per line: still one JSON document, and still
// readable with grep. "[]\n" when empty.
class JsonArrayWriter {
 public:
  explicit JsonArrayWriter(std::ostream& out) : out_(out) {}
  void Add(const nlohmann::ordered_json& element);
  void Finish();  // writes the closing bracket; call once

 private:
  std::ostream& out_;
  bool empty_ = true;
};

std::string JsonLines(const nlohmann::ordered_json& array);

}  // namespace dca
