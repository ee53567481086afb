#include <sys/stat.h>

#include "master/cli/commands.h"

int main(int argc, char** argv) {
  // Everything the master makes is its user's alone: run databases with their -wal and -shm
  // (SQLite gives those the database's mode), lock files, keys, the workers' ipc socket,
  // exports and reports (0600 files, 0700 directories). Other users of a shared login or
  // compute node would otherwise read the runs, or take a run's lock.
  ::umask(077);
  return dca::MasterMain(argc, argv);
}
