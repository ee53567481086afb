#include "master/workers.h"

#include <cmath>

#include <spdlog/spdlog.h>

namespace dca {

namespace {

// What `status` and `serve` show of a run whose master is gone. Best effort: a master failing
// because the database cannot be written cannot write this either.
void MarkStopped(RunStore& store) {
  try {
    store.SetState("stopped");
  } catch (const std::exception& e) {
    spdlog::warn("could not mark the run stopped: {}", e.what());
  }
}

}  // namespace

void WithWorkers(const Config& config, RunStore& store, const RunOptions& options,
                 const nlohmann::json& runner, const std::string& finished,
                 const std::function<void(Broker&)>& play) {
  BrokerOptions broker_options;
  broker_options.endpoint = options.bind;
  if (options.keys) {
    broker_options.keys = transport::LoadServerKeys(*options.keys);
  }
  broker_options.insecure = options.insecure;
  broker_options.run_name = config.name;
  broker_options.runner = runner;
  broker_options.runner_kind = runner.at("kind").get<std::string>();
  broker_options.heartbeat_ms = config.transport.heartbeat_ms;
  broker_options.liveness = config.transport.liveness;
  broker_options.max_attempts = config.transport.max_attempts;
  broker_options.allow_failed_games = config.transport.allow_failed_games;

  zmq::context_t context;
  Broker broker(context, broker_options, store);
  broker.Bind();
  LocalWorkers workers;
  if (options.local_workers > 0) {
    std::vector<std::string> extra = {"--log-level", "warn"};
    if (options.keys) {
      extra.insert(extra.end(), {"--keys", options.keys->string()});
    }
    workers.Start(options.local_workers, broker.endpoint(), options.worker_slots, extra);
  } else {
    spdlog::info("waiting for workers: start them with dca-worker --connect {}", broker.endpoint());
  }
  // Workers cancel their games in progress on a stop; give an rcss game the time to end
  // (SIGTERM, kill_grace_s, SIGKILL, the sweep) before a local worker is killed.
  const auto grace = std::chrono::milliseconds(
      5000 + static_cast<int64_t>(std::ceil(config.rcss.kill_grace_s * 1000.0)));
  try {
    play(broker);
  } catch (const Interrupted&) {
    broker.StopWorkers("the master was asked to stop", grace);
    workers.StopAndWait(grace);
    MarkStopped(store);
    throw;
  } catch (const std::exception& e) {
    broker.StopWorkers("the master failed: " + std::string(e.what()), grace);
    workers.StopAndWait(grace);
    MarkStopped(store);
    throw;
  }
  broker.StopWorkers(finished, grace);
  workers.StopAndWait(grace);
  store.PutInfo("broker", StatusJson(broker.stats()));  // what `status` shows of a finished run
}

}  // namespace dca
