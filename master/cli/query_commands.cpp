#include "master/cli/query_commands.h"

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "master/cli/usage.h"
#include "master/query/export.h"
#include "master/query/formats.h"
#include "master/query/matches.h"
#include "master/query/model.h"
#include "master/query/status.h"
#include "master/query/workers.h"
#include "master/store/run_store.h"

namespace dca {
namespace {

// The option values of all three commands; they live as long as the app's callbacks.
struct Options {
  std::string db;
  std::string format = "table";
  std::optional<int64_t> test;
  std::string opponent;
  std::string status;
  std::string worker;
  std::string out;
  bool force = false;
};

// "a, b, c", or the first `limit` and how many more: a run may have hundreds of workers.
// Worker names are free text, so they are quoted.
std::string List(const std::vector<std::string>& names, size_t limit = 10, bool quoted = false) {
  std::string text;
  for (size_t i = 0; i < names.size() && i < limit; ++i) {
    text += (i == 0 ? "" : ", ") + (quoted ? "'" + names[i] + "'" : names[i]);
  }
  if (names.size() > limit) {
    text += " and " + std::to_string(names.size() - limit) + " more";
  }
  return text;
}

// A name of the stored config's pool, else an index into it.
int ResolveOpponent(const std::string& text, const std::vector<std::string>& names) {
  const auto named = std::find(names.begin(), names.end(), text);
  if (named != names.end()) {
    return static_cast<int>(named - names.begin());
  }
  const bool digits =
      !text.empty() && text.size() <= 9 &&
      std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const std::string pool =
      names.empty() ? "the run has no config stored" : "the run has " + List(names, names.size());
  if (!digits) {
    throw UsageError("--opponent: no opponent named '" + text + "' (" + pool + ")");
  }
  const int index = std::stoi(text);
  if (!names.empty() && static_cast<size_t>(index) >= names.size()) {
    throw UsageError("--opponent: no opponent with index " + text + " (" + pool +
                     ", indices 0 to " + std::to_string(names.size() - 1) + ")");
  }
  return index;
}

int Matches(const Options& o, const QueryContext& context) {
  const Format format = FormatOrThrow(o.format, MatchFormats());
  if (!o.status.empty() && o.status != "queued" && o.status != "done" && o.status != "failed") {
    throw UsageError("--status: expected queued, done or failed, got '" + o.status + "'");
  }
  if (o.test && *o.test < 0) {
    throw UsageError("--test: expected a test index >= 0, got " + std::to_string(*o.test));
  }
  const RunStore store = RunStore::Open(o.db, RunStore::Mode::kReadOnly);
  store.ReadConsistently([&] {
    const std::vector<std::string> opponents =
        OpponentNames(store.StoredConfig().value_or(nlohmann::json::object()));
    JobFilter filter;
    if (o.test) {
      if (store.CountJobsByState(*o.test).total == 0) {
        const auto range = store.TestsWithJobs();
        throw UsageError("--test: no games of test " + std::to_string(*o.test) + " are stored (" +
                         (range ? "the run has games of tests " + std::to_string(range->first) +
                                      " to " + std::to_string(range->second)
                                : std::string("the run has no games stored")) +
                         ")");
      }
      filter.test = *o.test;
    }
    if (!o.opponent.empty()) {
      filter.opponent = ResolveOpponent(o.opponent, opponents);
    }
    if (!o.status.empty()) {
      filter.state = o.status;
    }
    if (!o.worker.empty()) {
      if (!store.HasWorker(o.worker)) {
        const std::vector<std::string> workers = store.WorkerNames();
        throw UsageError(
            "--worker: no worker named '" + o.worker + "' took a game (" +
            (workers.empty() ? "none did yet" : "workers: " + List(workers, 10, true)) + ")");
      }
      filter.worker = o.worker;
    }
    const JobSource source = [&](const std::function<void(const JobRecord&)>& visit) {
      store.ForEachJob(filter, visit);
    };
    WriteMatches(source, opponents, format, *context.out);
  });
  return 0;
}

int Status(const Options& o, const QueryContext& context) {
  const Format format = FormatOrThrow(o.format, StatusFormats());
  const RunStore store =
      RunStore::Open(o.db, RunStore::Mode::kReadOnly, {}, {}, RunStore::Check::kStatusTables);
  const auto now = context.now ? context.now() : std::chrono::system_clock::now();
  *context.out << FormatStatus(ReadStatus(store, now), format);
  return 0;
}

int Workers(const Options& o, const QueryContext& context) {
  const Format format = FormatOrThrow(o.format, WorkerFormats());
  const RunStore store = RunStore::Open(o.db, RunStore::Mode::kReadOnly);
  *context.out << FormatWorkers(ReadWorkers(store), format);
  return 0;
}

int Model(const Options& o, const QueryContext& context) {
  const Format format = FormatOrThrow(o.format, ModelFormats());
  const RunStore store = RunStore::Open(o.db, RunStore::Mode::kReadOnly);
  *context.out << FormatRunModel(ReadRunModel(store), format);
  return 0;
}

int Export(const Options& o, const QueryContext& context) {
  const RunStore store = RunStore::Open(o.db, RunStore::Mode::kReadOnly);
  std::vector<ExportedFile> files;
  try {
    files = ExportRun(store, o.out, o.force);
  } catch (const ExistingFilesError& e) {
    throw UsageError(std::string("--out: ") + e.what());
  }
  std::string summary;
  for (const ExportedFile& file : files) {
    summary += (summary.empty() ? "" : ", ") + file.name;
    if (file.name.ends_with(".csv")) {
      summary += " (" + std::to_string(file.rows) + (file.rows == 1 ? " row)" : " rows)");
    }
  }
  *context.out << "exported " << o.db << " to " << o.out << ": " << summary << "\n";
  return 0;
}

}  // namespace

void AddQueryCommands(CLI::App& app, std::function<int()>& action, QueryContext context) {
  auto o = std::make_shared<Options>();

  CLI::App* matches = app.add_subcommand(
      "matches", "print one line per game of a run: outcome, worker, attempts, last failure");
  matches->add_option("--db", o->db, "run database")->required();
  matches->add_option("--test", o->test, "only the games of this test");
  matches->add_option("--opponent", o->opponent,
                      "only games against this opponent (name or index)");
  matches->add_option("--status", o->status, "only games that are queued, done or failed");
  matches->add_option("--worker", o->worker,
                      "only games whose counted result came from this worker");
  matches->add_option("--format", o->format, "table, csv, json or markdown");
  matches->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Matches(*o, context); }, *context.err); };
  });

  CLI::App* status = app.add_subcommand(
      "status", "print where a run stands: phase, games, failures, workers, rates, ETA, best");
  status->add_option("--db", o->db, "run database")->required();
  status->add_option("--format", o->format, "table or json");
  status->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Status(*o, context); }, *context.err); };
  });

  CLI::App* workers = app.add_subcommand(
      "workers", "print every worker of a run: slots, leases, games, failures, last seen");
  workers->add_option("--db", o->db, "run database")->required();
  workers->add_option("--format", o->format, "table, csv or json");
  workers->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Workers(*o, context); }, *context.err); };
  });

  CLI::App* model = app.add_subcommand(
      "model",
      "fit the fitness model to a run's stored games: element x rank effects, its best design "
      "point, how well it predicted the tests");
  model->add_option("--db", o->db, "run database")->required();
  model->add_option("--format", o->format, "table, csv or json");
  model->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Model(*o, context); }, *context.err); };
  });

  CLI::App* exporter = app.add_subcommand(
      "export", "write every table of a run as CSV, and its config as JSON, into a directory");
  exporter->add_option("--db", o->db, "run database")->required();
  exporter->add_option("--out", o->out, "directory to write into (created if missing)")->required();
  exporter->add_flag("--force", o->force, "replace files an earlier export left there");
  exporter->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Export(*o, context); }, *context.err); };
  });
}

}  // namespace dca
