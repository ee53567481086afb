#include "master/query/export.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <variant>

#include "master/query/text.h"

namespace dca {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void Fail(const fs::path& path, const std::string& what) {
  throw std::runtime_error(path.string() + ": " + what);
}

// A file being written under a temporary name; removed unless Publish() renames it.
class TemporaryFile {
 public:
  explicit TemporaryFile(fs::path target)
      : target_(std::move(target)),
        temporary_(target_.parent_path() /
                   ("." + target_.filename().string() + ".tmp-" + std::to_string(getpid()))) {
    file_ = std::fopen(temporary_.c_str(), "wb");
    if (file_ == nullptr) {
      Fail(temporary_, std::string("cannot create: ") + std::strerror(errno));
    }
  }
  ~TemporaryFile() {
    if (file_ != nullptr) {
      std::fclose(file_);
    }
    if (!published_) {
      std::error_code ignored;
      fs::remove(temporary_, ignored);
    }
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  void Write(const std::string& text) {
    if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
      Fail(temporary_, std::string("cannot write: ") + std::strerror(errno));
    }
  }

  // Flushes the data to the disk, so the rename never exposes a file whose data is missing.
  void Close() {
    const bool flushed = std::fflush(file_) == 0 && fsync(fileno(file_)) == 0;
    const int flush_error = errno;
    const bool closed = std::fclose(file_) == 0;
    const int close_error = errno;
    file_ = nullptr;
    if (!flushed || !closed) {
      Fail(temporary_,
           std::string("cannot write: ") + std::strerror(flushed ? close_error : flush_error));
    }
  }

  void Publish() {
    std::error_code error;
    fs::rename(temporary_, target_, error);
    if (error) {
      Fail(target_,
           "cannot rename " + temporary_.filename().string() + " into place: " + error.message());
    }
    published_ = true;
  }

 private:
  fs::path target_;
  fs::path temporary_;
  std::FILE* file_ = nullptr;
  bool published_ = false;
};

std::string CsvValue(const StoredValue& value) {
  if (const auto* integer = std::get_if<int64_t>(&value)) {
    return std::to_string(*integer);
  }
  if (const auto* real = std::get_if<double>(&value)) {
    return Shortest(*real);
  }
  if (const auto* text = std::get_if<std::string>(&value)) {
    return *text;
  }
  return "";
}

}  // namespace

std::vector<std::string> ExportFileNames() {
  std::vector<std::string> names;
  for (const std::string& table : RunStore::TableNames()) {
    names.push_back(table + ".csv");
  }
  names.push_back("config.json");
  return names;
}

std::vector<ExportedFile> ExportRun(const RunStore& store, const fs::path& dir, bool overwrite) {
  std::error_code error;
  if (fs::exists(dir, error) && !fs::is_directory(dir, error)) {
    throw ExistingFilesError(dir.string() + ": exists and is not a directory");
  }
  for (const std::string& name : ExportFileNames()) {
    // A directory (or anything else) of the name cannot be replaced by a rename; find out
    // now rather than after some files are in place.
    if (fs::exists(dir / name, error) && !fs::is_regular_file(dir / name, error)) {
      throw ExistingFilesError((dir / name).string() + ": exists and is not a regular file");
    }
  }
  if (!overwrite) {
    std::string existing;
    for (const std::string& name : ExportFileNames()) {
      if (fs::exists(dir / name, error)) {
        existing += (existing.empty() ? "" : ", ") + name;
      }
    }
    if (!existing.empty()) {
      throw ExistingFilesError(dir.string() + " has " + existing +
                               " already; nothing was written (--force replaces them)");
    }
  }
  fs::create_directories(dir, error);
  if (error) {
    Fail(dir, "cannot create the directory: " + error.message());
  }

  std::vector<std::unique_ptr<TemporaryFile>> files;
  std::vector<ExportedFile> exported;
  store.ReadConsistently([&] {
    for (const std::string& table : store.Tables()) {
      ExportedFile file{table + ".csv", 0};
      files.push_back(std::make_unique<TemporaryFile>(dir / file.name));
      TemporaryFile& out = *files.back();
      std::string buffer;
      std::vector<std::string> cells;
      store.ReadTable(
          table, [&](const std::vector<std::string>& columns) { buffer += CsvLine(columns); },
          [&](const std::vector<StoredValue>& row) {
            cells.clear();
            for (const StoredValue& value : row) {
              cells.push_back(CsvValue(value));
            }
            buffer += CsvLine(cells);
            ++file.rows;
            if (buffer.size() > (1 << 20)) {
              out.Write(buffer);
              buffer.clear();
            }
          });
      out.Write(buffer);
      out.Close();
      exported.push_back(file);
    }
    files.push_back(std::make_unique<TemporaryFile>(dir / "config.json"));
    const std::optional<nlohmann::json> config = store.StoredConfig();
    files.back()->Write(
        (config ? config->dump(2, ' ', false, nlohmann::json::error_handler_t::replace) : "null") +
        "\n");
    files.back()->Close();
    exported.push_back({"config.json", config ? 1 : 0});
  });
  for (const auto& file : files) {
    file->Publish();
  }
  return exported;
}

}  // namespace dca
