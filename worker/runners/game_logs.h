// Keeps what a game left in its directory (server output, game and text logs, team output):
// copied into a fresh directory named after the game, each file gzip-compressed if asked.
#pragma once

#include <filesystem>
#include <set>
#include <string>

namespace dca::worker {

// Creates <parent>/<name>, or <parent>/<name>-2, -3, ... if taken (a retried game, another
// worker on a shared file system), and copies every regular file under `from` into it,
// keeping the relative paths and leaving out the top-level entries in `skip`. Compressed
// files get ".gz" appended (files already ending in .gz are copied as they are). Returns the
// new directory. Throws std::runtime_error when it cannot write.
std::filesystem::path KeepGameFiles(const std::filesystem::path& from,
                                    const std::filesystem::path& parent, const std::string& name,
                                    bool compress, const std::set<std::string>& skip);

// Writes `file` gzip-compressed to `to`. Throws std::runtime_error.
void GzipFile(const std::filesystem::path& file, const std::filesystem::path& to);

}  // namespace dca::worker
