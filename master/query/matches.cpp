#include "master/query/matches.h"

#include <initializer_list>
#include <stdexcept>

#include "master/query/text.h"

namespace dca {
namespace {

using Json = nlohmann::ordered_json;

std::string OpponentName(const std::vector<std::string>& names, int index) {
  if (index >= 0 && static_cast<size_t>(index) < names.size()) {
    return names[static_cast<size_t>(index)];
  }
  return "#" + std::to_string(index);
}

const char* SideName(Side side) {
  return side == Side::kLeft ? "left" : "right";
}

// Seeds are unsigned (GameSeed); the store keeps their 64 bits as a signed integer.
std::string SeedText(uint64_t seed) {
  return std::to_string(seed);
}

// The columns that name a match, the same in a person's table and a program's CSV: job, test,
// opponent, game, seed and side, followed by `rest`.
std::vector<std::string> WithKey(const JobRecord& job, const std::vector<std::string>& names,
                                 std::initializer_list<std::string> rest) {
  std::vector<std::string> cells = {std::to_string(job.id),
                                    std::to_string(job.match.test),
                                    OpponentName(names, job.match.opponent),
                                    std::to_string(job.match.game_index),
                                    SeedText(job.match.seed),
                                    SideName(job.match.side)};
  cells.insert(cells.end(), rest);
  return cells;
}

std::vector<std::string> CsvFields(const JobRecord& job, const std::vector<std::string>& names) {
  const bool done = job.outcome.has_value();
  return WithKey(job, names,
                 {done ? job.worker : "", std::to_string(job.attempts), job.state,
                  done ? std::to_string(job.outcome->goals_for) : "",
                  done ? std::to_string(job.outcome->goals_against) : "",
                  done ? std::to_string(job.outcome->goals_for - job.outcome->goals_against) : "",
                  done ? Shortest(job.outcome->duration_s) : "", done ? job.finished_at : "",
                  job.last_failure ? job.last_failure->result : "",
                  job.last_failure ? job.last_failure->detail : ""});
}

Json JsonObject(const JobRecord& job, const std::vector<std::string>& names) {
  const bool done = job.outcome.has_value();
  auto when_done = [done](const Json& value) { return done ? value : Json(nullptr); };
  Json object;
  object["job"] = job.id;
  object["test"] = job.match.test;
  object["opponent"] = OpponentName(names, job.match.opponent);
  object["game"] = job.match.game_index;
  object["seed"] = job.match.seed;
  object["side"] = SideName(job.match.side);
  object["worker"] = when_done(job.worker);
  object["attempts"] = job.attempts;
  object["status"] = job.state;
  object["goals_for"] = when_done(done ? job.outcome->goals_for : 0);
  object["goals_against"] = when_done(done ? job.outcome->goals_against : 0);
  object["goal_diff"] = when_done(done ? job.outcome->goals_for - job.outcome->goals_against : 0);
  object["duration_s"] = when_done(done ? job.outcome->duration_s : 0.0);
  object["finished_at"] = when_done(job.finished_at);
  object["failure"] = job.last_failure ? Json(job.last_failure->result) : Json(nullptr);
  object["failure_detail"] = job.last_failure ? Json(job.last_failure->detail) : Json(nullptr);
  return object;
}

std::string Signed(int value) {
  return value > 0 ? "+" + std::to_string(value) : std::to_string(value);
}

}  // namespace

const std::vector<Column>& MatchColumns() {
  static const std::vector<Column> kColumns = {
      {"job", true},        {"test", true},         {"opponent", false},    {"game", true},
      {"seed", true},       {"side", false},        {"worker", false},      {"attempts", true},
      {"status", false},    {"for", true},          {"against", true},      {"diff", true},
      {"duration_s", true}, {"finished_at", false}, {"last_failure", false}};
  return kColumns;
}

std::vector<std::string> MatchCells(const JobRecord& job, const std::vector<std::string>& names) {
  const bool done = job.outcome.has_value();
  return WithKey(
      job, names,
      {done ? OneLine(job.worker) : "", std::to_string(job.attempts), job.state,
       done ? std::to_string(job.outcome->goals_for) : "",
       done ? std::to_string(job.outcome->goals_against) : "",
       done ? Signed(job.outcome->goals_for - job.outcome->goals_against) : "",
       done ? Fixed(job.outcome->duration_s, 1) : "", done ? ToTheSecond(job.finished_at) : "",
       job.last_failure ? OneLine(FailureReason(*job.last_failure)) : ""});
}

std::vector<Format> MatchFormats() {
  return {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown};
}

std::vector<std::string> OpponentNames(const nlohmann::json& config) {
  std::vector<std::string> names;
  const auto opponents = config.find("opponents");
  if (opponents == config.end() || !opponents->is_array()) {
    return names;
  }
  for (const nlohmann::json& opponent : *opponents) {
    const auto name = opponent.find("name");
    names.push_back(name != opponent.end() && name->is_string() ? name->get<std::string>()
                                                                : std::string());
  }
  return names;
}

std::string FailureReason(const AttemptRecord& failure) {
  if (failure.detail.empty()) {
    return failure.result;
  }
  if (failure.detail.starts_with(failure.result + ":")) {
    return failure.detail;
  }
  return failure.result + ": " + failure.detail;
}

void WriteMatches(const JobSource& source, const std::vector<std::string>& opponents, Format format,
                  std::ostream& out) {
  switch (format) {
    case Format::kCsv:
      out << CsvLine({"job", "test", "opponent", "game", "seed", "side", "worker", "attempts",
                      "status", "goals_for", "goals_against", "goal_diff", "duration_s",
                      "finished_at", "failure", "failure_detail"});
      source([&](const JobRecord& job) { out << CsvLine(CsvFields(job, opponents)); });
      return;
    case Format::kJson: {
      JsonArrayWriter writer(out);
      source([&](const JobRecord& job) { writer.Add(JsonObject(job, opponents)); });
      writer.Finish();
      return;
    }
    case Format::kTable: {
      AlignedColumns table(MatchColumns());
      source([&](const JobRecord& job) { table.Measure(MatchCells(job, opponents)); });
      out << table.Header();
      source([&](const JobRecord& job) { out << table.Line(MatchCells(job, opponents)); });
      return;
    }
    case Format::kMarkdown: {
      std::vector<std::string> headers;
      std::string rule = "|";
      for (const Column& column : MatchColumns()) {
        headers.push_back(column.header);
        rule += column.right_aligned ? "---:|" : ":---|";
      }
      out << MarkdownLine(headers) << rule << "\n";
      source([&](const JobRecord& job) { out << MarkdownLine(MatchCells(job, opponents)); });
      return;
    }
    case Format::kDot:
      break;
  }
  throw std::invalid_argument("matches cannot be written as " + std::string(FormatName(format)));
}

}  // namespace dca
