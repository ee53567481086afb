// `dca-master run`: runs the DCA search of a config into a run database, or resumes it there.
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/config.h"
#include "master/search/records.h"
#include "master/store/run_store.h"

namespace dca {

// Where the games are played.
struct RunOptions {
  bool in_process = false;  // inside the master, no workers (the table kind always is)
  int local_workers = 1;    // dca-worker processes the master starts on this machine
  int worker_slots = 0;     // slots of each local worker; 0: the worker's default
  // Where workers connect; empty: an ipc socket only this user can reach (PrivateSocketDirectory).
  std::string bind;
  std::optional<std::filesystem::path> keys;  // CURVE key directory (dca-master keygen)
  bool insecure = false;                      // allow a TCP bind without keys
  // Idle slots play the games a sequential search will probably ask for next (Broker::Play's
  // speculative games); they never change its results.
  bool speculate = true;
  // On SIGTERM/SIGINT, lease nothing more and let the games in progress end for this long.
  std::chrono::milliseconds drain{0};
  // How long to wait for another master's lock on the database (RunLock).
  std::chrono::milliseconds lock_wait{0};
  // SIGHUPs so far, for reloading authorized_workers (BrokerOptions::reload_requests).
  const std::atomic<int>* reload_requests = nullptr;
  // Give the jobs that failed for good new attempts (once their cause is fixed).
  bool retry_failed = false;
};

struct RunSummary {
  TestRecord best;
  int tests = 0;           // tests in the run, replayed ones included
  int replayed_tests = 0;  // tests answered from the database instead of played
  bool already_finished = false;
  bool interrupted = false;  // stopped by `stop`; resumable
};

// The JSON paths at which two configs differ, e.g. "search.phase2.t_step", "opponents[1].weight".
std::vector<std::string> DifferingPaths(const nlohmann::json& a, const nlohmann::json& b,
                                        const std::string& path = "");

// Config paths that may change between a run and its resumption (how, not what, is computed).
bool IsOperationalPath(const std::string& path);

// Stores the config in a new store (marking a batch run's kind in meta info.kind); in one
// holding a run, throws unless it is the same kind of run ("search", "evaluate",
// "tournament") of the same config (only operational paths may differ). A stopped run is marked
// running again.
void CheckSameRun(const Config& config, RunStore& store, const std::string& kind = "search");

// The runner spec workers get in their welcome: kind, cores per game and the effective config.
nlohmann::json RunnerSpec(const Config& config);

// Runs the search with the config's evaluation kind, writing every test, constraint and game
// to the store as it goes. A store that holds part of this run resumes it: stored tests are
// replayed and stored games reused, never played again. Returns early, resumable, when `stop`
// becomes true. Throws on failure.
RunSummary RunSearch(const Config& config, RunStore& store, const RunOptions& options,
                     const std::atomic<bool>& stop);

}  // namespace dca
