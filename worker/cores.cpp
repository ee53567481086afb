#include "worker/cores.h"

#include <sched.h>

#include <algorithm>
#include <cmath>
#include <thread>

namespace dca::worker {

int AvailableCores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    const int count = CPU_COUNT(&set);
    if (count > 0) {
      return count;
    }
  }
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

int DefaultSlots(int cores, double cores_per_game) {
  // The epsilon keeps 3 cores / 0.3 per game at 10 despite 3 / 0.3 = 9.999...
  const double games = std::floor(cores / cores_per_game + 1e-9);
  return std::max(1, static_cast<int>(std::min(games, 100000.0)));
}

}  // namespace dca::worker
