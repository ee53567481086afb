// dca-bench-throughput: the master's end-to-end rate against the floor of ZeroMQ and SQLite on
// the same machine, in one run (the machine is shared and noisy, so only side-by-side ratios
// mean much).
//
//   1. dca: the real dca-master (--bind, no local workers) and W real dca-worker processes on
//      loopback play a surrogate config of zero-length games to its end; every result is
//      durable in the SQLite file (WAL, synchronous=NORMAL) before it is acknowledged.
//      Reported: games/s from the master's start to its exit, its CPU seconds per 1,000 games
//      and peak RSS (wait4), the workers' CPU seconds, the database's bytes per game, the
//      broker's commits.
//   2. ZeroMQ floor: the same number of job-sized frames out and result-sized frames back
//      (sizes of the real wire messages of this run) between a ROUTER and W DEALERs with the
//      same credit.
//   3. SQLite floor: the same rows (jobs and attempts) inserted in the same batch sizes.
#include <sqlite3.h>

#include <filesystem>
#include <iostream>
#include <regex>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/floors.h"
#include "bench/support.h"
#include "common/wire/messages.h"

namespace dca::bench {
namespace {

namespace fs = std::filesystem;

struct DcaRun {
  int64_t games = 0;
  int64_t tests = 0;
  int64_t commits = 0;
  double seconds = 0;
  double master_cpu = 0;
  double workers_cpu = 0;  // all worker processes together
  int64_t master_rss_kib = 0;
  int64_t db_bytes = 0;
  std::string worker, assignment;
  size_t job_bytes = 0, result_bytes = 0;
};

// Scales every game count of the config, for a shorter or longer run of the same shape.
nlohmann::json Scaled(nlohmann::json config, double scale) {
  for (const char* phase : {"phase1", "phase2"}) {
    for (const char* key : {"initial_games", "games", "reevaluate_games"}) {
      auto& search = config["search"][phase];
      if (search.contains(key)) {
        search[key] = std::max<int64_t>(2, std::llround(search[key].get<double>() * scale));
      }
    }
  }
  return config;
}

// Reads what the run stored: game and test counts, and one real job to size the messages by.
void ReadRun(const std::string& db_path, DcaRun& run) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  auto query = [&](const char* sql, const std::function<void(sqlite3_stmt*)>& row) {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string("cannot read the run: ") + sqlite3_errmsg(db));
    }
    while (sqlite3_step(stmt) == SQLITE_ROW) {
      row(stmt);
    }
    sqlite3_finalize(stmt);
  };
  auto text = [](sqlite3_stmt* s, int c) {
    return std::string(reinterpret_cast<const char*>(sqlite3_column_text(s, c)));
  };
  query("SELECT COUNT(*), COUNT(DISTINCT test) FROM jobs WHERE state = 'done'", [&](auto* s) {
    run.games = sqlite3_column_int64(s, 0);
    run.tests = sqlite3_column_int64(s, 1);
  });
  // The largest ids and indexes make the longest messages of the run.
  query(
      "SELECT job, test, opponent, game, seed, side, assignment, worker, goals_for, goals_against, "
      "duration_s FROM jobs WHERE state = 'done' ORDER BY job DESC LIMIT 1",
      [&](auto* s) {
        wire::Job job;
        job.job = sqlite3_column_int64(s, 0);
        job.attempt = 1;
        job.lease = std::string(32, 'f');  // as long as the master's
        job.match.test = sqlite3_column_int64(s, 1);
        job.match.opponent = sqlite3_column_int(s, 2);
        job.match.game_index = sqlite3_column_int(s, 3);
        job.match.seed = static_cast<uint64_t>(sqlite3_column_int64(s, 4));
        job.match.side = text(s, 5) == "left" ? Side::kLeft : Side::kRight;
        run.assignment = text(s, 6);
        std::vector<Element> order;
        std::istringstream in(run.assignment);
        for (Element e; in >> e;) {
          order.push_back(e);
        }
        job.match.design = DesignPoint(order);
        run.worker = text(s, 7);
        const GameOutcome outcome{sqlite3_column_int(s, 8), sqlite3_column_int(s, 9),
                                  sqlite3_column_double(s, 10)};
        run.job_bytes = wire::Encode(job).size();
        run.result_bytes =
            wire::Encode(wire::Result{job.job, 1, std::string(32, '0'), outcome, std::nullopt})
                .size();
      });
  sqlite3_close(db);
}

DcaRun RunDca(const std::string& master, const std::string& worker, const fs::path& dir,
              const nlohmann::json& config, int workers, int slots, int prefetch) {
  const std::string config_file = (dir / "config.json").string();
  const std::string db = (dir / "run.db").string();
  fs::remove(db);
  fs::remove(dir / "master.log");  // the child appends, and the commits are read from it
  testing::WriteFile(config_file, config.dump(2));
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(testing::FreeTcpPort());

  DcaRun run;
  const Clock::time_point start = Clock::now();
  testing::ChildProcess master_process(
      {master, "run", "--config", config_file, "--db", db, "--bind", endpoint, "--insecure"},
      (dir / "master.log").string());
  std::vector<std::unique_ptr<testing::ChildProcess>> worker_processes;
  for (int w = 0; w < workers; ++w) {
    std::vector<std::string> args = {worker,
                                     "--connect",
                                     endpoint,
                                     "--slots",
                                     std::to_string(slots),
                                     "--name",
                                     "w" + std::to_string(w),
                                     "--log-level",
                                     "warn"};
    if (prefetch > 0) {  // only then, so a dca-worker from before --prefetch can be measured too
      args.insert(args.end(), {"--prefetch", std::to_string(prefetch)});
    }
    worker_processes.push_back(std::make_unique<testing::ChildProcess>(
        args, (dir / ("worker" + std::to_string(w) + ".log")).string()));
  }
  const int code = master_process.Wait(std::chrono::hours(1));
  run.seconds = Seconds(Clock::now() - start);
  if (code != 0) {
    throw std::runtime_error("dca-master exited with " + std::to_string(code) + "; see " +
                             (dir / "master.log").string());
  }
  run.master_cpu = master_process.cpu_seconds();
  run.master_rss_kib = master_process.max_rss_kib();
  for (auto& w : worker_processes) {
    w->Wait(std::chrono::seconds(15));
    run.workers_cpu += w->cpu_seconds();
  }
  ReadRun(db, run);
  run.db_bytes = static_cast<int64_t>(fs::file_size(db));
  std::smatch match;
  const std::string log = testing::ReadFile((dir / "master.log").string());
  if (std::regex_search(log, match, std::regex(R"(broker: (\d+) results in (\d+) commits)"))) {
    run.commits = std::stoll(match[2]);
  }
  return run;
}

int Main(int argc, char** argv) {
  CLI::App app{"dca-bench-throughput: dca's master against the ZeroMQ and SQLite floor"};
  std::string config_file = std::string(DCA_SOURCE_DIR) + "/configs/demo.json";
  std::string master = DCA_MASTER_BINARY, worker = DCA_WORKER_BINARY, dir, csv, json_file;
  int workers = 1, slots = 32, prefetch = 0;
  double scale = 1.0;
  app.add_option("--config", config_file, "surrogate config to run (default configs/demo.json)");
  app.add_option("--scale", scale, "multiply every game count of the config (default 1)");
  app.add_option("--workers", workers, "dca-worker processes (default 1)");
  app.add_option("--slots", slots, "slots of each worker (default 32)");
  app.add_option("--prefetch", prefetch,
                 "jobs each worker holds queued beyond its slots (dca-worker --prefetch; the "
                 "ZeroMQ floor gets the same credit, slots + prefetch; default 0)");
  app.add_option("--dir", dir, "scratch directory (default: a fresh one under /tmp)");
  app.add_option("--master", master, "dca-master binary");
  app.add_option("--worker", worker, "dca-worker binary");
  app.add_option("--csv", csv, "also write the table as CSV here");
  app.add_option("--json", json_file, "also write everything as JSON here");
  CLI11_PARSE(app, argc, argv);

  if (dir.empty()) {
    dir = testing::MakeTempDir("dca-bench");
  }
  fs::create_directories(dir);
  nlohmann::json config = Scaled(nlohmann::json::parse(testing::ReadFile(config_file)), scale);
  config["evaluation"] = {{"kind", "surrogate"}};
  config["surrogate"]["game_seconds"] = 0;
  const nlohmann::json machine = MachineFacts();
  std::cerr << "machine: " << machine.dump() << "\nscratch: " << dir << "\n";

  std::cerr << "dca: master + " << workers << " worker(s) x " << slots << " slots + " << prefetch
            << " prefetch ...\n";
  const DcaRun run = RunDca(master, worker, dir, config, workers, slots, prefetch);
  const int64_t commits = std::max<int64_t>(1, run.commits);
  const int64_t attempts_batch = std::max<int64_t>(1, run.games / commits);
  const int64_t jobs_batch = std::max<int64_t>(1, run.games / std::max<int64_t>(1, run.tests));
  std::cerr << "zeromq floor: " << run.games << " x (" << run.job_bytes << " B out, "
            << run.result_bytes << " B back) ...\n";
  const FloorResult zmq =
      ZmqFloor(run.games, workers, slots + prefetch, run.job_bytes, run.result_bytes);
  std::cerr << "sqlite floor: " << run.games << " games, jobs in batches of " << jobs_batch
            << ", attempts in batches of " << attempts_batch << " ...\n";
  const FloorResult sql = SqliteFloor((fs::path(dir) / "floor.db").string(), run.games, jobs_batch,
                                      attempts_batch, run.worker, run.assignment);

  const double dca_rate = static_cast<double>(run.games) / run.seconds;
  const double lower = std::min(zmq.rate(), sql.rate());
  auto per_1000 = [](double cpu, int64_t games) {
    return Fixed(cpu * 1000.0 / static_cast<double>(games), 4);
  };
  Table table(
      {"measurement", "games", "seconds", "games/s", "dca/this", "cpu_s/1000", "peak_rss_MiB"});
  table.Add({"dca end to end", std::to_string(run.games), Fixed(run.seconds, 2), Fixed(dca_rate, 0),
             "1.000", per_1000(run.master_cpu, run.games),
             Fixed(static_cast<double>(run.master_rss_kib) / 1024.0, 1)});
  table.Add({"zeromq floor", std::to_string(zmq.games), Fixed(zmq.seconds, 2), Fixed(zmq.rate(), 0),
             Fixed(dca_rate / zmq.rate(), 3), per_1000(zmq.cpu_seconds, zmq.games), ""});
  table.Add({"sqlite floor", std::to_string(sql.games), Fixed(sql.seconds, 2), Fixed(sql.rate(), 0),
             Fixed(dca_rate / sql.rate(), 3), per_1000(sql.cpu_seconds, sql.games), ""});
  std::cout << table.Text();
  std::cout << "dca / lower floor: " << Fixed(dca_rate / lower, 3) << "; " << run.tests
            << " tests, " << run.commits << " commits (" << attempts_batch
            << " games each), database " << run.db_bytes << " B = "
            << Fixed(static_cast<double>(run.db_bytes) / static_cast<double>(run.games), 1)
            << " B/game; job " << run.job_bytes << " B, result " << run.result_bytes << " B\n";
  std::cout << "master CPU " << Fixed(run.master_cpu, 2) << " s over " << Fixed(run.seconds, 2)
            << " s wall (" << Fixed(100.0 * run.master_cpu / run.seconds, 0)
            << "% of a core); workers CPU " << Fixed(run.workers_cpu, 2) << " s ("
            << per_1000(run.workers_cpu, run.games) << " s per 1,000 games)\n";

  WriteIfAsked(csv, table.Csv());
  if (!json_file.empty()) {
    const nlohmann::json out = {
        {"machine", machine},
        {"workers", workers},
        {"slots", slots},
        {"prefetch", prefetch},
        {"games", run.games},
        {"tests", run.tests},
        {"commits", run.commits},
        {"job_bytes", run.job_bytes},
        {"result_bytes", run.result_bytes},
        {"db_bytes", run.db_bytes},
        {"db_bytes_per_game", static_cast<double>(run.db_bytes) / static_cast<double>(run.games)},
        {"dca",
         {{"seconds", run.seconds},
          {"games_per_s", dca_rate},
          {"master_cpu_s", run.master_cpu},
          {"workers_cpu_s", run.workers_cpu},
          {"master_peak_rss_kib", run.master_rss_kib}}},
        {"zeromq_floor",
         {{"seconds", zmq.seconds}, {"games_per_s", zmq.rate()}, {"cpu_s", zmq.cpu_seconds}}},
        {"sqlite_floor",
         {{"seconds", sql.seconds},
          {"games_per_s", sql.rate()},
          {"cpu_s", sql.cpu_seconds},
          {"jobs_batch", jobs_batch},
          {"attempts_batch", attempts_batch}}},
        {"ratio_to_zeromq", dca_rate / zmq.rate()},
        {"ratio_to_sqlite", dca_rate / sql.rate()},
        {"ratio_to_lower_floor", dca_rate / lower},
        {"table", table.Json()}};
    WriteJsonIfAsked(json_file, out);
  }
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
