// A game's working directory (its config, logs and server output) under the work directory,
// locked while the game lives: an flock(2) on the file .lock in it, which the kernel lets go
// when the worker ends, also by SIGKILL. So what a killed worker leaves behind is recognisable,
// and the next worker to start on the machine removes it (SweepAbandonedGameDirectories),
// while the directories of games still being played, by any worker, stay.
#pragma once

#include <filesystem>
#include <string>

namespace dca::worker {

class GameDirectory {
 public:
  // Makes WORK/dca-rcss-TOKEN, locked before it appears under its name (a sweep never sees it
  // unlocked). Throws std::runtime_error naming the directory when it cannot be made.
  GameDirectory(const std::filesystem::path& work_dir, const std::string& token);
  ~GameDirectory();  // removes the directory, then lets the lock go
  GameDirectory(const GameDirectory&) = delete;
  GameDirectory& operator=(const GameDirectory&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int lock_fd_ = -1;
};

// Removes every dca-rcss-* directory under `work_dir` whose lock nobody holds: those of games
// whose worker was killed. Returns how many went; never throws (a sweep is best effort).
int SweepAbandonedGameDirectories(const std::filesystem::path& work_dir);

}  // namespace dca::worker
