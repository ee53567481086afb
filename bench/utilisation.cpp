// dca-bench-utilisation: how busy the cluster's slots stay over a whole search, replayed with
// simulated game durations (issue 7). The real dca-master and one real dca-worker with S slots
// play configs/demo.json with surrogate games that sleep `--game-ms` (a 2-minute game scaled
// down), once with the paper's fixed game counts and with sequential stopping, each sequential
// mode with and without speculative games (idle slots playing the next stages of the tests
// being compared). The master's own counters (busy slot-seconds / available slot-seconds,
// `dca-master status`) give the utilisation; the games the tests count, times the game length,
// over the slot-seconds give the useful share, which speculative games that were not needed do
// not raise.
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/support.h"

namespace dca::bench {
namespace {

namespace fs = std::filesystem;

struct ModeRun {
  std::string mode;
  int64_t games = 0;           // played (done)
  int64_t games_in_tests = 0;  // counted by the tests
  int64_t speculative = 0;     // leases of speculative games
  int64_t cancelled = 0;       // ... cancelled
  double seconds = 0;
  double utilisation = 0;
  double useful = 0;
  double slot_seconds = 0;
};

// Runs `command` into `file` and parses its output as JSON.
nlohmann::json CommandJson(const std::vector<std::string>& command, const fs::path& file) {
  fs::remove(file);  // the child appends
  testing::ChildProcess child(command, file.string());
  if (child.Wait(std::chrono::minutes(1)) != 0) {
    throw std::runtime_error(command.at(1) + " failed; see " + file.string());
  }
  return nlohmann::json::parse(testing::ReadFile(file.string()));
}

ModeRun RunMode(const fs::path& run_dir, const std::string& mode, bool speculate,
                nlohmann::json config, int slots, double game_ms) {
  config["surrogate"]["game_seconds"] = game_ms / 1000.0;
  if (mode != "paper") {
    config["search"]["sequential"] = nlohmann::json::parse(mode);
  }
  fs::create_directories(run_dir);
  const std::string config_file = (run_dir / "config.json").string();
  const std::string db = (run_dir / "run.db").string();
  testing::WriteFile(config_file, config.dump(2));
  const Clock::time_point start = Clock::now();
  std::vector<std::string> command = {
      DCA_MASTER_BINARY, "run", "--config",       config_file,          "--db", db,
      "--local-workers", "1",   "--worker-slots", std::to_string(slots)};
  if (!speculate) {
    command.push_back("--no-speculation");
  }
  testing::ChildProcess master(command, (run_dir / "master.log").string());
  if (master.Wait(std::chrono::hours(2)) != 0) {
    throw std::runtime_error("dca-master failed; see " + (run_dir / "master.log").string());
  }
  ModeRun run;
  run.mode = mode;
  run.seconds = Seconds(Clock::now() - start);
  const nlohmann::json s = CommandJson(
      {DCA_MASTER_BINARY, "status", "--db", db, "--format", "json"}, run_dir / "status.json");
  run.games = s["games"]["done"].get<int64_t>();
  for (const nlohmann::json& test : CommandJson(
           {DCA_MASTER_BINARY, "tests", "--db", db, "--format", "json"}, run_dir / "tests.json")) {
    run.games_in_tests += test["games"].get<int64_t>();
  }
  const nlohmann::json& broker = s["broker"];
  if (!broker["slot_utilisation"].is_number()) {
    throw std::runtime_error("status has no slot utilisation: " + broker.dump());
  }
  run.utilisation = broker["slot_utilisation"].get<double>();
  run.slot_seconds = broker["slot_seconds"].get<double>();
  run.speculative = broker.value("speculative", int64_t{0});
  run.cancelled = broker.value("cancelled", int64_t{0});
  run.useful = static_cast<double>(run.games_in_tests) * game_ms / 1000.0 / run.slot_seconds;
  return run;
}

int Main(int argc, char** argv) {
  CLI::App app{"dca-bench-utilisation: slot utilisation over a whole search, simulated games"};
  int slots = 100;
  double game_ms = 5.0;
  std::string config_file = std::string(DCA_SOURCE_DIR) + "/configs/demo.json";
  std::vector<std::string> modes = {
      "paper", R"({"enabled": true, "first_stage": 30, "stage": 30, "indifference": 0.15})",
      R"({"enabled": true, "first_stage": 100, "stage": 100, "indifference": 0.15})"};
  std::string csv, json_file;
  app.add_option("--slots", slots, "slots of the one worker (default 100)");
  app.add_option("--game-ms", game_ms, "simulated game length in ms (default 5: 2 min / 24,000)");
  app.add_option("--config", config_file, "the search config (default configs/demo.json)");
  app.add_option("--mode", modes,
                 "\"paper\" or a search.sequential section as JSON; repeatable (default: paper "
                 "and sequential stages of 30 and 100)");
  app.add_option("--csv", csv, "write the table as CSV here");
  app.add_option("--json", json_file, "write everything as JSON here");
  CLI11_PARSE(app, argc, argv);
  if (slots < 1 || !(game_ms > 0)) {
    throw std::invalid_argument("--slots must be >= 1 and --game-ms > 0");
  }

  const fs::path dir = testing::MakeTempDir("dca-bench");
  const nlohmann::json config = nlohmann::json::parse(testing::ReadFile(config_file));
  const nlohmann::json machine = MachineFacts();
  std::cerr << "machine: " << machine.dump() << "\n";

  Table table({"mode", "speculation", "games", "games_in_tests", "speculative", "cancelled",
               "seconds", "slot_seconds", "utilisation", "useful"});
  for (size_t m = 0; m < modes.size(); ++m) {
    // The paper's tests play all their games at once: nothing to speculate on.
    for (const bool speculate :
         modes[m] == "paper" ? std::vector{false} : std::vector{true, false}) {
      std::cerr << "running " << modes[m] << (speculate ? " with" : " without") << " speculation\n";
      const ModeRun run = RunMode(dir / ("mode" + std::to_string(m) + (speculate ? "s" : "")),
                                  modes[m], speculate, config, slots, game_ms);
      table.Add({run.mode, speculate ? "on" : "off", std::to_string(run.games),
                 std::to_string(run.games_in_tests), std::to_string(run.speculative),
                 std::to_string(run.cancelled), Fixed(run.seconds, 1), Fixed(run.slot_seconds, 1),
                 Fixed(run.utilisation, 4), Fixed(run.useful, 4)});
    }
  }
  fs::remove_all(dir);
  std::cout << slots << " slots, games of " << game_ms << " ms, " << config_file << "\n\n"
            << table.Text();
  WriteIfAsked(csv, table.Csv());
  WriteJsonIfAsked(
      json_file,
      nlohmann::json{
          {"machine", machine}, {"slots", slots}, {"game_ms", game_ms}, {"table", table.Json()}});
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
