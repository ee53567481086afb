// dca-bench-scale: one master, a thousand workers. A few simulated-worker processes each hold
// hundreds of DEALER sockets that speak the real protocol (hello, welcome, ready, job, result,
// ack, heartbeat, stop, bye; docs/protocol.md) and play each job as the surrogate model does,
// but by a timer of about a second instead of a thread per slot, so a 2-core machine can stand
// in for a 4,000-slot cluster. It measures what a cluster would see of the master:
//
//   - the time from a result sent to the next job received on that connection (per slot),
//     counted only when the next job is of the same test (at the end of a test there is no next
//     job to give until the search has decided on the next test), and apart for a test's first
//     3.5 game lengths, whose games all started together and end in waves;
//   - how many of the slots are busy, second by second;
//   - the master's CPU and RSS (/proc/PID/stat and status), its database's size, and the games
//     it has stored, sampled every second: the curve goes to CSV.
//
// The search is the real one (a config of large tests, so that thousands of slots have work),
// and the outcomes are the surrogate's, so the run is the same one any other evaluation of the
// config would make.
#include <signal.h>
#include <sqlite3.h>
#include <sys/epoll.h>
#include <unistd.h>

#include <csignal>
#include <deque>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <queue>
#include <random>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "bench/support.h"
#include "common/config.h"
#include "common/surrogate.h"
#include "common/wire/messages.h"

namespace dca::bench {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

volatile std::sig_atomic_t g_stop = 0;

// Five elements and one opponent: the search makes about twenty tests, each large enough to
// keep 4,000 slots busy for several seconds.
nlohmann::json ScaleConfig(int games_per_test, double game_seconds) {
  return {{"run", {{"name", "bench-scale"}, {"seed", 2019}}},
          {"design", {{"elements", {1, 2, 3, 4, 5}}, {"initial", {5, 4, 3, 2, 1}}}},
          {"opponents",
           {{{"name", "MT2018"},
             {"weight", 1.0},
             {"surrogate", {{"goals_for", {0.0, 1.5}}, {"goals_against", {8.0, 0.0}}}}}}},
          {"evaluation", {{"kind", "surrogate"}}},
          {"surrogate",
           {{"role_weights", {{"1", 0.9}, {"2", 0.7}, {"3", 0.5}, {"4", 0.3}, {"5", 0.1}}},
            {"game_seconds", game_seconds}}},
          {"search",
           {{"phase1", {{"initial_games", games_per_test}, {"games", games_per_test}}},
            {"phase2",
             {{"reevaluate_games", games_per_test},
              {"games", games_per_test},
              {"tests", 8},
              {"t_start", 0.1},
              {"t_step", 0.01}}}}}};
}

// ---- the simulated workers ----------------------------------------------------------------

struct Connection {
  zmq::socket_t socket;
  std::string name;
  bool welcomed = false;
  bool stopped = false;
  Clock::time_point last_sent;
  // Results sent and not yet answered by a job: when, and of which test.
  std::deque<std::pair<Clock::time_point, int64_t>> waiting;
};

struct Game {
  Clock::time_point end;
  size_t connection = 0;
  int64_t test = 0;
  wire::Result result;
  bool operator>(const Game& other) const { return end > other.end; }
};

int Simulate(const std::string& endpoint, int sockets, int slots, double game_ms, int index,
             const std::string& out_file) {
  std::signal(SIGTERM, [](int) { g_stop = 1; });
  zmq::context_t context;
  std::vector<Connection> connections;
  connections.reserve(static_cast<size_t>(sockets));
  const std::string host = "sim" + std::to_string(index);
  for (int i = 0; i < sockets; ++i) {
    Connection c;
    c.socket = zmq::socket_t(context, zmq::socket_type::dealer);
    c.name = host + "-" + std::to_string(i);
    c.socket.set(zmq::sockopt::linger, 0);
    c.socket.set(zmq::sockopt::sndhwm, 0);
    c.socket.set(zmq::sockopt::rcvhwm, 0);
    c.socket.connect(endpoint);
    // Reads batches, as dca-worker does: the master's ack and next job come in one frame.
    c.socket.send(zmq::buffer(wire::Encode(wire::Hello{
                      wire::kProtocolVersion, c.name, host, getpid(), {"surrogate"}, true})),
                  zmq::send_flags::none);
    c.last_sent = Clock::now();
    connections.push_back(std::move(c));
  }
  auto send = [](Connection& c, const wire::Message& m) {
    c.socket.send(zmq::buffer(wire::Encode(m)), zmq::send_flags::none);
    c.last_sent = Clock::now();
  };

  std::optional<SurrogateModel> model;
  int heartbeat_ms = 1000;
  std::priority_queue<Game, std::vector<Game>, std::greater<>> playing;
  std::mt19937_64 random(static_cast<uint64_t>(index) * 7919 + 17);
  // Real games do not all last the same: +-10 %, so slots do not move in lockstep.
  std::uniform_real_distribution<double> length(0.9 * game_ms, 1.1 * game_ms);
  std::vector<double> same_test_ms, next_test_ms;
  // For each same-test wait: seconds since this simulator got the first job of that test. A
  // test starts with every slot idle, so its first games start and end together.
  std::vector<double> same_test_since_s;
  std::map<int64_t, Clock::time_point> first_job_of_test;
  nlohmann::json busy = nlohmann::json::array();
  int64_t games = 0;
  int stopped = 0;
  Clock::time_point next_sample = Clock::now();
  Clock::time_point next_heartbeat_scan = Clock::now();

  // zmq_poll over hundreds of sockets costs a system call and a command check per socket per
  // wake-up, which made the simulator, not the master, the slow end. epoll on the sockets'
  // ZMQ_FD wakes only for the busy ones; a socket is drained whenever its descriptor fires,
  // after every send (a send can consume the descriptor's signal) and, as a safety net, all of
  // them every 100 ms.
  const int epoll = epoll_create1(0);
  for (size_t i = 0; i < connections.size(); ++i) {
    epoll_event event{};
    event.events = EPOLLIN;
    event.data.u64 = i;
    const int fd = connections[i].socket.get(zmq::sockopt::fd);
    epoll_ctl(epoll, EPOLL_CTL_ADD, fd, &event);
  }
  auto drain = [&](size_t i) {
    Connection& c = connections[i];
    zmq::message_t frame;
    while (c.socket.recv(frame, zmq::recv_flags::dontwait)) {
      for (const wire::Message& message : wire::DecodeFrame(frame.to_string_view())) {
        if (const auto* job = std::get_if<wire::Job>(&message)) {
          const Clock::time_point got = Clock::now();
          first_job_of_test.try_emplace(job->match.test, got);
          if (!c.waiting.empty()) {
            const auto [sent, test] = c.waiting.front();
            c.waiting.pop_front();
            const double ms = std::chrono::duration<double, std::milli>(got - sent).count();
            if (test == job->match.test) {
              same_test_ms.push_back(ms);
              same_test_since_s.push_back(Seconds(got - first_job_of_test.at(test)));
            } else {
              next_test_ms.push_back(ms);
            }
          }
          GameOutcome outcome = model->Play(job->match);
          outcome.duration_s = game_ms / 1000.0;
          playing.push(
              Game{got + std::chrono::microseconds(static_cast<int64_t>(length(random) * 1000.0)),
                   i, job->match.test,
                   wire::Result{job->job, job->attempt, job->lease, outcome, std::nullopt}});
        } else if (const auto* welcome = std::get_if<wire::Welcome>(&message)) {
          if (!model) {
            const Config config = ParseConfig(welcome->runner.at("config"), fs::current_path());
            model.emplace(config.surrogate, config.opponents);
          }
          heartbeat_ms = welcome->heartbeat_ms;
          c.welcomed = true;
          send(c, wire::Ready{slots});
        } else if (std::holds_alternative<wire::Stop>(message)) {
          if (!c.stopped) {
            c.stopped = true;
            ++stopped;
            send(c, wire::Bye{});
          }
        }
        // ack, heartbeat: nothing to do (a simulated worker never resends).
      }
    }
  };
  Clock::time_point next_sweep = Clock::now();
  std::vector<epoll_event> events(connections.size());
  while (!g_stop && (stopped < sockets || !playing.empty())) {
    Clock::time_point now = Clock::now();
    auto timeout = milliseconds(100);
    if (!playing.empty()) {
      timeout = std::clamp(std::chrono::ceil<milliseconds>(playing.top().end - now),
                           milliseconds(0), timeout);
    }
    const int ready = epoll_wait(epoll, events.data(), static_cast<int>(events.size()),
                                 static_cast<int>(timeout.count()));
    for (int e = 0; e < ready; ++e) {
      drain(events[static_cast<size_t>(e)].data.u64);
    }
    if (Clock::now() >= next_sweep) {
      next_sweep = Clock::now() + milliseconds(100);
      for (size_t i = 0; i < connections.size(); ++i) {
        drain(i);
      }
    }
    now = Clock::now();
    while (!playing.empty() && playing.top().end <= now) {
      const Game& game = playing.top();
      Connection& c = connections[game.connection];
      const size_t played = game.connection;
      send(c, game.result);
      c.waiting.emplace_back(Clock::now(), game.test);
      ++games;
      playing.pop();
      drain(played);
    }
    if (now >= next_heartbeat_scan) {
      next_heartbeat_scan = now + milliseconds(heartbeat_ms / 4);
      for (Connection& c : connections) {
        if (c.welcomed && now - c.last_sent >= milliseconds(heartbeat_ms)) {
          send(c, wire::Heartbeat{});
        }
      }
      for (size_t i = 0; i < connections.size(); ++i) {
        drain(i);
      }
    }
    if (now >= next_sample) {
      next_sample += std::chrono::seconds(1);
      busy.push_back(
          {std::chrono::duration<double>(now.time_since_epoch()).count(), playing.size()});
    }
  }
  const nlohmann::json out = {{"games", games},
                              {"same_test_ms", same_test_ms},
                              {"same_test_since_s", same_test_since_s},
                              {"next_test_ms", next_test_ms},
                              {"busy", busy}};
  close(epoll);
  testing::WriteFile(out_file, out.dump());
  return 0;
}

// ---- the benchmark --------------------------------------------------------------------------

// The games the master has stored: exactly, by counting the jobs (for the end), or cheaply,
// from the counters it writes every 2 s (for the curve, so the sampling barely loads the file).
int64_t StoredResults(const std::string& db_path, bool exact) {
  sqlite3* db = nullptr;
  int64_t results = -1;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 200);
    sqlite3_stmt* stmt = nullptr;
    const char* sql = exact ? "SELECT COUNT(*) FROM jobs WHERE state = 'done'"
                            : "SELECT value FROM meta WHERE key = 'info.broker'";
    if (sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr) == SQLITE_OK &&
        sqlite3_step(stmt) == SQLITE_ROW) {
      if (exact) {
        results = sqlite3_column_int64(stmt, 0);
      } else {
        const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
        results = nlohmann::json::parse(text).value("results", int64_t{-1});
      }
    }
    sqlite3_finalize(stmt);
  }
  sqlite3_close(db);
  return results;
}

int64_t FileBytes(const std::string& path) {
  std::error_code error;
  const auto size = fs::file_size(path, error);
  return error ? 0 : static_cast<int64_t>(size);
}

// Least-squares slope of y over x.
double Slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  const double d = n * sxx - sx * sx;
  return d != 0 ? (n * sxy - sx * sy) / d : 0;
}

int Main(int argc, char** argv) {
  CLI::App app{"dca-bench-scale: one master, many simulated workers"};
  std::string master = DCA_MASTER_BINARY, dir, csv, json_file, endpoint, out;
  int workers = 1000, slots = 4, processes = 2, games_per_test = 35000, sim_index = -1, sockets = 0;
  double game_ms = 1000;
  app.add_option("--workers", workers, "simulated worker connections (default 1000)");
  app.add_option("--slots", slots, "slots of each (default 4)");
  app.add_option("--game-ms", game_ms, "length of a game in ms, +-10 % (default 1000)");
  app.add_option("--processes", processes, "processes holding the connections (default 2)");
  app.add_option("--games-per-test", games_per_test, "games of every test (default 35000)");
  app.add_option("--dir", dir, "scratch directory (default: a fresh one under /tmp)");
  app.add_option("--master", master, "dca-master binary");
  app.add_option("--csv", csv, "write the per-second curve here");
  app.add_option("--json", json_file, "write the summary here");
  // Internal: the simulated-worker processes.
  app.add_option("--simulate", sim_index)->group("");
  app.add_option("--endpoint", endpoint)->group("");
  app.add_option("--sockets", sockets)->group("");
  app.add_option("--out", out)->group("");
  CLI11_PARSE(app, argc, argv);
  if (sim_index >= 0) {
    return Simulate(endpoint, sockets, slots, game_ms, sim_index, out);
  }

  if (dir.empty()) {
    dir = testing::MakeTempDir("dca-bench");
  }
  fs::create_directories(dir);
  const fs::path d(dir);
  const std::string config_file = (d / "config.json").string();
  const std::string db = (d / "run.db").string();
  fs::remove(db);
  testing::WriteFile(config_file, ScaleConfig(games_per_test, game_ms / 1000.0).dump(2));
  const nlohmann::json machine = MachineFacts();
  std::cerr << "machine: " << machine.dump() << "\nscratch: " << dir << "\n";

  const std::string bind = "tcp://127.0.0.1:" + std::to_string(testing::FreeTcpPort());
  const Clock::time_point start = Clock::now();
  testing::ChildProcess master_process(
      {master, "run", "--config", config_file, "--db", db, "--bind", bind, "--insecure"},
      (d / "master.log").string());
  std::vector<std::unique_ptr<testing::ChildProcess>> sims;
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  for (int p = 0; p < processes; ++p) {
    const int count = workers / processes + (p < workers % processes ? 1 : 0);
    sims.push_back(std::make_unique<testing::ChildProcess>(
        std::vector<std::string>{self, "--simulate", std::to_string(p), "--endpoint", bind,
                                 "--sockets", std::to_string(count), "--slots",
                                 std::to_string(slots), "--game-ms", std::to_string(game_ms),
                                 "--out", (d / ("sim" + std::to_string(p) + ".json")).string()},
        (d / ("sim" + std::to_string(p) + ".log")).string()));
  }

  Table curve({"t_s", "games_stored", "master_cpu_s", "master_cpu_share",
               "master_runqueue_wait_share", "master_rss_kib", "db_bytes"});
  std::vector<double> xs_games, ys_rss;
  ProcSample last{};
  double last_t = 0, last_wait = 0;
  int64_t peak_rss = 0;
  std::cerr << "running " << workers << " x " << slots << " slots, games of " << game_ms
            << " ms ...\n";
  while (master_process.Running()) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const ProcSample sample = SampleProcess(master_process.pid());
    if (sample.rss_kib == 0) {
      continue;  // exited meanwhile
    }
    const double t = Seconds(Clock::now() - start);
    const int64_t stored = StoredResults(db, false);
    const int64_t bytes = FileBytes(db) + FileBytes(db + "-wal");
    const double share = (sample.cpu_seconds - last.cpu_seconds) / (t - last_t);
    const double wait = RunQueueWaitSeconds(master_process.pid());
    curve.Add({Fixed(t, 1), std::to_string(stored), Fixed(sample.cpu_seconds, 2), Fixed(share, 3),
               Fixed((wait - last_wait) / (t - last_t), 3), std::to_string(sample.rss_kib),
               std::to_string(bytes)});
    last_wait = wait;
    peak_rss = std::max(peak_rss, sample.rss_kib);
    if (stored > 0) {
      xs_games.push_back(static_cast<double>(stored));
      ys_rss.push_back(static_cast<double>(sample.rss_kib));
    }
    last = sample;
    last_t = t;
    if (static_cast<int>(t) % 10 == 0) {
      std::cerr << "  " << Fixed(t, 0) << " s: " << stored << " games, RSS " << sample.rss_kib
                << " KiB, CPU " << Fixed(share * 100, 0) << "%\n";
    }
  }
  const double seconds = Seconds(Clock::now() - start);
  const double master_wait = last_wait;
  if (master_process.Wait(milliseconds(0)) != 0) {
    throw std::runtime_error("dca-master failed; see " + (d / "master.log").string());
  }
  std::vector<double> same, next;
  // Same-test waits in a test's first waves of results, and after them.
  std::vector<double> early, later;
  const double early_s = 3.5 * game_ms / 1000.0;
  std::map<int64_t, double> busy_by_second;
  int64_t games = 0;
  for (int p = 0; p < processes; ++p) {
    sims[static_cast<size_t>(p)]->Wait(std::chrono::seconds(30));
    const nlohmann::json r = nlohmann::json::parse(
        testing::ReadFile((d / ("sim" + std::to_string(p) + ".json")).string()));
    games += r["games"].get<int64_t>();
    const auto& same_ms = r["same_test_ms"];
    const auto& since = r["same_test_since_s"];
    for (size_t i = 0; i < same_ms.size(); ++i) {
      const double v = same_ms[i].get<double>();
      same.push_back(v);
      (since[i].get<double>() < early_s ? early : later).push_back(v);
    }
    for (double v : r["next_test_ms"]) {
      next.push_back(v);
    }
    for (const auto& b : r["busy"]) {
      busy_by_second[static_cast<int64_t>(b[0].get<double>())] += b[1].get<double>();
    }
  }
  const int64_t final_db = FileBytes(db);
  const int64_t stored = StoredResults(db, true);
  // Slots busy: of every second of the run, and the median second.
  std::vector<double> busy;
  for (const auto& [second, count] : busy_by_second) {
    busy.push_back(count / static_cast<double>(workers * slots));
  }
  double busy_mean = 0;
  for (double b : busy) {
    busy_mean += b / static_cast<double>(busy.size());
  }
  // Memory against games, after the first 10 % (start-up: caches, the first test's jobs).
  std::vector<double> xs, ys;
  for (size_t i = 0; i < xs_games.size(); ++i) {
    if (xs_games[i] >= 0.1 * static_cast<double>(stored)) {
      xs.push_back(xs_games[i]);
      ys.push_back(ys_rss[i]);
    }
  }
  const double rss_slope = Slope(xs, ys) * 100000.0;  // KiB per 100,000 games
  const double cpu_share = master_process.cpu_seconds() / seconds;

  Table table({"metric", "value"});
  table.Add({"connections x slots", std::to_string(workers) + " x " + std::to_string(slots)});
  table.Add({"game length (ms, +-10%)", Fixed(game_ms, 0)});
  table.Add({"games stored", std::to_string(stored)});
  table.Add({"wall seconds", Fixed(seconds, 1)});
  table.Add({"games/s", Fixed(static_cast<double>(stored) / seconds, 0)});
  table.Add({"ideal games/s (all slots busy)", Fixed(workers * slots * 1000.0 / game_ms, 0)});
  table.Add({"slots busy, mean of seconds", Fixed(busy_mean, 3)});
  table.Add({"slots busy, median second", Fixed(Quantile(busy, 0.5), 3)});
  table.Add({"result->job ms p50 (same test)", Fixed(Quantile(same, 0.5), 2)});
  table.Add({"result->job ms p99 (same test)", Fixed(Quantile(same, 0.99), 2)});
  table.Add({"result->job ms max (same test)", Fixed(Quantile(same, 1.0), 2)});
  table.Add({"samples (same test)", std::to_string(same.size())});
  table.Add({"... p99, a test's first 3.5 game lengths", Fixed(Quantile(early, 0.99), 2)});
  table.Add({"... p99, after them", Fixed(Quantile(later, 0.99), 2)});
  table.Add({"... samples after them", std::to_string(later.size())});
  table.Add({"result->job ms p50 (next test)", Fixed(Quantile(next, 0.5), 1)});
  table.Add({"samples (next test)", std::to_string(next.size())});
  table.Add({"master CPU s", Fixed(master_process.cpu_seconds(), 1)});
  table.Add({"master CPU share of a core", Fixed(cpu_share, 3)});
  table.Add({"master threads' runqueue wait s", Fixed(master_wait, 1)});
  table.Add({"master CPU s per 1000 games",
             Fixed(master_process.cpu_seconds() * 1000.0 / static_cast<double>(stored), 4)});
  table.Add({"master peak RSS MiB (wait4)",
             Fixed(static_cast<double>(master_process.max_rss_kib()) / 1024.0, 1)});
  table.Add({"master RSS slope KiB/100k games", Fixed(rss_slope, 1)});
  table.Add({"database bytes/game", Fixed(static_cast<double>(final_db) /
                                              static_cast<double>(std::max<int64_t>(1, stored)),
                                          1)});
  std::cout << table.Text();
  WriteIfAsked(csv, curve.Csv());
  WriteJsonIfAsked(json_file, nlohmann::json{{"machine", machine},
                                             {"summary", table.Json()},
                                             {"games_played_by_simulators", games}});
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
