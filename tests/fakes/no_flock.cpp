// Preloaded into a dca-master (LD_PRELOAD) to play a file system without working locks:
// flock(2) fails with ENOLCK, as on NFS without a lock daemon.
#include <cerrno>

extern "C" int flock(int, int) {
  errno = ENOLCK;
  return -1;
}
