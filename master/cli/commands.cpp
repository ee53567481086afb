#include "master/cli/commands.h"

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/command_line.h"
#include "common/config.h"
#include "common/logging.h"
#include "common/surrogate.h"
#include "common/transport/curve.h"
#include "master/cli/batch_commands.h"
#include "master/cli/query_commands.h"
#include "master/cli/report_command.h"
#include "master/cli/serve_command.h"
#include "master/cli/usage.h"
#include "master/query/formats.h"
#include "master/query/matches.h"
#include "master/run.h"
#include "master/store/run_store.h"
#include "master/tournament/results.h"

namespace dca {

namespace {

// Set by SIGINT/SIGTERM, and counted by SIGHUP: the only globals of the master, because a
// signal handler can reach nothing else. The search loop polls the first and stops cleanly; the
// broker reloads authorized_workers when the second changes.
std::atomic<bool> g_stop_requested{false};
std::atomic<int> g_reload_requests{0};

void RequestStop(int) {
  g_stop_requested.store(true);
}

void RequestReload(int) {
  g_reload_requests.fetch_add(1);
}

void InstallStopHandlers() {
  struct sigaction action {};
  action.sa_handler = RequestStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  action.sa_handler = RequestReload;
  sigaction(SIGHUP, &action, nullptr);
}

// The command line as typed, for the "resume with" hint: the same command resumes.
std::string CommandLine(int argc, char** argv) {
  std::string line;
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.find_first_of(" \t\"'$") != std::string::npos) {
      arg = "'" + arg + "'";
    }
    line += (i ? " " : "") + arg;
  }
  return line;
}

int Run(const std::string& config_file, const std::string& db_file, const std::string& log_level,
        RunOptions options, const std::string& command_line) {
  Config config = LoadConfigOrThrow(config_file);
  SetUpLogging(log_level.empty() ? config.log_level : log_level);
  if (config.fitness.dynamic_nash()) {
    try {
      config.fitness.tournament_payoff = LoadTournamentPayoff(config);
    } catch (const ConfigError& e) {
      throw UsageError("config " + config_file + ": " + e.what());
    }
  }
  if (options.keys && !std::filesystem::is_directory(*options.keys)) {
    throw UsageError("--keys " + options.keys->string() +
                     ": not a directory (make one with dca-master keygen --out DIR)");
  }
  RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadWrite, {}, options.lock_wait);
  store.SetSynchronous(config.store.synchronous);
  spdlog::debug("database {}: WAL, synchronous={}", db_file, store.Synchronous());
  InstallStopHandlers();
  RunSummary summary;
  try {
    summary = RunSearch(config, store, options, g_stop_requested);
  } catch (const ConfigError& e) {  // the config against what the database holds
    throw UsageError("config " + config_file + ": " + e.what());
  }
  if (summary.interrupted) {
    std::cout << "stopped after " << summary.tests << " tests; every finished game is in "
              << db_file << ". Resume with the same command:\n  " << command_line << "\n";
    return 0;
  }
  std::cout << (summary.already_finished ? "run already finished: " : "finished: ") << "best "
            << summary.best.design.ToString() << " with goal difference "
            << fmt::format("{:.5f} ± {:.5f}", summary.best.fitness.goal_diff,
                           summary.best.fitness.std_error)
            << " (test " << summary.best.index << "), " << summary.tests << " tests in " << db_file
            << "\n";
  return 0;
}

int Keygen(const std::string& dir, const std::string& worker) {
  if (!worker.empty()) {
    const std::filesystem::path worker_dir = transport::AddWorkerKey(dir, worker);
    std::cout << "wrote a key pair for worker " << worker << " to " << worker_dir.string()
              << " and listed it in "
              << (std::filesystem::path(dir) / "authorized_workers").string() << ": copy "
              << worker_dir.string() << " to that worker, which takes --keys "
              << worker_dir.string() << "; a running master admits it within seconds (or at "
              << "once on SIGHUP). Remove its line to revoke it\n";
    return 0;
  }
  transport::GenerateKeyDirectory(dir);
  std::cout << "wrote CURVE keys to " << dir << ": give the master --keys " << dir
            << " and copy the directory (without "
            << "master.secret) to the workers, who take --keys too\n";
  return 0;
}

int Release(const std::string& db_file, const std::string& worker) {
  RunStore store = RunStore::Open(db_file, RunStore::Mode::kSideWrite);
  const std::vector<WorkerRecord> workers = store.LoadWorkers();
  const auto it = std::find_if(workers.begin(), workers.end(),
                               [&](const WorkerRecord& w) { return w.worker == worker; });
  if (it == workers.end()) {
    throw UsageError("--worker " + worker + ": no such worker in " + db_file +
                     " (dca-master status --db " + db_file + " names the quarantined ones)");
  }
  if (!store.ReleaseWorker(worker)) {
    std::cout << "worker " << worker << " is not in quarantine; nothing to do\n";
    return 0;
  }
  std::cout << "released worker " << worker << " from quarantine (it was: " << it->quarantine_reason
            << "); a running master gives it games again within "
            << "seconds, a later one from its start\n";
  return 0;
}

int Truth(const std::string& config_file, const std::string& design_text, bool optimum) {
  const Config config = LoadConfigOrThrow(config_file);
  if (design_text.empty() == !optimum) {
    throw UsageError("truth: give exactly one of --design or --optimum");
  }
  const SurrogateModel model(config.surrogate, config.opponents);
  DesignPoint design;
  if (optimum) {
    const auto start = std::chrono::steady_clock::now();
    design = model.Optimum();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("searched all permutations of {} elements in {:.2f} s", design.size(), seconds);
  } else {
    try {
      design = DesignPoint::Parse(design_text, config.elements);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--design: ") + e.what());
    }
  }
  std::cout << "design point     " << design.ToString() << "\n";
  std::cout << fmt::format("expected strength {:.6f}\n", model.ExpectedStrength(design));
  for (size_t o = 0; o < config.opponents.size(); ++o) {
    std::cout << fmt::format("vs {:<14} {:+.5f} (weight {})\n", config.opponents[o].name,
                             model.TrueGoalDiff(design, static_cast<int>(o)),
                             config.opponents[o].weight);
  }
  std::cout << fmt::format("true fitness     {:+.5f}\n", model.TrueFitness(design));
  return 0;
}

int Tests(const std::string& db_file, const std::string& format_text) {
  const Format format =
      FormatOrThrow(format_text, {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown});
  const RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadOnly);
  const std::vector<WeightsRecord> weights = store.LoadWeights();
  std::cout << FormatTests(store.LoadTests(), format, weights);
  const std::optional<nlohmann::json> config = store.StoredConfig();
  if (config && (format == Format::kTable || format == Format::kMarkdown)) {
    std::cout << "\n" << TestsCaption(*config) << "\n";
    if (!weights.empty()) {
      std::cout << "fitness: every goal_diff under weights " << weights.back().number
                << ", the latest; `weights` names those each test was decided under\n";
      for (const std::string& line : WeightsLines(weights, OpponentNames(*config))) {
        std::cout << line << "\n";
      }
    }
    // Where a model-guided run's budget grew: the budgets in force, each from its first test.
    const std::optional<nlohmann::json> history = store.Info("budget_history");
    if (history && history->is_array() && !history->empty()) {
      std::string line = "budget: ";
      int64_t from = 0;
      for (const nlohmann::json& step : *history) {
        line += fmt::format("{} games from test {}, ", step.at("games").get<int64_t>(), from);
        from = step.at("tests").get<int64_t>();
      }
      line += fmt::format("grown to {} from test {}",
                          config->at("search").at("budget").at("games").get<int64_t>(), from);
      std::cout << line << "\n";
    }
  }
  return 0;
}

int Constraints(const std::string& db_file, const std::string& format_text) {
  const Format format =
      FormatOrThrow(format_text, {Format::kTable, Format::kCsv, Format::kJson, Format::kDot});
  const RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadOnly);
  std::cout << FormatConstraints(store.LoadConstraints(), format);
  return 0;
}

}  // namespace

int MasterMain(int argc, char** argv) {
  CLI::App app{"dca-master: Dynamic Constraint Annealing for RoboCup Soccer 2D design points"};
  app.require_subcommand(1);
  std::string config_file, db_file, format = "table", log_level, design, keys_dir, worker_name;
  double drain_s = 0, lock_wait_s = 0;
  bool optimum = false;
  RunOptions run_options;
  bool bind_given = false;
  std::function<int()> action;

  CLI::App* run = app.add_subcommand("run", "run or resume a DCA search into a run database");
  run->add_option("--config", config_file, "experiment config (JSON)")->required();
  run->add_option("--db", db_file, "run database (SQLite); an existing one is resumed")->required();
  run->add_option("--log-level", log_level, "trace, debug, info, warn or error (default: config)");
  run->add_flag("--in-process", run_options.in_process,
                "play the games inside the master, without workers");
  run->add_option("--local-workers", run_options.local_workers,
                  "dca-worker processes to start on this machine (default 1; 0 with --bind: "
                  "wait for external workers)")
      ->check(CLI::Range(0, 1024));
  run->add_option("--worker-slots", run_options.worker_slots,
                  "games each local worker runs at once (default: the worker's own)")
      ->check(CLI::Range(0, 4096));
  run->add_option(
         "--bind", run_options.bind,
         "endpoint for workers, e.g. tcp://*:5555 with --keys (default: an ipc socket only "
         "you can reach)")
      ->each([&](const std::string&) { bind_given = true; });
  run->add_flag("!--no-speculation", run_options.speculate,
                "with sequential stopping, leave idle slots idle instead of playing the next "
                "stages of the tests being compared");
  run->add_option("--keys", keys_dir, "CURVE key directory from dca-master keygen");
  run->add_flag("--insecure", run_options.insecure,
                "allow a TCP --bind without keys (anyone who can reach the port can join and "
                "send results)");
  AddStopOptions(run, drain_s, lock_wait_s);
  AddRetryOption(run, run_options.retry_failed);
  run->callback([&] {
    if (!keys_dir.empty()) {
      run_options.keys = keys_dir;
    }
    run_options.drain = Milliseconds(drain_s);
    run_options.lock_wait = Milliseconds(lock_wait_s);
    run_options.reload_requests = &g_reload_requests;
    if (bind_given && run->count("--local-workers") == 0) {
      run_options.local_workers = 0;  // --bind alone: external workers
    }
    action = [&] {
      return Run(config_file, db_file, log_level, run_options, CommandLine(argc, argv));
    };
  });

  CLI::App* keygen = app.add_subcommand("keygen", "make CURVE key pairs for master and workers");
  keygen->add_option("--out", keys_dir, "the key directory (made with mode 0700 if missing)")
      ->required();
  keygen->add_option("--worker", worker_name,
                     "add a key pair of its own for this worker (or node) to the directory, "
                     "and list it as NAME KEY in its authorized_workers");
  keygen->callback([&] { action = [&] { return Keygen(keys_dir, worker_name); }; });

  CLI::App* release = app.add_subcommand(
      "release", "let a quarantined worker play again (also while the master runs)");
  release->add_option("--db", db_file, "run database")->required();
  release->add_option("--worker", worker_name, "the worker, as status names it")->required();
  release->callback([&] { action = [&] { return Release(db_file, worker_name); }; });

  CLI::App* tests = app.add_subcommand("tests", "print the per-test table of a run");
  tests->add_option("--db", db_file, "run database")->required();
  tests->add_option("--format", format, "table, csv, json or markdown");
  tests->callback([&] { action = [&] { return Tests(db_file, format); }; });

  CLI::App* constraints =
      app.add_subcommand("constraints", "print the induced constraints rho(before) < rho(after)");
  constraints->add_option("--db", db_file, "run database")->required();
  constraints->add_option("--format", format, "table, csv, json or dot (transitively reduced)");
  constraints->callback([&] { action = [&] { return Constraints(db_file, format); }; });

  CLI::App* truth = app.add_subcommand(
      "truth",
      "print the surrogate's true expected fitness of a design point (exact, in closed form), "
      "or find the optimum by exhaustive search over all permutations");
  truth->add_option("--config", config_file, "experiment config (JSON)")->required();
  truth->add_option("--design", design, "design point, e.g. \"5 4 2 3 7 6 8 10 11 9\"");
  truth->add_flag("--optimum", optimum, "search all permutations for the best design point");
  truth->callback([&] { action = [&] { return Truth(config_file, design, optimum); }; });

  AddQueryCommands(app, action);
  AddReportCommand(app, action);
  AddServeCommand(app, action, {&g_stop_requested, InstallStopHandlers, &std::cout, &std::cerr});
  AddBatchCommands(app, action,
                   {&g_stop_requested, &g_reload_requests, InstallStopHandlers,
                    CommandLine(argc, argv), &std::cout, &std::cerr});

  if (const std::optional<int> exit_code = ParseCommandLine(app, argc, argv)) {
    return *exit_code;
  }
  try {
    SetUpLogging("info");
    return action();
  } catch (const UsageError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    const std::string what = e.what();
    if (what.find("disk is full") != std::string::npos ||
        what.find("disk I/O error") != std::string::npos) {
      std::cerr << "the run database could not be written; nothing committed is lost. Free "
                   "space (or fix the disk), then run the same command to resume.\n";
    }
    return kExitFailure;
  }
}

}  // namespace dca
