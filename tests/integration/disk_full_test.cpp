// A full disk while the master writes: it stops cleanly with a message saying what to do, and
// after space is freed the same command resumes and ends as an uninterrupted run would.
#include <sys/mount.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "tests/integration/run_checks.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using testing::CommandResult;
using testing::RunCommand;
using testing::TempDir;

// A tmpfs of a given size mounted on a fresh directory; unmounted at the end.
class SmallFileSystem {
 public:
  SmallFileSystem(const std::string& path, const std::string& size) : path_(path) {
    std::filesystem::create_directories(path_);
    mounted_ = mount("tmpfs", path_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
  }
  ~SmallFileSystem() {
    if (mounted_) {
      umount2(path_.c_str(), MNT_DETACH);
    }
  }
  bool mounted() const { return mounted_; }
  bool Resize(const std::string& size) {
    return mount("tmpfs", path_.c_str(), "tmpfs", MS_REMOUNT, ("size=" + size).c_str()) == 0;
  }

 private:
  std::string path_;
  bool mounted_ = false;
};

TEST(DiskFull, TheMasterStopsCleanlyAndResumesWhenSpaceIsFreed) {
  TempDir dir;
  const std::string config = integration::WriteSmallConfig(dir, 0.0);
  const std::string reference = integration::ReferenceCsv(dir, config);
  SmallFileSystem disk(dir.File("disk"), "160k");
  if (!disk.mounted()) {
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root or CAP_SYS_ADMIN); the "
                    "disk-full path is not tested";
  }
  const std::string db = dir.File("disk") + "/run.db";
  const std::string run =
      integration::kMaster + " run --config " + config + " --db " + db + " --local-workers 1";
  const CommandResult full = RunCommand(run);
  EXPECT_EQ(full.exit_code, 1) << full.err;
  EXPECT_NE(full.err.find("full"), std::string::npos) << full.err;
  EXPECT_NE(full.err.find("run the same command"), std::string::npos) << full.err;

  ASSERT_TRUE(disk.Resize("64m"));
  const CommandResult resumed = RunCommand(run);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(integration::TestsCsv(db), reference);
  integration::ExpectEveryTestHasExactlyItsGames(db);
}

}  // namespace
}  // namespace dca
