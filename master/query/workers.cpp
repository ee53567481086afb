#include "master/query/workers.h"

#include <stdexcept>

#include "master/query/text.h"

namespace dca {
namespace {

using Json = nlohmann::ordered_json;

const std::vector<std::string>& Keys() {
  static const std::vector<std::string> kKeys = {"worker",         "slots",    "leases",
                                                 "games",          "failures", "first_leased_at",
                                                 "last_leased_at", "last_seen"};
  return kKeys;
}

std::string Slots(const WorkerTotals& w) {
  return w.slots ? std::to_string(*w.slots) : "";
}

Json OptionalText(const std::string& text) {
  return text.empty() ? Json(nullptr) : Json(text);
}

}  // namespace

std::vector<Format> WorkerFormats() {
  return {Format::kTable, Format::kCsv, Format::kJson};
}

std::vector<WorkerTotals> ReadWorkers(const RunStore& store) {
  return store.LoadWorkerTotals();
}

std::string FormatWorkers(const std::vector<WorkerTotals>& workers, Format format) {
  switch (format) {
    case Format::kCsv: {
      std::string csv = CsvLine(Keys());
      for (const WorkerTotals& w : workers) {
        csv +=
            CsvLine({w.worker, Slots(w), std::to_string(w.leases), std::to_string(w.games),
                     std::to_string(w.failures), w.first_leased_at, w.last_leased_at, w.last_seen});
      }
      return csv;
    }
    case Format::kJson: {
      Json array = Json::array();
      for (const WorkerTotals& w : workers) {
        Json o;
        o["worker"] = w.worker;
        o["slots"] = w.slots ? Json(*w.slots) : Json(nullptr);
        o["leases"] = w.leases;
        o["games"] = w.games;
        o["failures"] = w.failures;
        o["first_leased_at"] = OptionalText(w.first_leased_at);
        o["last_leased_at"] = OptionalText(w.last_leased_at);
        o["last_seen"] = OptionalText(w.last_seen);
        array.push_back(std::move(o));
      }
      return JsonLines(array);
    }
    case Format::kTable: {
      std::vector<Column> columns;
      for (const std::string& key : Keys()) {
        columns.push_back(
            {key, key == "slots" || key == "leases" || key == "games" || key == "failures"});
      }
      std::vector<std::vector<std::string>> rows;
      for (const WorkerTotals& w : workers) {
        rows.push_back({OneLine(w.worker), Slots(w), std::to_string(w.leases),
                        std::to_string(w.games), std::to_string(w.failures),
                        ToTheSecond(w.first_leased_at), ToTheSecond(w.last_leased_at),
                        ToTheSecond(w.last_seen)});
      }
      return AlignedTable(columns, rows);
    }
    default:
      break;
  }
  throw std::invalid_argument("workers cannot be written as " + std::string(FormatName(format)));
}

}  // namespace dca
