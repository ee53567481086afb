// What the integration tests check of a finished run, and the small config they run.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace dca::integration {

inline const std::string kMaster = DCA_MASTER_BINARY;
inline const std::string kWorker = DCA_WORKER_BINARY;
inline const std::string kSource = DCA_SOURCE_DIR;

// configs/demo.json with few games, so a run takes seconds; game_seconds makes workers take
// time. Written into `dir`; returns its path.
std::string WriteSmallConfig(const testing::TempDir& dir, double game_seconds);
// The same with sequential stopping: stages of 20 games per opponent, up to 200 (phase 1) and
// 400 (phase 2).
std::string WriteSmallSequentialConfig(const testing::TempDir& dir, double game_seconds);

// `dca-master tests --format csv` of a database.
std::string TestsCsv(const std::string& db);
// `dca-master status --format json` of a database.
nlohmann::json StatusJson(const std::string& db);

// Runs the search of `config` into `db` on a local worker of 8 slots once per entry of
// `kill_points`, killing the master with SIGKILL soon after its log shows that text (a run that
// ends first must end well), and calls `after_kill` after each kill. Returns the kills.
int KillMasterAt(const testing::TempDir& dir, const std::string& config, const std::string& db,
                 const std::vector<std::string>& kill_points,
                 const std::function<void()>& after_kill = {});

// The in-process run of the config (into dir/reference.db): every distributed run must
// equal it, since the outcome of a game depends only on its job.
std::string ReferenceCsv(const testing::TempDir& dir, const std::string& config);

// From the database itself: the done jobs of each test's own games (those below its game count
// per opponent) equal its game count, none of them is unfinished, only a staged test has jobs
// beyond them (speculative ones), and no job is stored twice.
void ExpectEveryTestHasExactlyItsGames(const std::string& db_path);

// The done jobs of every test's own games (as above), summed: the games a budget counts.
// The first column of the first row of `sql` on the database, opened read-only; -1 without rows.
int64_t QueryInt(const std::string& db_path, const std::string& sql);
int64_t CountOwnGamesDone(const std::string& db_path);

// From the database of a finished run: every lease has ended, and every job not done was a
// speculative game the master cancelled.
void ExpectNoGameLeftRunning(const std::string& db_path);

// From the database of a run whose master was killed with games out: those leases were ended
// by the next master as lost ("the master stopped"), counting against no job.
void ExpectLeasesOfKilledMastersEnded(const std::string& db_path);

}  // namespace dca::integration
