#include "master/query/text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

namespace dca {

std::string Shortest(double value) {
  char text[64];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

std::string Shortest(const std::optional<double>& value) {
  return value ? Shortest(*value) : std::string();
}

std::string Fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string Fixed(const std::optional<double>& value, int decimals) {
  return value ? Fixed(*value, decimals) : std::string();
}

std::string HumanDuration(std::chrono::duration<double> duration) {
  const double total = duration.count();
  if (!(total >= 1.0)) {
    return "0s";
  }
  // Rounded to whole seconds first, so 59.7 s reads "1m 00s" rather than "60s".
  const auto seconds = static_cast<long long>(std::llround(std::min(total, 1e15)));
  const long long days = seconds / 86400, hours = seconds / 3600 % 24, minutes = seconds / 60 % 60,
                  rest = seconds % 60;
  char text[64];
  if (days > 0) {
    std::snprintf(text, sizeof text, "%lldd %02lldh", days, hours);
  } else if (hours > 0) {
    std::snprintf(text, sizeof text, "%lldh %02lldm", hours, minutes);
  } else if (minutes > 0) {
    std::snprintf(text, sizeof text, "%lldm %02llds", minutes, rest);
  } else {
    std::snprintf(text, sizeof text, "%llds", rest);
  }
  return text;
}

std::string ToTheSecond(const std::string& timestamp) {
  if (timestamp.size() == 24 && timestamp[19] == '.') {
    return timestamp.substr(0, 19) + "Z";
  }
  return timestamp;
}

std::string OneLine(std::string_view text) {
  std::string line(text);
  std::replace_if(
      line.begin(), line.end(), [](char c) { return c == '\n' || c == '\r' || c == '\t'; }, ' ');
  return line;
}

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

std::string MarkdownLine(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& cell : cells) {
    line += " ";
    for (char c : cell) {
      if (c == '|') {
        line += '\\';
      }
      line += c;
    }
    line += " |";
  }
  return line + "\n";
}

AlignedColumns::AlignedColumns(std::vector<Column> columns) : columns_(std::move(columns)) {
  for (const Column& column : columns_) {
    widths_.push_back(column.header.size());
  }
}

void AlignedColumns::Measure(const std::vector<std::string>& cells) {
  for (size_t i = 0; i < cells.size() && i < widths_.size(); ++i) {
    widths_[i] = std::max(widths_[i], cells[i].size());
  }
}

std::string AlignedColumns::Header() const {
  std::vector<std::string> headers;
  for (const Column& column : columns_) {
    headers.push_back(column.header);
  }
  return Line(headers);
}

std::string AlignedColumns::Line(const std::vector<std::string>& cells) const {
  std::string text;
  for (size_t i = 0; i < cells.size() && i < widths_.size(); ++i) {
    const std::string padding(widths_[i] - std::min(widths_[i], cells[i].size()), ' ');
    text += i == 0 ? "" : "  ";
    text += columns_[i].right_aligned ? padding + cells[i] : cells[i] + padding;
  }
  text.erase(text.find_last_not_of(' ') + 1);
  return text + "\n";
}

std::string AlignedTable(const std::vector<Column>& columns,
                         const std::vector<std::vector<std::string>>& rows) {
  AlignedColumns table(columns);
  for (const auto& row : rows) {
    table.Measure(row);
  }
  std::string text = table.Header();
  for (const auto& row : rows) {
    text += table.Line(row);
  }
  return text;
}

void JsonArrayWriter::Add(const nlohmann::ordered_json& element) {
  // Replacing invalid UTF-8 (a worker name, a failure detail) instead of throwing keeps the
  // output one valid JSON document.
  out_ << (empty_ ? "[\n  " : ",\n  ")
       << element.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  empty_ = false;
}

void JsonArrayWriter::Finish() {
  out_ << (empty_ ? "[]\n" : "\n]\n");
}

std::string JsonLines(const nlohmann::ordered_json& array) {
  std::ostringstream out;
  JsonArrayWriter writer(out);
  for (const auto& element : array) {
    writer.Add(element);
  }
  writer.Finish();
  return out.str();
}

}  // namespace dca
