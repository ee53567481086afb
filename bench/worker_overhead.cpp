// dca-bench-worker-overhead: what a real dca-worker with the rcss runner adds to each game. This
// program is the master (a ROUTER on loopback speaking docs/protocol.md) and hands one job at a
// time to a dca-worker of one slot whose games are fake_rcssserver and two fake_teams (the rcss
// runner's test doubles). fake_rcssserver runs behind dca-bench-timed-exec, which records when
// each server started and exited, so
//
//   overhead = (result received - job sent) - (server exit - server start)
//
// is everything but the game: the worker receiving the job, the game's directory, its ports,
// starting the server, and after the game the output drained, processes reaped, logs handled,
// the directory removed and the result sent. The two sides of the game are reported apart
// (before: job sent -> server started; after: server exited -> result received).
#include <filesystem>
#include <iostream>
#include <map>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "bench/support.h"
#include "common/config.h"
#include "common/random.h"
#include "common/wire/messages.h"
#include "tests/support/jobs.h"

namespace dca::bench {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// Short fake games, as tests/rcss makes them.
nlohmann::json FakeConfig(const fs::path& dir, const std::string& timed_exec,
                          const std::string& timing_file, const std::string& server,
                          const std::string& team_binary) {
  const nlohmann::json team = {team_binary, "-h", "{host}", "-p", "{port}", "-t", "{team}"};
  return {{"run", {{"name", "bench-worker-overhead"}, {"seed", 7}}},
          {"design", {{"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
          {"opponents", {{{"name", "Opp"}}}},
          {"evaluation", {{"kind", "rcss"}}},
          {"rcss",
           {{"server",
             {{"command", {timed_exec, timing_file, server}},
              {"parameters",
               {{"server::half_time", 1},
                {"server::nr_extra_halfs", 0},
                {"server::penalty_shoot_outs", false},
                {"server::kick_off_wait", 10},
                {"server::game_over_wait", 10}}}}},
            {"team", {{"name", "Optimised"}, {"command", team}}},
            {"opponents", {{"Opp", {{"command", team}}}}},
            {"work_dir", (dir / "work").string()},
            {"lock_dir", (dir / "locks").string()},
            {"timeouts", {{"start_s", 5}, {"connect_s", 5}, {"game_s", 20}, {"kill_grace_s", 0.5}}},
            {"logs", {{"keep", "failed"}, {"dir", (dir / "logs").string()}}}}}};
}

double NsToMs(long long ns) {
  return static_cast<double>(ns) / 1e6;
}

long long SteadyNs(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

int Main(int argc, char** argv) {
  CLI::App app{"dca-bench-worker-overhead: a real dca-worker's cost per rcss game"};
  std::string worker = DCA_WORKER_BINARY, timed_exec = DCA_TIMED_EXEC_BINARY;
  std::string server = DCA_FAKE_RCSSSERVER, team = DCA_FAKE_TEAM, dir, csv, json_file;
  int games = 50;
  app.add_option("--games", games, "games to play, one at a time (default 50)");
  app.add_option("--worker", worker, "dca-worker binary");
  app.add_option("--server", server, "fake_rcssserver binary (tests/fakes)");
  app.add_option("--team", team, "fake_team binary (tests/fakes)");
  app.add_option("--dir", dir, "scratch directory (default: a fresh one under /tmp)");
  app.add_option("--csv", csv, "write every game's times here");
  app.add_option("--json", json_file, "write the summary here");
  CLI11_PARSE(app, argc, argv);
  if (server.empty() || team.empty()) {
    std::cerr << "error: build with DCA_BUILD_TESTS=ON for the fakes, or give --server/--team\n";
    return 2;
  }
  if (dir.empty()) {
    dir = testing::MakeTempDir("dca-bench");
  }
  const fs::path d(dir);
  fs::create_directories(d);
  const std::string timing = (d / "server-times.txt").string();
  fs::remove(timing);
  const Config config = ParseConfig(FakeConfig(d, timed_exec, timing, server, team), d);
  const nlohmann::json runner = {
      {"kind", "rcss"}, {"cores_per_game", 1.0}, {"config", config.effective}};

  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  router.bind("tcp://127.0.0.1:*");
  const std::string endpoint = router.get(zmq::sockopt::last_endpoint);
  testing::ChildProcess worker_process(
      {worker, "--connect", endpoint, "--slots", "1", "--name", "bench", "--log-level", "warn"},
      (d / "worker.log").string());

  auto send = [&](const std::string& id, const wire::Message& m) {
    router.send(zmq::buffer(id), zmq::send_flags::sndmore);
    router.send(zmq::buffer(wire::Encode(m)), zmq::send_flags::none);
  };
  std::string peer;
  int next = 0;
  std::map<uint64_t, std::pair<Clock::time_point, Clock::time_point>> round_trip;  // by seed
  std::map<int64_t, uint64_t> seed_of;
  int failures = 0;
  auto send_job = [&] {
    // A lease as long as the master's.
    const wire::Job job = testing::InitialDesignJob(config, next + 1, next, std::string(32, 'f'));
    seed_of[job.job] = job.match.seed;
    round_trip[job.match.seed].first = Clock::now();
    send(peer, job);
    ++next;
  };
  const Clock::time_point deadline = Clock::now() + std::chrono::minutes(10);
  Clock::time_point last_beat = Clock::now();
  int done = 0;
  while (done < games && Clock::now() < deadline) {
    if (!worker_process.Running()) {
      throw std::runtime_error("dca-worker exited; see " + (d / "worker.log").string());
    }
    zmq::pollitem_t items[] = {{router.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, milliseconds(100));
    zmq::message_t id, frame;
    while (router.recv(id, zmq::recv_flags::dontwait)) {
      (void)router.recv(frame, zmq::recv_flags::none);
      const Clock::time_point now = Clock::now();
      const wire::Message message = wire::Decode(frame.to_string_view());
      if (std::holds_alternative<wire::Hello>(message)) {
        peer = id.to_string();
        send(peer, wire::Welcome{wire::kProtocolVersion, "bench-worker-overhead", runner, 1000, 5});
      } else if (std::holds_alternative<wire::Ready>(message)) {
        if (next == 0) {
          send_job();
        }
      } else if (const auto* result = std::get_if<wire::Result>(&message)) {
        round_trip[seed_of[result->job]].second = now;
        if (result->failure) {
          ++failures;
          std::cerr << "game failed: " << result->failure->kind << ": " << result->failure->detail
                    << "\n";
        }
        send(peer, wire::Ack{{result->job}});
        if (++done < games) {
          send_job();
        }
      }
    }
    if (!peer.empty() && Clock::now() - last_beat > milliseconds(500)) {
      send(peer, wire::Heartbeat{});
      last_beat = Clock::now();
    }
  }
  send(peer, wire::Stop{"benchmark done"});
  worker_process.Wait(std::chrono::seconds(15));

  Table per_game({"game", "round_trip_ms", "game_ms", "overhead_ms", "before_ms", "after_ms"});
  std::vector<double> overhead, before, after, game_ms;
  std::istringstream lines(testing::ReadFile(timing));
  std::map<uint64_t, std::pair<long long, long long>> server_times;
  for (std::string seed; lines >> seed;) {
    long long start = 0, end = 0;
    lines >> start >> end;
    server_times[std::stoull(seed)] = {start, end};
  }
  for (int g = 0; g < done; ++g) {
    const uint64_t seed = GameSeed(config.seed, 0, g);
    const auto it = server_times.find(seed);
    if (it == server_times.end()) {
      continue;  // a retried or failed game: no single server run to subtract
    }
    const auto [sent, received] = round_trip[seed];
    const double trip = NsToMs(SteadyNs(received) - SteadyNs(sent));
    const double game = NsToMs(it->second.second - it->second.first);
    const double b = NsToMs(it->second.first - SteadyNs(sent));
    const double a = NsToMs(SteadyNs(received) - it->second.second);
    overhead.push_back(trip - game);
    before.push_back(b);
    after.push_back(a);
    game_ms.push_back(game);
    per_game.Add({std::to_string(g), Fixed(trip, 2), Fixed(game, 2), Fixed(trip - game, 2),
                  Fixed(b, 2), Fixed(a, 2)});
  }
  Table table({"per game (ms)", "median", "p90", "max"});
  auto row = [&](const char* name, const std::vector<double>& v) {
    table.Add(
        {name, Fixed(Quantile(v, 0.5), 2), Fixed(Quantile(v, 0.9), 2), Fixed(Quantile(v, 1.0), 2)});
  };
  row("overhead (trip - game)", overhead);
  row("  before: job sent -> server start", before);
  row("  after: server exit -> result in", after);
  row("game (server start -> exit)", game_ms);
  std::cout << "machine: " << MachineFacts().dump() << "\n"
            << overhead.size() << " games measured, " << failures << " failed\n"
            << table.Text();
  WriteIfAsked(csv, per_game.Csv());
  WriteJsonIfAsked(json_file, nlohmann::json{{"machine", MachineFacts()},
                                             {"games", overhead.size()},
                                             {"failures", failures},
                                             {"summary", table.Json()}});
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
