// dca-worker: plays match jobs for a dca-master (docs/worker.md). This file only reads the
// command line; worker/session.h does the work.
#include <unistd.h>

#include <chrono>
#include <climits>
#include <exception>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/command_line.h"
#include "common/logging.h"
#include "common/transport/curve.h"
#include "worker/options.h"
#include "worker/session.h"
#include "worker/signals.h"

namespace {

std::string HostName() {
  char name[HOST_NAME_MAX + 1] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) {
    return "localhost";
  }
  return name;
}

}  // namespace

int main(int argc, char** argv) {
  // First of all, so that a SIGTERM during start-up still means "stop cleanly".
  dca::worker::InstallStopSignalHandlers();
  using dca::worker::OnTerm;
  CLI::App app{
      "dca-worker: plays RoboCup 2D games for a dca-master.\n"
      "Connects to the master, takes the run's runner and config from its welcome and plays\n"
      "--slots games at once until the master says stop or SIGTERM/SIGINT arrives.\n"
      "Exit codes: 0 stopped, 1 unexpected error, 2 bad command line or keys, 3 refused by\n"
      "the master or its runner cannot be played here, 4 no master reached within\n"
      "--connect-timeout-s."};
  dca::worker::WorkerOptions options;
  int slots = 0;
  std::string keys;
  std::string log_level = "info";
  app.add_option("--connect", options.endpoint, "master endpoint, e.g. tcp://node1:5555")
      ->required();
  app.add_option("--slots", slots,
                 "games to run at once (default: max(1, floor(cores / cores_per_game)), with "
                 "cores the CPUs this process may use and cores_per_game from the run's "
                 "runner, 1.0 for the surrogate)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--prefetch", options.prefetch,
                 "jobs to hold queued beyond the slots, so a slot starts its next game without "
                 "waiting for the master (for games much shorter than a round trip; a queued "
                 "job waits for a slot of this worker even if others are free)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  app.add_option("--name", options.name, "name in the master's logs (default: host:pid)");
  app.add_option("--keys", keys,
                 "CURVE key directory (worker.public, worker.secret, master.public) from "
                 "dca-master keygen; without it the link is plain TCP")
      ->check(CLI::ExistingDirectory);
  int connect_timeout_s = 0;
  app.add_option("--connect-timeout-s", connect_timeout_s,
                 "exit with code 4, naming the address and port, when no master has welcomed "
                 "this worker this long after its start or after it lost the master (0: keep "
                 "trying for ever)")
      ->check(CLI::Range(0, 100000000))
      ->capture_default_str();
  std::string on_term = "finish";
  app.add_option("--on-term", on_term,
                 "on SIGTERM/SIGINT: finish the games received (finish), or report jobs not "
                 "started as abandoned and exit when running games end (abandon); a second "
                 "signal always abandons")
      ->check(CLI::IsMember({"finish", "abandon"}))
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn or error")
      ->capture_default_str();
  if (const std::optional<int> exit_code = dca::ParseCommandLine(app, argc, argv)) {
    return *exit_code;
  }
  if (app.count("--slots") > 0) {
    options.slots = slots;
  }
  options.on_term = on_term == "abandon" ? OnTerm::kAbandon : OnTerm::kFinish;
  options.connect_timeout = std::chrono::seconds(connect_timeout_s);

  try {
    dca::SetUpLogging(log_level);
  } catch (const std::invalid_argument& e) {
    std::cerr << "error: " << e.what() << "\n";
    return dca::kExitUsage;
  }
  std::optional<dca::transport::ClientKeys> client_keys;
  if (!keys.empty()) {
    options.keys = keys;
    try {
      client_keys = dca::transport::LoadClientKeys(keys);
    } catch (const std::exception& e) {
      spdlog::error("--keys {}: {}", keys, e.what());
      return dca::kExitUsage;
    }
  }

  try {
    dca::worker::Session session(options, std::move(client_keys), HostName(), getpid());
    return session.Run();
  } catch (const std::invalid_argument& e) {
    spdlog::error("{}", e.what());
    return dca::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return dca::kExitFailure;
  }
}
