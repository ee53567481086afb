// The runs `dca-master serve` shows and the names its URLs give them: the databases named on the
// command line, or every run database in a folder, looked for again as new ones appear. Each
// request opens its run read-only and reads it from one snapshot; nothing here ever writes.
#pragma once

#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "master/store/run_store.h"

namespace dca::serve {

struct ServedRun {
  std::string name;  // /runs/NAME: the file name without a ".db" ending
  std::filesystem::path path;
};

// Thread-safe: the server's threads share one catalog.
class RunCatalog {
 public:
  // The given files, which need not exist yet (a master beside the server may still be about
  // to create them). Throws std::invalid_argument when two would have the same name.
  explicit RunCatalog(const std::vector<std::filesystem::path>& files);
  // The regular files directly in `folder` whose header says they are dca run databases,
  // looked for again when the list is asked for and `rescan` has passed since the last look.
  struct Folder {
    std::filesystem::path path;
    std::chrono::milliseconds rescan = std::chrono::seconds(2);
  };
  explicit RunCatalog(Folder folder);

  RunCatalog(const RunCatalog&) = delete;
  RunCatalog& operator=(const RunCatalog&) = delete;

  // By name.
  std::vector<ServedRun> List();
  std::optional<ServedRun> Find(std::string_view name);

  // Opens `run` read-only for one request, checking the tables a status reads
  // (RunStore::Check::kStatusTables), which costs the same however many games it holds.
  // Throws StoreError.
  RunStore Open(const ServedRun& run);

 private:
  void RescanIfDue();  // with mutex_ held

  std::mutex mutex_;
  std::optional<Folder> folder_;
  std::chrono::steady_clock::time_point scanned_at_;
  std::map<std::string, ServedRun, std::less<>> runs_;  // by name
};

// "demo" for ".../demo.db"; other file names stay whole.
std::string RunName(const std::filesystem::path& file);

}  // namespace dca::serve
