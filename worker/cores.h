// How many games a worker runs at once when --slots is not given.
#pragma once

namespace dca::worker {

// CPUs this process may run on: its affinity mask (which Slurm, cgroups and taskset restrict),
// else std::thread::hardware_concurrency(), at least 1.
int AvailableCores();

// max(1, floor(cores / cores_per_game)); cores_per_game must be > 0.
int DefaultSlots(int cores, double cores_per_game);

}  // namespace dca::worker
