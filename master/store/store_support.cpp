// The definitions of store_support.h: opening a connection, reading a pragma or a single value,
// writing meta rows, parsing a stored design point, and the keys of recent_activity.
#include "master/store/store_support.h"

#include <charconv>
#include <chrono>
#include <cstdio>
#include <system_error>
#include <utility>
#include <vector>

namespace dca {
namespace sqlite {

[[noreturn]] void Throw(const std::filesystem::path& path, std::string_view what) {
  throw StoreError(path.string() + ": " + std::string(what));
}

// SQLite counts every allocation under a global mutex for sqlite3_memory_used(), which dca never
// asks for; Debian's build has no lookaside allocator either, so each statement the broker runs
// allocates and frees a few times, and that count was a tenth of the commit's instructions
// (docs/benchmarks.md). Off before SQLite's first use in the process; once SQLite is initialized
// (a program that used it before opening a store) the call is refused and changes nothing.
static void DisableMemoryStatistics() {
  static const int once = sqlite3_config(SQLITE_CONFIG_MEMSTATUS, 0);
  (void)once;
}

Connection::Connection(const std::filesystem::path& path, bool read_only, bool immutable,
                       StoreClock clock)
    : path_(path), clock_(std::move(clock)) {
  // NOMUTEX: the connection has one user at a time (store_support.h), so SQLite's per-connection
  // mutex, taken by every bind, step and reset, only cost time (the broker makes a few of
  // those calls per game; docs/benchmarks.md).
  int flags = (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
              SQLITE_OPEN_NOMUTEX;
  std::string name = path.string();
  if (immutable) {
    flags |= SQLITE_OPEN_URI;
    name = ImmutableUri(path);
  }
  DisableMemoryStatistics();
  const int rc = sqlite3_open_v2(name.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    // Even a failed open may allocate a handle that carries the message.
    const std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    Throw(path_, "cannot open: " + message);
  }
  sqlite3_extended_result_codes(db_, 1);
}

std::string Connection::ImmutableUri(const std::filesystem::path& path) {
  std::string uri = "file:";
  for (unsigned char c : std::filesystem::absolute(path).string()) {
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '/' || c == '.' || c == '-' || c == '_' || c == '~';
    if (plain) {
      uri += static_cast<char>(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", c);
      uri += hex;
    }
  }
  return uri + "?immutable=1";
}

int64_t PragmaInt(Connection& connection, const char* pragma) {
  Statement statement(connection, pragma);
  if (!statement.Step()) {
    connection.Fail(std::string("'") + pragma + "' returned nothing");
  }
  return statement.Int(0);
}

int64_t SingleInt(Statement& statement) {
  return statement.Step() ? statement.Int(0) : 0;
}

}  // namespace sqlite

namespace store {

using sqlite::Connection;
using sqlite::Statement;

void PutMeta(Connection& db, const char* key, std::string_view value) {
  Statement upsert(db,
                   "INSERT INTO meta(key, value) VALUES (?1, ?2) "
                   "ON CONFLICT(key) DO UPDATE SET value = excluded.value",
                   sqlite::Cached{});
  upsert.Bind(1, key).Bind(2, value).Run();
}

void Touch(Connection& db) {
  PutMeta(db, "updated_at", db.Now());
}

DesignPoint ParseAssignment(const std::filesystem::path& path, int test, const std::string& text) {
  std::vector<Element> order;
  const char* begin = text.data();
  const char* const end = text.data() + text.size();
  while (begin != end) {
    if (*begin == ' ') {
      ++begin;
      continue;
    }
    Element element = 0;
    const auto [next, ec] = std::from_chars(begin, end, element);
    if (ec != std::errc() || (next != end && *next != ' ')) {
      sqlite::Throw(path, "test " + std::to_string(test) + ": malformed assignment '" + text + "'");
    }
    order.push_back(element);
    begin = next;
  }
  return DesignPoint(std::move(order));
}

std::string_view SecondOf(std::string_view timestamp) {
  return timestamp.substr(0, 19);
}

std::string RecentActivityCutoff(std::string_view now) {
  const auto time = ParseTimestamp(now);
  const auto cutoff = time.value_or(std::chrono::system_clock::time_point()) -
                      std::chrono::minutes(RunStore::kRecentMinutes + 1);
  return std::string(SecondOf(FormatTimestamp(cutoff)));
}

}  // namespace store
}  // namespace dca
