// The `status` query: where a run stands, read from its database while it goes on. Reading
// (ReadStatus) and printing (FormatStatus) are separate, and both take the time as an
// argument, so the same database and time give the same output.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "master/broker/outliers.h"
#include "master/query/formats.h"
#include "master/search/records.h"
#include "master/store/run_store.h"

namespace dca {

// table, json.
std::vector<Format> StatusFormats();

// "1 (hill climbing)", "2 (annealing)", or "not started" for phase 0.
std::string PhaseName(int phase);
// Games per second for people: "0.017", "4.25", "12.5", "1234".
std::string FormatRate(double games_per_s);

// The test the master is playing (or played last), from info "progress".
struct CurrentTest {
  int64_t test = 0;
  int phase = 0;
  std::string design;      // as the master wrote it, "11 2 3 10 9 6 4 5 7 8"
  int64_t games_done = 0;  // from the jobs table when the test has jobs, else the progress
  int64_t games_asked = 0;
  int64_t games_failed = 0;  // failed for good: never played (jobs table only)
  bool stored = false;       // the test is finished and in the tests table
};

// What is left of the current phase. Phase 2 knows its tests and their games exactly (fewer
// if it ends early for want of a move); phase 1 only an upper bound, because a scan stops at
// the first drop after a rise and skips design points evaluated before.
struct PhaseEstimate {
  int phase = 0;
  bool at_most = false;           // tests and games are an upper bound (phase 1)
  int64_t tests = 0;              // tests still to finish, the current one included
  int64_t games = 0;              // games still to play, the current test's remainder included
  std::optional<double> seconds;  // games at the 5-minute rate; absent without a rate
};

// A budgeted search's games (search.budget.games): what its tests have played of it, and how
// long the rest takes at the 5-minute rate (absent without a rate, or once the run ended).
struct BudgetUse {
  int64_t games = 0;
  int64_t used = 0;
  std::optional<double> seconds_left;
};

// The windows of the games/s rates, in minutes.
inline constexpr std::array<int, 3> kRateWindowsMin = {1, 5, 15};
// Workers that took a lease within this many minutes count as active.
inline constexpr int kActiveWorkerWindowMin = 5;

struct RunStatus {
  std::string now;              // the time the status was computed for
  std::string name;             // the config's run.name; empty before the config is stored
  std::string kind = "search";  // or "evaluate", "tournament" (info.kind)
  std::string state;            // running, stopped or finished
  std::string created_at;
  std::string updated_at;
  std::optional<double> seconds_since_update;
  int phase = 0;  // of the current or last test; 0 before the first
  std::optional<CurrentTest> current;
  int tests = 0, phase1_tests = 0, phase2_tests = 0;  // stored
  JobCounts games;
  std::map<std::string, int64_t> failures;   // failed attempts by result
  std::vector<WorkerActivity> workers;       // active in the last kActiveWorkerWindowMin
  std::vector<WorkerRecord> quarantined;     // in quarantine now (docs/protocol.md)
  std::vector<WorkerOutlier> outliers;       // every worker's z against the others' games
  std::array<int64_t, 3> games_in_window{};  // games finished in each kRateWindowsMin
  // Each window's length in seconds: shorter while the run is younger than the window, so a
  // run that started a minute ago is not timed as if it had idled for the other four.
  std::array<double, 3> window_s{};
  std::array<double, 3> games_per_s{};   // games_in_window / window_s
  std::optional<PhaseEstimate> eta;      // while running
  std::optional<BudgetUse> budget;       // a search with a game budget
  std::optional<nlohmann::json> broker;  // info "broker" as the master wrote it
  std::optional<TestRecord> best;        // the search's answer so far: BestOfLatestPhase
  // Dynamic Nash weights as they came into force (RunStore::LoadWeights), and the opponents'
  // names they weigh; empty for other runs.
  std::vector<WeightsRecord> weights;
  std::vector<std::string> opponents;
};

// Reads everything in one snapshot of the store.
RunStatus ReadStatus(const RunStore& store, std::chrono::system_clock::time_point now);

// What is left of `phase`, from the effective config, the stored tests and the current test
// (seconds are left to the caller). Returns nullopt when the config lacks what it needs.
std::optional<PhaseEstimate> EstimatePhase(const nlohmann::json& config,
                                           const std::vector<TestRecord>& tests,
                                           const std::optional<CurrentTest>& current, int phase);

// table: labelled lines for people; json: one object, numbers exact. Throws
// std::invalid_argument for other formats.
std::string FormatStatus(const RunStatus& status, Format format);
// The object `--format json` prints (docs/queries.md).
nlohmann::ordered_json StatusToJson(const RunStatus& status);

}  // namespace dca
