#include "master/tournament/format.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "master/query/text.h"

namespace dca {
namespace {

using Json = nlohmann::ordered_json;

// "+1.23456", "-0.50000"; what rounds to zero is "+0.00000", never "-0.00000".
std::string Signed(double value) {
  const double v = std::abs(value) < 5e-6 ? 0.0 : value;
  return (v >= 0 ? "+" : "") + Fixed(v, 5);
}

std::string NashLine(const TournamentResults& r, const TournamentSummary& s) {
  size_t support = 0;
  for (double w : s.nash.weights) {
    support += w > 0.0;
  }
  return "nash: value " + Fixed(s.nash.value + 0.0, 5) + ", entropy " + Fixed(s.nash.entropy, 5) +
         " nats, support " + std::to_string(support) + " of " + std::to_string(r.teams.size()) +
         ", " + (s.nash.unique ? "unique equilibrium" : "max-entropy of many equilibria") + ", " +
         std::to_string(s.nash.iterations) + " Frank-Wolfe iterations, " +
         std::to_string(s.nash.linear_programs) + " LPs" +
         (s.complete ? "" : "; the tournament is not complete") + "\n";
}

std::string Table(const TournamentResults& r, const TournamentSummary& s) {
  const size_t n = r.teams.size();
  std::vector<Column> columns = {{"payoff", false}};
  for (const std::string& t : r.teams) {
    columns.push_back({t, true});
  }
  std::vector<std::vector<std::string>> rows;
  for (size_t i = 0; i < n; ++i) {
    std::vector<std::string> row = {r.teams[i]};
    for (size_t j = 0; j < n; ++j) {
      row.push_back(i == j ? "-" : r.pairs[i][j].games() ? Signed(s.payoff[i][j]) : "");
    }
    rows.push_back(std::move(row));
  }
  const std::vector<Column> record = {
      {"team", false},       {"games", true},      {"wins", true},      {"draws", true},
      {"losses", true},      {"points", true},     {"goal_diff", true}, {"points_weight", true},
      {"nash_weight", true}, {"nash_rating", true}};
  std::vector<std::vector<std::string>> lines;
  for (size_t i = 0; i < n; ++i) {
    const TeamRecord& t = s.records[i];
    lines.push_back({r.teams[i], std::to_string(t.games), std::to_string(t.wins),
                     std::to_string(t.draws), std::to_string(t.losses), std::to_string(t.points),
                     Signed(t.goal_diff), Fixed(s.points_weights[i], 5),
                     Fixed(s.nash.weights[i], 5), Signed(s.nash.rating[i] + 0.0)});
  }
  return AlignedTable(columns, rows) + "\n" + AlignedTable(record, lines) + "\n" + NashLine(r, s);
}

std::string Csv(const TournamentResults& r, const TournamentSummary& s) {
  std::vector<std::string> header = {"team",        "games",      "wins",      "draws",
                                     "losses",      "points",     "goal_diff", "points_weight",
                                     "nash_weight", "nash_rating"};
  for (const std::string& t : r.teams) {
    header.push_back("vs_" + t);
  }
  std::string csv = CsvLine(header);
  for (size_t i = 0; i < r.teams.size(); ++i) {
    const TeamRecord& t = s.records[i];
    std::vector<std::string> line = {r.teams[i],
                                     std::to_string(t.games),
                                     std::to_string(t.wins),
                                     std::to_string(t.draws),
                                     std::to_string(t.losses),
                                     std::to_string(t.points),
                                     Shortest(t.goal_diff),
                                     Shortest(s.points_weights[i]),
                                     Shortest(s.nash.weights[i]),
                                     Shortest(s.nash.rating[i] + 0.0)};
    for (size_t j = 0; j < r.teams.size(); ++j) {
      line.push_back(i == j || r.pairs[i][j].games() == 0 ? "" : Shortest(s.payoff[i][j]));
    }
    csv += CsvLine(line);
  }
  return csv;
}

std::string JsonText(const TournamentResults& r, const TournamentSummary& s) {
  const size_t n = r.teams.size();
  Json out;
  out["run"] = r.run;
  out["games_per_pair"] = r.games;
  out["complete"] = s.complete;
  out["teams"] = r.teams;
  Json payoff = Json::array(), se = Json::array(), games = Json::array();
  for (size_t i = 0; i < n; ++i) {
    Json p = Json::array(), e = Json::array(), g = Json::array();
    for (size_t j = 0; j < n; ++j) {
      const bool none = i == j || r.pairs[i][j].games() == 0;
      p.push_back(none ? Json(nullptr) : Json(s.payoff[i][j]));
      e.push_back(none ? Json(nullptr) : Json(s.std_error[i][j]));
      g.push_back(r.pairs[i][j].games());
    }
    payoff.push_back(p);
    se.push_back(e);
    games.push_back(g);
  }
  out["payoff"] = payoff;
  out["std_error"] = se;
  out["games"] = games;
  Json records = Json::array();
  for (size_t i = 0; i < n; ++i) {
    const TeamRecord& t = s.records[i];
    records.push_back({{"team", r.teams[i]},
                       {"games", t.games},
                       {"wins", t.wins},
                       {"draws", t.draws},
                       {"losses", t.losses},
                       {"points", t.points},
                       {"goal_diff", t.goal_diff},
                       {"points_weight", s.points_weights[i]},
                       {"nash_weight", s.nash.weights[i]},
                       {"nash_rating", s.nash.rating[i] + 0.0}});
  }
  out["records"] = records;
  out["nash"] = {{"value", s.nash.value + 0.0}, {"entropy", s.nash.entropy},
                 {"unique", s.nash.unique},     {"iterations", s.nash.iterations},
                 {"gap", s.nash.gap},           {"linear_programs", s.nash.linear_programs}};
  return out.dump(2) + "\n";
}

std::string Markdown(const TournamentResults& r, const TournamentSummary& s) {
  const size_t n = r.teams.size();
  std::vector<std::string> header = {"Payoff"};
  std::string rule = "|:---|";
  for (const std::string& t : r.teams) {
    header.push_back(t);
    rule += "---:|";
  }
  std::string md = MarkdownLine(header) + rule + "\n";
  for (size_t i = 0; i < n; ++i) {
    std::vector<std::string> line = {r.teams[i]};
    for (size_t j = 0; j < n; ++j) {
      line.push_back(i == j ? "-" : r.pairs[i][j].games() ? Signed(s.payoff[i][j]) : "");
    }
    md += MarkdownLine(line);
  }
  md +=
      "\n| Team | Games | W | D | L | Points | Goal diff. | Points weight | Nash weight |\n"
      "|:---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (size_t i = 0; i < n; ++i) {
    const TeamRecord& t = s.records[i];
    md += MarkdownLine({r.teams[i], std::to_string(t.games), std::to_string(t.wins),
                        std::to_string(t.draws), std::to_string(t.losses), std::to_string(t.points),
                        Signed(t.goal_diff), Fixed(s.points_weights[i], 5),
                        Fixed(s.nash.weights[i], 5)});
  }
  return md;
}

}  // namespace

std::string FormatTournament(const TournamentResults& results, const TournamentSummary& summary,
                             Format format) {
  switch (format) {
    case Format::kTable:
      return Table(results, summary);
    case Format::kCsv:
      return Csv(results, summary);
    case Format::kJson:
      return JsonText(results, summary);
    case Format::kMarkdown:
      return Markdown(results, summary);
    default:
      throw std::invalid_argument("a tournament has no " + std::string(FormatName(format)) +
                                  " format");
  }
}

nlohmann::json WeightsFragment(const nlohmann::json& stored_config,
                               const std::vector<double>& weights) {
  nlohmann::json opponents = stored_config.at("opponents");
  for (size_t i = 0; i < opponents.size() && i < weights.size(); ++i) {
    opponents[i]["weight"] = weights[i];
  }
  return {{"opponents", opponents}};
}

void WriteFileAtomically(const std::filesystem::path& file, const std::string& text, bool force) {
  std::error_code error;
  if (!force && std::filesystem::exists(file, error)) {
    throw FileExistsError(file.string() + " exists; give --force to replace it");
  }
  const std::filesystem::path folder = file.parent_path().empty() ? "." : file.parent_path();
  const std::filesystem::path temporary =
      folder / ("." + file.filename().string() + ".tmp-" + std::to_string(getpid()));
  const int fd = open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw std::runtime_error("cannot write " + temporary.string() + ": " + std::strerror(errno));
  }
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n < 0) {
      const std::string why = std::strerror(errno);
      close(fd);
      std::filesystem::remove(temporary, error);
      throw std::runtime_error("cannot write " + temporary.string() + ": " + why);
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = fsync(fd) == 0;
  const bool closed = close(fd) == 0;
  if (!synced || !closed || std::rename(temporary.c_str(), file.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::filesystem::remove(temporary, error);
    throw std::runtime_error("cannot write " + file.string() + ": " + why);
  }
}

}  // namespace dca
