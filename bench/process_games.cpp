// dca-bench-process: how many games per second the process kind sustains, side by side with
// the built-in surrogate in one run (the machine is shared and noisy, so only figures measured
// together compare). Per game source (the surrogate; bench/programs/echo_game.py, a Python
// program of a few lines; dca-bench-echo-game, its C++ twin; examples/process/surrogate_game.py,
// the surrogate's model in Python):
//
//   1. runner: `slots` threads of this process, each a runner of its own (ProgramRunner: one
//      program per thread, as a worker's slots have), play games back to back.
//   2. worker: this program is the master (a ROUTER on loopback speaking docs/protocol.md) of
//      one real dca-worker with `slots` slots and --prefetch; it keeps slots + prefetch jobs
//      out and answers each result with an ack and the next job.
#include <filesystem>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "bench/support.h"
#include "common/config.h"
#include "common/process/program_runner.h"
#include "common/surrogate.h"
#include "common/wire/messages.h"
#include "tests/support/jobs.h"

namespace dca::bench {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

struct Source {
  std::string name;
  std::vector<std::string> command;  // empty: the built-in surrogate
};

nlohmann::json BaseConfig() {
  return {{"run", {{"name", "bench-process"}, {"seed", 7}}},
          {"design", {{"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
          {"opponents",
           {{{"name", "HELIOS2018"},
             {"surrogate", {{"goals_for", {0.0, 0.4}}, {"goals_against", {14.3, 0.0}}}}}}}};
}

Config SourceConfig(const Source& source, const fs::path& dir) {
  nlohmann::json config = BaseConfig();
  if (source.command.empty()) {
    config["evaluation"] = {{"kind", "surrogate"}};
  } else {
    config["evaluation"] = {{"kind", "process"}};
    config["process"] = {{"command", source.command}, {"timeout_s", 10}};
  }
  testing::WriteFile((dir / "config.json").string(), config.dump(2));  // the Python model's
  return ParseConfig(config, dir);
}

// Games/s of `slots` threads, each playing `games` games on a runner of its own.
double RunnerRate(const Config& config, int slots, int games) {
  const SurrogateModel model(config.surrogate, config.opponents);
  const auto program =
      std::make_shared<const ProgramGames>(MakeProgramGames(config, BatchGames::kSearch));
  std::vector<std::unique_ptr<MatchRunner>> runners;
  for (int s = 0; s < slots; ++s) {
    if (config.evaluation_kind == "surrogate") {
      runners.push_back(std::make_unique<SurrogateRunner>(model));
    } else {
      runners.push_back(std::make_unique<ProgramRunner>(program, s));
    }
    runners.back()->Play(testing::InitialDesignJob(config, 1, 0, "").match);  // started
  }
  const Clock::time_point start = Clock::now();
  std::vector<std::thread> threads;
  for (int s = 0; s < slots; ++s) {
    threads.emplace_back([&, s] {
      for (int g = 0; g < games; ++g) {
        wire::Job job = testing::InitialDesignJob(config, g + 1, g, "");
        job.match.id = job.job;
        runners[s]->Play(job.match);
      }
    });
  }
  for (std::thread& t : threads) {
    t.join();
  }
  return slots * games / Seconds(Clock::now() - start);
}

struct WorkerRun {
  double rate = 0;
  int failures = 0;
  double worker_cpu = 0;
};

// Games/s of one real dca-worker with `slots` slots and `prefetch` jobs queued, over `games`.
WorkerRun WorkerRate(const std::string& worker, const Config& config, const fs::path& dir,
                     int slots, int prefetch, int games) {
  const std::string kind = config.evaluation_kind;
  const nlohmann::json runner = {
      {"kind", kind}, {"cores_per_game", 1.0}, {"config", config.effective}};
  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  router.set(zmq::sockopt::sndhwm, 0);
  router.set(zmq::sockopt::rcvhwm, 0);
  router.bind("tcp://127.0.0.1:*");
  const std::string endpoint = router.get(zmq::sockopt::last_endpoint);
  testing::ChildProcess worker_process(
      {worker, "--connect", endpoint, "--slots", std::to_string(slots), "--prefetch",
       std::to_string(prefetch), "--name", "bench", "--log-level", "warn"},
      (dir / "worker.log").string());
  auto send = [&](const std::string& id, const wire::Message& m) {
    router.send(zmq::buffer(id), zmq::send_flags::sndmore);
    router.send(zmq::buffer(wire::Encode(m)), zmq::send_flags::none);
  };
  std::string peer;
  int next = 0;
  int done = 0;
  WorkerRun run;
  const std::string lease(32, 'f');
  auto send_job = [&] {
    if (next < games) {
      send(peer, testing::InitialDesignJob(config, next + 1, next, lease));
      ++next;
    }
  };
  Clock::time_point start{};
  Clock::time_point last_beat = Clock::now();
  const Clock::time_point deadline = Clock::now() + std::chrono::minutes(10);
  while (done < games && Clock::now() < deadline) {
    if (!worker_process.Running()) {
      throw std::runtime_error("dca-worker exited; see " + (dir / "worker.log").string());
    }
    zmq::pollitem_t items[] = {{router.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, milliseconds(100));
    zmq::message_t id, frame;
    while (router.recv(id, zmq::recv_flags::dontwait)) {
      (void)router.recv(frame, zmq::recv_flags::none);
      const wire::Message message = wire::Decode(frame.to_string_view());
      if (std::holds_alternative<wire::Hello>(message)) {
        peer = id.to_string();
        send(peer, wire::Welcome{wire::kProtocolVersion, "bench-process", runner, 1000, 5});
      } else if (std::holds_alternative<wire::Ready>(message)) {
        if (next == 0) {
          start = Clock::now();
          for (int i = 0; i < slots + prefetch; ++i) {
            send_job();
          }
        }
      } else if (const auto* result = std::get_if<wire::Result>(&message)) {
        run.failures += result->failure.has_value();
        send(peer, wire::Ack{{result->job}});
        ++done;
        send_job();
      }
    }
    if (!peer.empty() && Clock::now() - last_beat > milliseconds(500)) {
      send(peer, wire::Heartbeat{});
      last_beat = Clock::now();
    }
  }
  run.rate = done / Seconds(Clock::now() - start);
  send(peer, wire::Stop{"benchmark done"});
  worker_process.Wait(std::chrono::seconds(15));
  run.worker_cpu = worker_process.cpu_seconds();
  return run;
}

int Main(int argc, char** argv) {
  CLI::App app{"dca-bench-process: games/s of game programs against the built-in surrogate"};
  std::string worker = DCA_WORKER_BINARY, echo = DCA_ECHO_GAME_BINARY, python = "python3", dir, csv,
              json_file;
  int slots = 2, prefetch = 64, games = 40000, runner_games = 20000;
  app.add_option("--games", games, "games through the worker per source (default 40000)");
  app.add_option("--runner-games", runner_games, "games per thread in process (default 20000)");
  app.add_option("--slots", slots, "slots, and threads in process (default 2)");
  app.add_option("--prefetch", prefetch, "dca-worker --prefetch (default 64)");
  app.add_option("--worker", worker, "dca-worker binary");
  app.add_option("--python", python, "the Python interpreter (default python3)");
  app.add_option("--dir", dir, "scratch directory (default: a fresh one under /tmp)");
  app.add_option("--csv", csv, "also write the table as CSV here");
  app.add_option("--json", json_file, "also write the table as JSON here");
  CLI11_PARSE(app, argc, argv);
  if (dir.empty()) {
    dir = testing::MakeTempDir("dca-bench");
  }
  const fs::path d(dir);
  fs::create_directories(d);
  const std::string source_dir = DCA_SOURCE_DIR;
  const std::vector<Source> sources = {
      {"surrogate (built in)", {}},
      {"Python echo", {python, source_dir + "/bench/programs/echo_game.py"}},
      {"C++ echo", {echo}},
      {"Python surrogate model",
       {python, source_dir + "/examples/process/surrogate_game.py", (d / "config.json").string()}},
  };
  std::cerr << "machine: " << MachineFacts().dump() << "\nscratch: " << dir << "\n";
  Table table({"games from", "in process, games/s", "through dca-worker, games/s",
               "worker CPU s / 1,000", "failed"});
  for (const Source& source : sources) {
    std::cerr << source.name << " ...\n";
    const Config config = SourceConfig(source, d);
    const double in_process = RunnerRate(config, slots, runner_games);
    const WorkerRun through = WorkerRate(worker, config, d, slots, prefetch, games);
    table.Add({source.name, Fixed(in_process, 0), Fixed(through.rate, 0),
               Fixed(through.worker_cpu * 1000.0 / games, 4), std::to_string(through.failures)});
  }
  std::cout << "machine: " << MachineFacts().dump() << "\n"
            << slots << " slots, prefetch " << prefetch << ", " << games
            << " games through the worker per source\n"
            << table.Text();
  WriteIfAsked(csv, table.Csv());
  WriteJsonIfAsked(json_file, nlohmann::json{{"machine", MachineFacts()}, {"table", table.Json()}});
  return 0;
}

}  // namespace
}  // namespace dca::bench

int main(int argc, char** argv) {
  return dca::bench::GuardedMain(dca::bench::Main, argc, argv);
}
