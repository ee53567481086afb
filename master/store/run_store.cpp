// The run store's object and the run's own records: timestamps and the config hash, construction,
// the synchronous setting, meta (config, state, information), and the raw and consistent reads.
#include "master/store/run_store.h"

#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <utility>

#include "master/store/run_lock.h"
#include "master/store/store_support.h"

namespace dca {

namespace {

using sqlite::Connection;
using sqlite::ReadTransaction;
using sqlite::Statement;
using sqlite::Transaction;
using store::PutMeta;
using store::Touch;

std::optional<std::string> GetMeta(Connection& db, const char* key) {
  Statement select(db, "SELECT value FROM meta WHERE key = ?1");
  select.Bind(1, key);
  if (!select.Step()) {
    return std::nullopt;
  }
  return select.Text(0);
}

}  // namespace

std::string FormatTimestamp(std::chrono::system_clock::time_point time) {
  using std::chrono::floor;
  const auto millis = floor<std::chrono::milliseconds>(time);
  const auto days = floor<std::chrono::days>(millis);
  const std::chrono::year_month_day date(days);
  const std::chrono::hh_mm_ss clock(millis - days);
  char text[32];
  std::snprintf(
      text, sizeof text, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ", static_cast<int>(date.year()),
      static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()),
      static_cast<int>(clock.hours().count()), static_cast<int>(clock.minutes().count()),
      static_cast<int>(clock.seconds().count()), static_cast<int>(clock.subseconds().count()));
  return text;
}

std::optional<std::chrono::system_clock::time_point> ParseTimestamp(std::string_view text) {
  // "2019-07-02T08:15:30.125Z": digits at fixed places, these separators between them.
  static constexpr std::string_view kShape = "dddd-dd-ddTdd:dd:dd.dddZ";
  if (text.size() != kShape.size()) {
    return std::nullopt;
  }
  for (size_t i = 0; i < kShape.size(); ++i) {
    const bool digit = text[i] >= '0' && text[i] <= '9';
    if (kShape[i] == 'd' ? !digit : text[i] != kShape[i]) {
      return std::nullopt;
    }
  }
  auto number = [text](size_t at, size_t length) {
    int value = 0;
    for (size_t i = at; i < at + length; ++i) {
      value = value * 10 + (text[i] - '0');
    }
    return value;
  };
  const std::chrono::year_month_day date{std::chrono::year(number(0, 4)),
                                         std::chrono::month(static_cast<unsigned>(number(5, 2))),
                                         std::chrono::day(static_cast<unsigned>(number(8, 2)))};
  const int hours = number(11, 2), minutes = number(14, 2), seconds = number(17, 2);
  if (!date.ok() || hours > 23 || minutes > 59 || seconds > 59) {
    return std::nullopt;
  }
  return std::chrono::sys_days(date) + std::chrono::hours(hours) + std::chrono::minutes(minutes) +
         std::chrono::seconds(seconds) + std::chrono::milliseconds(number(20, 3));
}

std::string Fnv1a64Hex(std::string_view text) {
  uint64_t hash = 0xcbf29ce484222325ULL;  // FNV-1a 64 offset basis
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 0x100000001b3ULL;  // FNV-1a 64 prime
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

RunStore::RunStore(std::filesystem::path path, Mode mode, std::unique_ptr<RunLock> lock,
                   std::unique_ptr<sqlite::Connection> db, int schema_version)
    : path_(std::move(path)),
      mode_(mode),
      lock_(std::move(lock)),
      db_(std::move(db)),
      schema_version_(schema_version) {}

RunStore::RunStore(RunStore&&) noexcept = default;
RunStore& RunStore::operator=(RunStore&&) noexcept = default;
RunStore::~RunStore() = default;

void RunStore::SetSynchronous(const std::string& mode) {
  RequireWritable("set synchronous");
  if (mode != "normal" && mode != "full") {
    throw std::invalid_argument("synchronous: expected \"normal\" or \"full\", got \"" + mode +
                                "\"");
  }
  db_->Exec(mode == "full" ? "PRAGMA synchronous=FULL" : "PRAGMA synchronous=NORMAL");
}

std::string RunStore::Synchronous() const {
  switch (sqlite::PragmaInt(*db_, "PRAGMA synchronous")) {
    case 0:
      return "off";
    case 1:
      return "normal";
    case 2:
      return "full";
    default:
      return "extra";
  }
}

void RunStore::RequireWritable(const char* what) const {
  if (mode_ != Mode::kReadWrite) {
    sqlite::Throw(path_, std::string("cannot ") + what + ": the store is open read-only");
  }
}

std::optional<nlohmann::json> RunStore::StoredConfig() const {
  const std::optional<std::string> text = GetMeta(*db_, "config");
  if (!text) {
    return std::nullopt;
  }
  try {
    return nlohmann::json::parse(*text);
  } catch (const nlohmann::json::exception& e) {
    sqlite::Throw(path_, std::string("the stored config is not valid JSON: ") + e.what());
  }
}

void RunStore::SaveConfig(const nlohmann::json& effective) {
  RequireWritable("save the config");
  Transaction transaction(*db_);
  if (std::optional<nlohmann::json> stored = StoredConfig()) {
    if (*stored == effective) {
      return;
    }
    // A JSON patch from the stored config to the new one names every path that differs.
    std::string paths;
    for (const nlohmann::json& operation : nlohmann::json::diff(*stored, effective)) {
      paths += paths.empty() ? "" : ", ";
      paths += operation.at("path").get<std::string>();
    }
    sqlite::Throw(path_, "the config differs from the one this run was started with (at " + paths +
                             "); use a new database file for a new experiment");
  }
  const std::string text = effective.dump();
  PutMeta(*db_, "config", text);
  PutMeta(*db_, "config_hash", Fnv1a64Hex(text));
  Touch(*db_);
  transaction.Commit();
}

void RunStore::GrowBudget(const nlohmann::json& effective) {
  RequireWritable("grow the budget");
  Transaction transaction(*db_);
  const std::optional<nlohmann::json> stored = StoredConfig();
  if (!stored) {
    throw std::logic_error("RunStore::GrowBudget: no config is stored");
  }
  nlohmann::json history = Info("budget_history").value_or(nlohmann::json::array());
  history.push_back({{"games", stored->at("search").at("budget").at("games")},
                     {"tests", static_cast<int64_t>(LoadTests().size())}});
  PutMeta(*db_, "info.budget_history", history.dump());
  const std::string text = effective.dump();
  PutMeta(*db_, "config", text);
  PutMeta(*db_, "config_hash", Fnv1a64Hex(text));
  PutMeta(*db_, "state", "running");
  Touch(*db_);
  transaction.Commit();
}

void RunStore::SetState(const std::string& state) {
  if (state != "running" && state != "stopped" && state != "finished") {
    throw std::invalid_argument("run state: expected 'running', 'stopped' or 'finished', got '" +
                                state + "'");
  }
  RequireWritable("set the state");
  Transaction transaction(*db_);
  PutMeta(*db_, "state", state);
  Touch(*db_);
  transaction.Commit();
}

void RunStore::PutInfo(const std::string& key, const nlohmann::json& value) {
  RequireWritable("save run information");
  Transaction transaction(*db_);
  WriteInfo(key, value);
  transaction.Commit();
}

void RunStore::WriteInfo(const std::string& key, const nlohmann::json& value) {
  const std::string name = "info." + key;
  PutMeta(*db_, name.c_str(), value.dump());
  Touch(*db_);
}

std::optional<nlohmann::json> RunStore::Info(const std::string& key) const {
  const std::string name = "info." + key;
  const std::optional<std::string> text = GetMeta(*db_, name.c_str());
  if (!text) {
    return std::nullopt;
  }
  return nlohmann::json::parse(*text, nullptr, false);
}

std::string RunStore::State() const {
  std::optional<std::string> state = GetMeta(*db_, "state");
  if (!state) {
    sqlite::Throw(path_, "meta has no state");
  }
  return *state;
}

std::string RunStore::CreatedAt() const {
  return GetMeta(*db_, "created_at").value_or("");
}

std::string RunStore::UpdatedAt() const {
  return GetMeta(*db_, "updated_at").value_or("");
}

void RunStore::ReadConsistently(const std::function<void()>& reads) const {
  ReadTransaction snapshot(*db_);
  reads();
}

void RunStore::ReadTable(const std::string& table,
                         const std::function<void(const std::vector<std::string>&)>& header,
                         const std::function<void(const std::vector<StoredValue>&)>& row) const {
  // The names come from this fixed list, never from the caller's text, so they are safe in SQL.
  static const std::map<std::string, std::string> kOrder = {{"meta", "key"},
                                                            {"tests", "test"},
                                                            {"constraints", "id"},
                                                            {"jobs", "job"},
                                                            {"attempts", "job, attempt"},
                                                            {"workers", "worker"},
                                                            {"events", "id"}};
  const auto order = kOrder.find(table);
  if (order == kOrder.end()) {
    throw std::invalid_argument("no table '" + table + "' in a run database");
  }
  const std::string sql = "SELECT * FROM " + table + " ORDER BY " + order->second;
  Statement select(*db_, sql.c_str());
  sqlite3_stmt* raw = select.handle();
  const int columns = sqlite3_column_count(raw);
  std::vector<std::string> names;
  for (int i = 0; i < columns; ++i) {
    names.emplace_back(sqlite3_column_name(raw, i));
  }
  header(names);
  std::vector<StoredValue> values(static_cast<size_t>(columns));
  while (select.Step()) {
    for (int i = 0; i < columns; ++i) {
      switch (sqlite3_column_type(raw, i)) {
        case SQLITE_NULL:
          values[i] = std::monostate();
          break;
        case SQLITE_INTEGER:
          values[i] = select.Int(i);
          break;
        case SQLITE_FLOAT:
          values[i] = select.Real(i);
          break;
        default:
          values[i] = select.Text(i);
          break;
      }
    }
    row(values);
  }
}

}  // namespace dca
