#include "worker/runners/game_logs.h"

#include <sys/stat.h>
#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace dca::worker {

namespace fs = std::filesystem;

namespace {

// mkdir(2) is atomic: of two workers keeping the same game, each gets a directory of its own.
fs::path NewDirectory(const fs::path& parent, const std::string& name) {
  std::error_code error;
  fs::create_directories(parent, error);
  for (int n = 1; n < 10000; ++n) {
    const fs::path dir = parent / (n == 1 ? name : name + "-" + std::to_string(n));
    if (mkdir(dir.c_str(), 0777) == 0) {
      return dir;
    }
    if (errno != EEXIST) {
      throw std::runtime_error("cannot create " + dir.string() + ": " + std::strerror(errno));
    }
  }
  throw std::runtime_error("cannot create a directory for " + (parent / name).string());
}

}  // namespace

void GzipFile(const fs::path& file, const fs::path& to) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw std::runtime_error("cannot read " + file.string());
  }
  gzFile out = gzopen(to.c_str(), "wb6");
  if (out == nullptr) {
    throw std::runtime_error("cannot write " + to.string());
  }
  std::vector<char> buffer(1 << 16);
  bool ok = true;
  while (ok && in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto got = static_cast<unsigned>(in.gcount());
    ok = got == 0 || gzwrite(out, buffer.data(), got) == static_cast<int>(got);
  }
  ok = gzclose(out) == Z_OK && ok;
  if (!ok) {
    throw std::runtime_error("cannot write " + to.string());
  }
}

fs::path KeepGameFiles(const fs::path& from, const fs::path& parent, const std::string& name,
                       bool compress, const std::set<std::string>& skip) {
  const fs::path dir = NewDirectory(parent, name);
  std::error_code error;
  for (auto it = fs::recursive_directory_iterator(from, error);
       !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
    const fs::path relative = fs::relative(it->path(), from);
    if (it.depth() == 0 && skip.contains(relative.string())) {
      if (it->is_directory()) {
        it.disable_recursion_pending();
      }
      continue;
    }
    if (!it->is_regular_file()) {
      continue;
    }
    const fs::path target = dir / relative;
    fs::create_directories(target.parent_path());
    if (compress && target.extension() != ".gz") {
      GzipFile(it->path(), target.string() + ".gz");
    } else {
      fs::copy_file(it->path(), target, fs::copy_options::overwrite_existing);
    }
  }
  return dir;
}

}  // namespace dca::worker
