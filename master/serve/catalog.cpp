#include "master/serve/catalog.h"

#include <stdexcept>
#include <system_error>

namespace dca::serve {

std::string RunName(const std::filesystem::path& file) {
  const std::string name = file.filename().string();
  return name.size() > 3 && name.ends_with(".db") ? name.substr(0, name.size() - 3) : name;
}

RunCatalog::RunCatalog(const std::vector<std::filesystem::path>& files) {
  for (const std::filesystem::path& file : files) {
    ServedRun run{RunName(file), file};
    const auto [it, added] = runs_.emplace(run.name, run);
    if (!added) {
      throw std::invalid_argument("--db " + file.string() + " and --db " +
                                  it->second.path.string() + " would both be served as '" +
                                  run.name + "'; rename one of the files");
    }
  }
}

RunCatalog::RunCatalog(Folder folder) : folder_(std::move(folder)) {
  std::error_code error;
  if (!std::filesystem::is_directory(folder_->path, error)) {
    throw std::invalid_argument("--runs " + folder_->path.string() + ": not a directory");
  }
  RescanIfDue();
}

void RunCatalog::RescanIfDue() {
  const auto now = std::chrono::steady_clock::now();
  if (!folder_ || (!runs_.empty() && now - scanned_at_ < folder_->rescan)) {
    return;
  }
  scanned_at_ = now;
  std::map<std::string, ServedRun, std::less<>> found;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(folder_->path, error)) {
    // The header check reads 100 bytes: SQLite never opens a file that is not a run's, and
    // -wal, -shm and journal files are not SQLite databases.
    if (RunStore::IsRunDatabase(entry.path())) {
      ServedRun run{RunName(entry.path()), entry.path()};
      if (found.contains(run.name)) {
        run.name = entry.path().filename().string();  // "a" and "a.db": the latter keeps ".db"
      }
      found.emplace(run.name, std::move(run));
    }
  }
  runs_ = std::move(found);
}

std::vector<ServedRun> RunCatalog::List() {
  std::lock_guard lock(mutex_);
  RescanIfDue();
  std::vector<ServedRun> runs;
  for (const auto& [name, run] : runs_) {
    runs.push_back(run);
  }
  return runs;
}

std::optional<ServedRun> RunCatalog::Find(std::string_view name) {
  std::lock_guard lock(mutex_);
  auto it = runs_.find(name);
  if (it == runs_.end() && folder_) {
    scanned_at_ = {};  // a run that appeared since the last look
    RescanIfDue();
    it = runs_.find(name);
  }
  if (it == runs_.end()) {
    return std::nullopt;
  }
  return it->second;
}

RunStore RunCatalog::Open(const ServedRun& run) {
  return RunStore::Open(run.path, RunStore::Mode::kReadOnly, {}, {},
                        RunStore::Check::kStatusTables);
}

}  // namespace dca::serve
