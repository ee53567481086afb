// The hardware floor of the master's two jobs, measured on the machine the benchmark runs on:
// moving messages over ZeroMQ and storing rows in SQLite. Each does only that, as fast as the
// libraries allow, so dca's rate as a fraction of them says how much the master adds.
#pragma once

#include <cstdint>
#include <string>

namespace dca::bench {

struct FloorResult {
  int64_t games = 0;
  double seconds = 0;
  double cpu_seconds = 0;  // of this whole process (all its threads) while it ran
  double rate() const { return seconds > 0 ? static_cast<double>(games) / seconds : 0; }
};

// A ROUTER on loopback TCP and `workers` DEALER threads (each with its own ZeroMQ context, as
// separate processes would have), each keeping `slots` jobs in flight: `games` frames of
// `job_bytes` out and as many of `result_bytes` back, the next job sent as each result arrives.
FloorResult ZmqFloor(int64_t games, int workers, int slots, size_t job_bytes, size_t result_bytes);

// The rows dca keeps for `games` games, written to a fresh file with dca's schema in WAL mode
// with synchronous=NORMAL: one `jobs` row per game in its final (done) form, inserted in
// transactions of `jobs_batch` rows (dca creates a test's jobs in one transaction), and one
// `attempts` row per game, inserted in transactions of `attempts_batch` rows (dca's commits).
// `worker` and `assignment` give the text columns their real lengths.
FloorResult SqliteFloor(const std::string& path, int64_t games, int64_t jobs_batch,
                        int64_t attempts_batch, const std::string& worker,
                        const std::string& assignment);

}  // namespace dca::bench
