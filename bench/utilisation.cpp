// dca-bench-utilisation: how busy the cluster's slots stay over a whole search, replayed with
// simulated game durations (issue 7). The real dca-master and one real dca-worker with S slots
// play configs/demo.json with surrogate games that sleep `--game-ms` (a 2-minute game scaled
// down), once with the paper's fixed game counts and once with sequential stopping; the master's
// own counters (busy slot-seconds / available slot-seconds, `dca-master status`) give the
// utilisation, wall time and games of each.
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
  int64_t games = 0;
  double seconds = 0;
  double utilisation = 0;
  double slot_seconds = 0;
};

ModeRun RunMode(const fs::path& run_dir, const std::string& mode, nlohmann::json config, int slots,
                double game_ms) {
  config["surrogate"]["game_seconds"] = game_ms / 1000.0;
  if (mode != "paper") {
    config["search"]["sequential"] = nlohmann::json::parse(mode);
  }
  fs::create_directories(run_dir);
  const std::string config_file = (run_dir / "config.json").string();
  const std::string db = (run_dir / "run.db").string();
  WriteText(config_file, config.dump(2));
  const Clock::time_point start = Clock::now();
  Child master({DCA_MASTER_BINARY, "run", "--config", config_file, "--db", db, "--local-workers",
                "1", "--worker-slots", std::to_string(slots)},
               (run_dir / "master.log").string());
  if (master.Wait(std::chrono::hours(2)) != 0) {
    throw std::runtime_error("dca-master failed; see " + (run_dir / "master.log").string());
  }
  ModeRun run;
  run.mode = mode;
  run.seconds = Seconds(Clock::now() - start);
  const fs::path status_file = run_dir / "status.json";
  Child status({DCA_MASTER_BINARY, "status", "--db", db, "--format", "json"}, status_file.string());
  if (status.Wait(std::chrono::minutes(1)) != 0) {
    throw std::runtime_error("dca-master status failed; see " + status_file.string());
  }
  const nlohmann::json s = nlohmann::json::parse(ReadText(status_file.string()));
  run.games = s["games"]["done"].get<int64_t>();
  const nlohmann::json& broker = s["broker"];
  if (!broker["slot_utilisation"].is_number()) {
    throw std::runtime_error("status has no slot utilisation: " + broker.dump());
  }
  run.utilisation = broker["slot_utilisation"].get<double>();
  run.slot_seconds = broker["slot_seconds"].get<double>();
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

  const fs::path dir = NewScratchDir();
  const nlohmann::json config = nlohmann::json::parse(ReadText(config_file));
  const nlohmann::json machine = MachineFacts();
  std::cerr << "machine: " << machine.dump() << "\n";

  Table table({"mode", "games", "seconds", "slot_seconds", "utilisation"});
  for (size_t m = 0; m < modes.size(); ++m) {
    std::cerr << "running " << modes[m] << "\n";
    const ModeRun run =
        RunMode(dir / ("mode" + std::to_string(m)), modes[m], config, slots, game_ms);
    char utilisation[16], seconds[16], slot_seconds[24];
    std::snprintf(utilisation, sizeof utilisation, "%.4f", run.utilisation);
    std::snprintf(seconds, sizeof seconds, "%.1f", run.seconds);
    std::snprintf(slot_seconds, sizeof slot_seconds, "%.1f", run.slot_seconds);
    table.Add({run.mode, std::to_string(run.games), seconds, slot_seconds, utilisation});
  }
  fs::remove_all(dir);
  std::cout << slots << " slots, games of " << game_ms << " ms, " << config_file << "\n\n"
            << table.Text();
  if (!csv.empty()) {
    WriteText(csv, table.Csv());
  }
  if (!json_file.empty()) {
    WriteText(
        json_file,
        nlohmann::json{
            {"machine", machine}, {"slots", slots}, {"game_ms", game_ms}, {"table", table.Json()}}
                .dump(2) +
            "\n");
  }
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
