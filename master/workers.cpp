#include "master/workers.h"

#include <cmath>
#include <optional>

#include <spdlog/spdlog.h>

#include "master/private_link.h"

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
  // Declared before the broker, so that the socket's directory goes after the socket.
  std::optional<PrivateSocketDirectory> private_link;
  if (options.bind.empty()) {
    private_link.emplace();
    broker_options.endpoint = private_link->endpoint();
  } else {
    broker_options.endpoint = options.bind;
  }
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
  broker_options.quarantine_after = config.transport.quarantine_after;
  broker_options.drain = options.drain;
  broker_options.reload_requests = options.reload_requests;

  // Leases a killed master left open are ended before any new one goes out; their results
  // still count should their workers send them (the tokens are kept).
  if (const int64_t ended = store.EndOpenLeases("lost", "the master stopped"); ended > 0) {
    spdlog::info("ended {} leases the last master left open (lost: the master stopped)", ended);
  }
  if (options.retry_failed) {
    const int64_t retried = store.RetryFailedJobs();
    const std::string message =
        fmt::format("--retry-failed: {} jobs that had failed for good get new attempts", retried);
    spdlog::info("{}", message);
    if (retried > 0) {
      store.LogEvent("info", message);
    }
  }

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
    spdlog::info("waiting for workers: start them with dca-worker --connect {}{}",
                 broker.endpoint(), options.keys ? " --keys " + options.keys->string() : "");
  }
  // Workers cancel their games in progress on a stop; give an rcss game the time to end
  // (SIGTERM, kill_grace_s, SIGKILL, the sweep) before a local worker is killed.
  const auto grace = std::chrono::milliseconds(
      5000 + static_cast<int64_t>(std::ceil(config.rcss.kill_grace_s * 1000.0)));
  // However it ends, no lease stays open: a game whose result did not come in the grace is
  // ended as the master stopping (a result that still comes to a later master counts).
  // On a failure (a full disk, say) what went wrong comes first: these writes are best effort.
  auto stop = [&](const std::string& why, bool failed) {
    try {
      broker.StopWorkers(why, grace);
      workers.StopAndWait(grace);
      if (const int64_t open = store.EndOpenLeases("lost", "the master stopped"); open > 0) {
        spdlog::info("{} games in progress were abandoned", open);
      }
      store.PutInfo("broker", StatusJson(broker.stats()));  // what `status` shows afterwards
    } catch (const std::exception& e) {
      if (!failed) {
        throw;
      }
      workers.StopAndWait(grace);
      spdlog::warn("while stopping: {}", e.what());
    }
  };
  try {
    play(broker);
  } catch (const Interrupted&) {
    stop("the master was asked to stop", false);
    MarkStopped(store);
    throw;
  } catch (const std::exception& e) {
    stop("the master failed: " + std::string(e.what()), true);
    MarkStopped(store);
    throw;
  }
  stop(finished, false);
}

}  // namespace dca
