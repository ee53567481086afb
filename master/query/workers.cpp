#include "master/query/workers.h"

#include <algorithm>
#include <map>
#include <stdexcept>

#include "master/query/text.h"

namespace dca {
namespace {

using Json = nlohmann::ordered_json;

const std::vector<std::string>& CsvKeys() {
  static const std::vector<std::string> kKeys = {
      "worker",         "authenticated", "host",           "slots",
      "leases",         "games",         "failures",       "first_leased_at",
      "last_leased_at", "last_seen",     "quarantined_at", "quarantine_reason"};
  return kKeys;
}

std::string Slots(const WorkerTotals& w) {
  return w.slots ? std::to_string(*w.slots) : "";
}

Json OptionalText(const std::string& text) {
  return text.empty() ? Json(nullptr) : Json(text);
}

std::string Host(const WorkerLine& w) {
  return w.identity ? w.identity->host : "";
}

// Since when it is in quarantine, and why; both empty when it is not (or was released).
std::pair<std::string, std::string> Quarantine(const WorkerLine& w) {
  if (!w.identity || !w.identity->quarantined()) {
    return {};
  }
  return {w.identity->quarantined_at, w.identity->quarantine_reason};
}

}  // namespace

std::string WorkerLine::last_seen() const {
  return identity ? std::max(totals.last_seen, identity->last_seen) : totals.last_seen;
}

std::vector<Format> WorkerFormats() {
  return {Format::kTable, Format::kCsv, Format::kJson};
}

std::vector<WorkerLine> ReadWorkers(const RunStore& store) {
  std::map<std::string, WorkerLine> by_name;
  for (WorkerTotals& t : store.LoadWorkerTotals()) {
    const std::string name = t.worker;
    by_name[name].totals = std::move(t);
  }
  for (WorkerRecord& r : store.LoadWorkers()) {
    WorkerLine& line = by_name[r.worker];
    line.totals.worker = r.worker;
    line.identity = std::move(r);
  }
  std::vector<WorkerLine> lines;
  lines.reserve(by_name.size());
  for (auto& [name, line] : by_name) {
    lines.push_back(std::move(line));
  }
  return lines;
}

std::string FormatWorkers(const std::vector<WorkerLine>& workers, Format format) {
  switch (format) {
    case Format::kCsv: {
      std::string csv = CsvLine(CsvKeys());
      for (const WorkerLine& line : workers) {
        const WorkerTotals& w = line.totals;
        const auto [since, reason] = Quarantine(line);
        csv += CsvLine({w.worker, line.identity ? (line.identity->authenticated ? "1" : "0") : "",
                        Host(line), Slots(w), std::to_string(w.leases), std::to_string(w.games),
                        std::to_string(w.failures), w.first_leased_at, w.last_leased_at,
                        line.last_seen(), since, reason});
      }
      return csv;
    }
    case Format::kJson: {
      Json array = Json::array();
      for (const WorkerLine& line : workers) {
        const WorkerTotals& w = line.totals;
        const auto [since, reason] = Quarantine(line);
        Json o;
        o["worker"] = w.worker;
        o["authenticated"] = line.identity ? Json(line.identity->authenticated) : Json(nullptr);
        o["host"] = line.identity ? Json(line.identity->host) : Json(nullptr);
        o["slots"] = w.slots ? Json(*w.slots) : Json(nullptr);
        o["leases"] = w.leases;
        o["games"] = w.games;
        o["failures"] = w.failures;
        o["first_leased_at"] = OptionalText(w.first_leased_at);
        o["last_leased_at"] = OptionalText(w.last_leased_at);
        o["last_seen"] = OptionalText(line.last_seen());
        o["quarantined_at"] = OptionalText(since);
        o["quarantine_reason"] = OptionalText(reason);
        array.push_back(std::move(o));
      }
      return JsonLines(array);
    }
    case Format::kTable: {
      const std::vector<Column> columns = {
          {"worker", false},          {"host", false},           {"slots", true},
          {"leases", true},           {"games", true},           {"failures", true},
          {"first_leased_at", false}, {"last_leased_at", false}, {"last_seen", false},
          {"quarantined", false}};
      std::vector<std::vector<std::string>> rows;
      for (const WorkerLine& line : workers) {
        const WorkerTotals& w = line.totals;
        rows.push_back({OneLine(w.worker), OneLine(Host(line)), Slots(w), std::to_string(w.leases),
                        std::to_string(w.games), std::to_string(w.failures),
                        ToTheSecond(w.first_leased_at), ToTheSecond(w.last_leased_at),
                        ToTheSecond(line.last_seen()), ToTheSecond(Quarantine(line).first)});
      }
      return AlignedTable(columns, rows);
    }
    default:
      break;
  }
  throw std::invalid_argument("workers cannot be written as " + std::string(FormatName(format)));
}

}  // namespace dca
