// dca-bench-serve: what `dca-master serve` and `status` cost on a large run, and what a page
// left open costs the master (issue 19). Both parts run side by side in one process, so the
// ratios hold on a shared, noisy machine.
//
// Reads: the given run database (the 657,000-game demo, `./scripts/demo.sh`) as it is (schema
// 4, with the summaries the master keeps) and a copy turned back into schema 3 (the summaries
// dropped: what every database was before). Round after round, alternating the two, it times
// the `status` command (the real binary, start to end), and the run page and its live update
// through a real `dca-master serve` (HTTP on loopback).
//
// Commits: a fresh run database with --jobs queued games; the master's commit (RunStore::
// Commit: a batch of leases and results, as the broker writes them) every --commit-ms, timed
// one by one, alternately with nothing else reading the file and with a `dca-master serve` on
// it and --pollers clients each asking for the run page's live update every --poll-ms (an open
// browser tab asks every 2000 ms).
#include <sqlite3.h>

#include <atomic>
#include <filesystem>
#include <iostream>
#include <thread>

#include <httplib.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/support.h"
#include "master/store/run_store.h"

namespace dca::bench {
namespace {

namespace fs = std::filesystem;

struct Options {
  std::string db;
  int rounds = 5;
  int64_t jobs = 400000;
  int batch = 50;
  int commit_ms = 10;
  double phase_seconds = 10;
  int pollers = 8;
  int poll_ms = 2000;
  std::string csv, json;
};

// A schema-3 copy of `from`: the summaries and the index of schema 4 dropped, as the dca before
// them wrote the file.
void MakeSchema3Copy(const fs::path& from, const fs::path& to) {
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  sqlite3* db = nullptr;
  if (sqlite3_open(to.c_str(), &db) != SQLITE_OK ||
      sqlite3_exec(db,
                   "DROP TABLE job_totals; DROP TABLE worker_totals; "
                   "DROP TABLE recent_activity; DROP INDEX attempts_unsuccessful; "
                   "PRAGMA user_version = 3; VACUUM;",
                   nullptr, nullptr, nullptr) != SQLITE_OK) {
    const std::string message = db ? sqlite3_errmsg(db) : "cannot open";
    sqlite3_close(db);
    throw std::runtime_error("cannot make a schema-3 copy " + to.string() + ": " + message);
  }
  sqlite3_close(db);
}

double TimeCommand(const std::vector<std::string>& command, const fs::path& log) {
  const Clock::time_point start = Clock::now();
  testing::ChildProcess child(command, log.string());
  if (child.Wait(std::chrono::minutes(2)) != 0) {
    throw std::runtime_error(command[1] + " failed; see " + log.string());
  }
  return Seconds(Clock::now() - start);
}

double TimeGet(httplib::Client& client, const std::string& path) {
  const Clock::time_point start = Clock::now();
  const httplib::Result r = client.Get(path);
  if (!r || r->status != 200) {
    throw std::runtime_error("GET " + path + " failed");
  }
  return Seconds(Clock::now() - start);
}

// A `dca-master serve` of `dbs` on a free port, up when this returns.
struct Server {
  Server(const std::vector<fs::path>& dbs, const fs::path& log)
      : port(testing::FreeTcpPort()),
        token_file(log.string() + ".token"),
        child(Command(dbs, port, token_file), log.string()) {
    for (int i = 0; i < 200; ++i) {
      httplib::Client probe("127.0.0.1", port);
      if (probe.Get("/api/runs")) {
        token = testing::ReadFile(token_file.string()).substr(0, 32);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    throw std::runtime_error("dca-master serve did not start; see " + log.string());
  }
  ~Server() {
    child.Signal(SIGTERM);
    child.Wait(std::chrono::seconds(10));
  }
  // A client that sends the server's token, as a script or Prometheus would.
  httplib::Client Client() const {
    httplib::Client client("127.0.0.1", port);
    client.set_bearer_token_auth(token);
    return client;
  }
  static std::vector<std::string> Command(const std::vector<fs::path>& dbs, int port,
                                          const fs::path& token_file) {
    std::vector<std::string> command = {DCA_MASTER_BINARY, "serve",
                                        "--listen",        "127.0.0.1:" + std::to_string(port),
                                        "--token-file",    token_file.string()};
    for (const fs::path& db : dbs) {
      command.insert(command.end(), {"--db", db.string()});
    }
    return command;
  }
  int port;
  fs::path token_file;  // made by serve on its start
  testing::ChildProcess child;
  std::string token;
};

void Reads(const Options& o, const fs::path& scratch, Table& table) {
  const fs::path v4 = scratch / "demo4.db", v3 = scratch / "demo3.db";
  fs::copy_file(o.db, v4, fs::copy_options::overwrite_existing);
  MakeSchema3Copy(o.db, v3);
  Server server({v3, v4}, scratch / "serve-reads.log");
  httplib::Client client = server.Client();
  client.set_read_timeout(60);
  std::map<std::string, std::vector<double>> times;
  for (int round = 0; round < o.rounds; ++round) {
    for (const auto& [schema, db] : {std::pair{"3", v3}, {"4", v4}}) {
      const std::string name = db.stem().string();
      times["status " + std::string(schema)].push_back(
          TimeCommand({DCA_MASTER_BINARY, "status", "--db", db.string()}, scratch / "status.log"));
      times["page " + std::string(schema)].push_back(TimeGet(client, "/runs/" + name));
      times["live " + std::string(schema)].push_back(TimeGet(client, "/runs/" + name + "/live"));
      times["api " + std::string(schema)].push_back(TimeGet(client, "/api/runs/" + name));
    }
  }
  for (const auto& [what, label] : {std::pair{"status", "dca-master status (process)"},
                                    {"page", "GET /runs/NAME (run page)"},
                                    {"live", "GET /runs/NAME/live (each refresh)"},
                                    {"api", "GET /api/runs/NAME (status JSON)"}}) {
    const double before = Quantile(times[std::string(what) + " 3"], 0.5);
    const double after = Quantile(times[std::string(what) + " 4"], 0.5);
    table.Add(
        {label, Fixed(before * 1000, 1), Fixed(after * 1000, 1), Fixed(before / after, 1) + "x"});
  }
}

// The jobs the commit phases lease and finish: one test's worth after another.
std::vector<int64_t> MakeJobs(RunStore& store, int64_t count) {
  std::vector<int64_t> ids;
  const DesignPoint design({2, 3, 4, 5, 6, 7, 8, 9, 10, 11});
  for (int64_t test = 0; static_cast<int64_t>(ids.size()) < count; ++test) {
    std::vector<MatchJob> jobs;
    for (int opponent = 0; opponent < 3; ++opponent) {
      for (int game = 0; game < 5000; ++game) {
        jobs.push_back(MatchJob{.test = test,
                                .opponent = opponent,
                                .game_index = game,
                                .seed = static_cast<uint64_t>(game),
                                .side = Side::kLeft,
                                .design = design});
      }
    }
    for (const JobRecord& job : store.EnsureJobs(jobs)) {
      ids.push_back(job.id);
    }
  }
  return ids;
}

struct Latency {
  std::vector<double> ms;
  int64_t commits = 0;
};

// Commits batches of leases and results every commit_ms for the phase; times each Commit.
void CommitPhase(RunStore& store, const Options& o, const std::vector<int64_t>& jobs, size_t& next,
                 Latency& latency) {
  const Clock::time_point end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                   std::chrono::duration<double>(o.phase_seconds));
  Clock::time_point due = Clock::now();
  while (Clock::now() < end && next + static_cast<size_t>(o.batch) <= jobs.size()) {
    JobWrites writes;
    for (int i = 0; i < o.batch; ++i) {
      const int64_t job = jobs[next + static_cast<size_t>(i)];
      // A lease token of the broker's length (32 hex digits).
      writes.leased.push_back(
          {job, 1, "bench-worker", "", "", "0123456789abcdef0123456789abcdef", false});
      writes.ended.push_back({job, 1, "bench-worker", "ok", "", "", false});
      writes.done.push_back({job, 1, "bench-worker", {i % 3, i % 2, 600.0}});
    }
    next += static_cast<size_t>(o.batch);
    const Clock::time_point start = Clock::now();
    store.Commit(writes);
    latency.ms.push_back(Seconds(Clock::now() - start) * 1000);
    ++latency.commits;
    due += std::chrono::milliseconds(o.commit_ms);
    std::this_thread::sleep_until(due);
  }
}

void Commits(const Options& o, const fs::path& scratch, Table& table) {
  const fs::path db = scratch / "commits.db";
  RunStore store = RunStore::Open(db, RunStore::Mode::kReadWrite);
  store.SaveConfig(nlohmann::json::parse(
      R"({"run": {"name": "commits"}, "opponents": [{"name": "A"}, {"name": "B"}, {"name": "C"}]})"));
  std::cout << "making " << o.jobs << " jobs ...\n";
  const std::vector<int64_t> jobs = MakeJobs(store, o.jobs);
  size_t next = 0;
  Latency alone, polled;
  std::atomic<int64_t> polls{0};
  for (int round = 0; round < o.rounds; ++round) {
    CommitPhase(store, o, jobs, next, alone);
    Server server({db}, scratch / "serve-commits.log");
    std::atomic<bool> stop{false};
    std::vector<std::thread> pollers;
    for (int p = 0; p < o.pollers; ++p) {
      pollers.emplace_back([&, p] {
        httplib::Client client = server.Client();
        // Spread over the interval, as tabs opened at different moments are.
        std::this_thread::sleep_for(std::chrono::milliseconds(o.poll_ms * p / o.pollers));
        while (!stop) {
          const Clock::time_point start = Clock::now();
          if (client.Get("/runs/commits/live")) {
            ++polls;
          }
          std::this_thread::sleep_until(start + std::chrono::milliseconds(o.poll_ms));
        }
      });
    }
    CommitPhase(store, o, jobs, next, polled);
    stop = true;
    for (std::thread& poller : pollers) {
      poller.join();
    }
  }
  for (const double q : {0.5, 0.99, 1.0}) {
    const double a = Quantile(alone.ms, q), b = Quantile(polled.ms, q);
    table.Add({q == 1.0 ? "commit latency, max" : "commit latency, p" + Fixed(q * 100, 0),
               Fixed(a, 2), Fixed(b, 2), Fixed(b / a, 2) + "x"});
  }
  table.Add({"commits timed", std::to_string(alone.commits), std::to_string(polled.commits),
             std::to_string(polls.load()) + " polls"});
}

int Run(int argc, char** argv) {
  CLI::App app{"dca-bench-serve: status and serve on a large run; commit latency with pages open"};
  Options o;
  app.add_option("--db", o.db, "a large finished run database (the demo's)")->required();
  app.add_option("--rounds", o.rounds, "rounds of each measurement");
  app.add_option("--jobs", o.jobs, "games made for the commit phases");
  app.add_option("--batch", o.batch, "games per commit");
  app.add_option("--commit-ms", o.commit_ms, "a commit every so many ms");
  app.add_option("--phase-seconds", o.phase_seconds, "length of each commit phase");
  app.add_option("--pollers", o.pollers, "clients polling the run page's live update");
  app.add_option("--poll-ms", o.poll_ms, "each poller's interval");
  app.add_option("--csv", o.csv, "write the table as CSV");
  app.add_option("--json", o.json, "write the table and the machine as JSON");
  CLI11_PARSE(app, argc, argv);
  const fs::path scratch = testing::MakeTempDir("dca-bench");
  std::cout << "machine " << MachineFacts().dump() << "\n";

  Table reads({"what", "schema 3 ms (median)", "schema 4 ms (median)", "speed-up"});
  Reads(o, scratch, reads);
  std::cout << "\nreads of " << o.db << ", " << o.rounds << " rounds\n" << reads.Text();

  Table commits({"what", "no reader", "serve + pollers", "ratio"});
  Commits(o, scratch, commits);
  std::cout << "\ncommits of " << o.batch << " games every " << o.commit_ms << " ms, " << o.pollers
            << " pollers every " << o.poll_ms << " ms, " << o.rounds << " rounds of "
            << o.phase_seconds << " s each\n"
            << commits.Text();
  WriteIfAsked(o.csv, reads.Csv() + "\n" + commits.Csv());
  WriteJsonIfAsked(o.json, nlohmann::json{{"machine", MachineFacts()},
                                          {"reads", reads.Json()},
                                          {"commits", commits.Json()}});
  fs::remove_all(scratch);
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Run, argc, argv);
}
