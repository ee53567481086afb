#include "master/cli/batch_commands.h"

#include <stdlib.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <spdlog/spdlog.h>

#include "common/config.h"
#include "common/logging.h"
#include "master/batch/evaluate.h"
#include "master/batch/plan.h"
#include "master/batch/table.h"
#include "master/batch/tournament.h"
#include "master/cli/usage.h"
#include "master/query/formats.h"
#include "master/run.h"
#include "master/store/run_store.h"
#include "master/tournament/format.h"
#include "master/tournament/results.h"

namespace dca {
namespace {

struct Options {
  std::string config;
  std::string db;
  std::string format = "table";
  std::string log_level;
  std::optional<std::string> design;
  std::optional<int> games;
  std::string write_weights;
  std::string weights = "points";
  bool force = false;
  std::string keys;
  bool bind_given = false;
  double drain_s = 0;
  double lock_wait_s = 0;
  RunOptions run;
};

const std::vector<Format> kTableFormats = {Format::kTable, Format::kCsv, Format::kJson,
                                           Format::kMarkdown};

// Plan errors name an option or a JSON path: both are usage errors.
template <typename F>
Config PlanOrThrow(const std::string& file, F plan) {
  try {
    return plan();
  } catch (const PlanError& e) {
    throw UsageError(e.what());
  } catch (const ConfigError& e) {
    throw UsageError("config " + file + ": " + e.what());
  }
}

RunOptions Resolved(const Options& o, const BatchContext& context) {
  RunOptions run = o.run;
  run.drain = Milliseconds(o.drain_s);
  run.lock_wait = Milliseconds(o.lock_wait_s);
  run.reload_requests = context.reloads;
  if (!o.keys.empty()) {
    if (!std::filesystem::is_directory(o.keys)) {
      throw UsageError("--keys " + o.keys +
                       ": not a directory (make one with dca-master keygen --out DIR)");
    }
    run.keys = o.keys;
  }
  return run;
}

void AddRunOptions(CLI::App* command, Options& o) {
  command->add_option("--log-level", o.log_level,
                      "trace, debug, info, warn or error (default: config)");
  command
      ->add_option("--local-workers", o.run.local_workers,
                   "dca-worker processes to start on this machine (default 1; 0 with --bind: "
                   "wait for external workers)")
      ->check(CLI::Range(0, 1024));
  command
      ->add_option("--worker-slots", o.run.worker_slots,
                   "games each local worker runs at once (default: the worker's own)")
      ->check(CLI::Range(0, 4096));
  command
      ->add_option(
          "--bind", o.run.bind,
          "endpoint for workers, e.g. tcp://*:5555 with --keys (default: an ipc socket only "
          "you can reach)")
      ->each([&o](const std::string&) { o.bind_given = true; });
  command->add_option("--keys", o.keys, "CURVE key directory from dca-master keygen");
  command->add_flag("--insecure", o.run.insecure,
                    "allow a TCP --bind without keys (anyone who can reach the port can join)");
  AddStopOptions(command, o.drain_s, o.lock_wait_s);
  AddRetryOption(command, o.run.retry_failed);
}

}  // namespace

void AddRetryOption(CLI::App* command, bool& retry_failed) {
  command->add_flag("--retry-failed", retry_failed,
                    "give the jobs that failed for good new attempts (once their cause is "
                    "fixed): the run goes on as if they had never failed");
}

void AddStopOptions(CLI::App* command, double& drain_s, double& lock_wait_s) {
  command
      ->add_option("--drain-s", drain_s,
                   "on SIGTERM/SIGINT, lease no more games and let those in progress end for up "
                   "to this many seconds before stopping (default 0: abandon them)")
      ->check(CLI::Range(0.0, 86400.0));
  command
      ->add_option("--lock-wait-s", lock_wait_s,
                   "wait up to this many seconds for another master that holds the database "
                   "(default 0: refuse at once)")
      ->check(CLI::Range(0.0, 86400.0));
}

std::chrono::milliseconds Milliseconds(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0 + 0.5));
}

namespace {

// A temporary database for `evaluate` without --db, removed with its folder at the end.
class ScratchDatabase {
 public:
  ScratchDatabase() {
    std::string pattern = (std::filesystem::temp_directory_path() / "dca-evaluate-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error("cannot make a temporary folder for the games");
    }
    folder_ = pattern;
  }
  ~ScratchDatabase() {
    std::error_code error;
    std::filesystem::remove_all(folder_, error);
  }
  std::filesystem::path file() const { return folder_ / "evaluate.db"; }

 private:
  std::filesystem::path folder_;
};

int Evaluate(const Options& o, const BatchContext& context) {
  const Format format = FormatOrThrow(o.format, kTableFormats);
  const Config config = LoadConfigOrThrow(o.config);
  const Config plan = PlanOrThrow(o.config, [&] {
    return EvaluatePlan(config, {o.design, o.games});
  });
  const RunOptions run = Resolved(o, context);
  SetUpLogging(o.log_level.empty() ? config.log_level : o.log_level);

  std::optional<ScratchDatabase> scratch;
  std::string db = o.db;
  if (db.empty()) {
    scratch.emplace();
    db = scratch->file().string();
    spdlog::info("no --db: the games go to a temporary database, removed at the end");
  }
  RunStore store = RunStore::Open(db, RunStore::Mode::kReadWrite, {}, run.lock_wait);
  context.install_stop_handlers();
  const BatchSummary summary = RunEvaluate(plan, store, run, *context.stop);
  if (summary.interrupted) {
    *context.out << "stopped after " << summary.stored << " of " << summary.total
                 << " variants; every finished game is in " << db;
    if (scratch) {
      *context.out << " (temporary: give --db to keep them)\n";
      return 0;
    }
    *context.out << ". Resume with the same command:\n  " << context.command_line << "\n";
    return 0;
  }
  if (summary.already_finished) {
    *context.out << "batch already finished (" << summary.total << " variants in " << db << ")\n";
  }
  *context.out << FormatBatchTable(ReadBatchTable(store), format);
  return 0;
}

int Table(const Options& o, const BatchContext& context) {
  const Format format = FormatOrThrow(o.format, kTableFormats);
  const RunStore store = RunStore::Open(o.db, RunStore::Mode::kReadOnly);
  const std::optional<nlohmann::json> kind = store.Info("kind");
  if (kind && *kind == "tournament") {
    const TournamentResults results = ReadTournament(store);
    *context.out << FormatTournament(results, Summarise(results), format);
    return 0;
  }
  if (!kind || *kind != "evaluate") {
    throw UsageError("--db " + o.db +
                     ": holds no batch evaluation or tournament (for a search: dca-master "
                     "tests)");
  }
  *context.out << FormatBatchTable(ReadBatchTable(store), format);
  return 0;
}

int Tournament(const Options& o, const BatchContext& context) {
  const Format format = FormatOrThrow(o.format, kTableFormats);
  if (o.weights != "points" && o.weights != "nash") {
    throw UsageError("--weights: expected points or nash, got '" + o.weights + "'");
  }
  const Config config = LoadConfigOrThrow(o.config);
  const Config plan = PlanOrThrow(o.config, [&] { return TournamentPlan(config, o.games); });
  const RunOptions run = Resolved(o, context);
  if (!o.write_weights.empty() && !o.force && std::filesystem::exists(o.write_weights)) {
    throw UsageError("--write-weights: " + o.write_weights + " exists; give --force to replace it");
  }
  SetUpLogging(o.log_level.empty() ? config.log_level : o.log_level);

  RunStore store = RunStore::Open(o.db, RunStore::Mode::kReadWrite, {}, run.lock_wait);
  context.install_stop_handlers();
  const BatchSummary summary = RunTournament(plan, store, run, *context.stop);
  if (summary.interrupted) {
    *context.out << "stopped; every finished game is in " << o.db
                 << ". Resume with the same command:\n  " << context.command_line << "\n";
    return 0;
  }
  if (summary.already_finished) {
    *context.out << "tournament already finished (" << o.db << ")\n";
  }
  const TournamentResults results = ReadTournament(store);
  const TournamentSummary tables = Summarise(results);
  spdlog::info("Nash averaging of {} teams: {} LPs and {} Frank-Wolfe iterations in {:.3f} ms",
               results.teams.size(), tables.nash.linear_programs, tables.nash.iterations,
               tables.nash_seconds * 1e3);
  *context.out << FormatTournament(results, tables, format);
  if (!o.write_weights.empty()) {
    const std::vector<double>& weights =
        o.weights == "nash" ? tables.nash.weights : tables.points_weights;
    WriteFileAtomically(o.write_weights,
                        WeightsFragment(*store.StoredConfig(), weights).dump(2) + "\n", o.force);
    spdlog::info("wrote the {} weights to {}", o.weights, o.write_weights);
  }
  return 0;
}

}  // namespace

void AddBatchCommands(CLI::App& app, std::function<int()>& action, BatchContext context) {
  auto o = std::make_shared<Options>();
  auto finish = [o](CLI::App* command) {
    if (o->bind_given && command->count("--local-workers") == 0) {
      o->run.local_workers = 0;  // --bind alone: external workers
    }
  };

  CLI::App* evaluate = app.add_subcommand(
      "evaluate",
      "play team variants against the opponent pool on the workers and print the "
      "variants x opponents table");
  evaluate->add_option("--config", o->config, "experiment config (JSON)")->required();
  evaluate->add_option("--db", o->db,
                       "batch database (SQLite); an existing one is resumed (default: a "
                       "temporary one)");
  evaluate->add_option("--design", o->design,
                       "evaluate this design point alone, e.g. \"5 4 2 3 7 6 8 10 11 9\"");
  evaluate->add_option("--games", o->games, "games per variant and opponent (default: config)");
  evaluate->add_option("--format", o->format, "table, csv, json or markdown");
  AddRunOptions(evaluate, *o);
  evaluate->callback([o, context, evaluate, finish, &action] {
    finish(evaluate);
    action = [o, context] { return Guarded([&] { return Evaluate(*o, context); }, *context.err); };
  });

  CLI::App* table = app.add_subcommand(
      "table", "print the tables of a batch evaluation or a tournament (read-only)");
  table->add_option("--db", o->db, "batch or tournament database")->required();
  table->add_option("--format", o->format, "table, csv, json or markdown");
  table->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Table(*o, context); }, *context.err); };
  });

  CLI::App* tournament =
      app.add_subcommand("tournament",
                         "play a round robin among the opponents and print payoffs, points and "
                         "opponent weights (points and Nash averaging)");
  tournament->add_option("--config", o->config, "experiment config (JSON)")->required();
  tournament->add_option("--db", o->db, "tournament database; an existing one is resumed")
      ->required();
  tournament->add_option("--games", o->games, "games per pair (default: config)");
  tournament->add_option("--format", o->format, "table, csv, json or markdown");
  tournament->add_option("--write-weights", o->write_weights,
                         "write the opponents with their new weights as JSON to this file");
  tournament->add_option("--weights", o->weights,
                         "which weights --write-weights writes: points (default) or nash");
  tournament->add_flag("--force", o->force, "let --write-weights replace an existing file");
  AddRunOptions(tournament, *o);
  tournament->callback([o, context, tournament, finish, &action] {
    finish(tournament);
    action = [o, context] {
      return Guarded([&] { return Tournament(*o, context); }, *context.err);
    };
  });
}

}  // namespace dca
