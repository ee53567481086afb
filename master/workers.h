// The workers of a run (a search, a batch evaluation, a tournament): a broker bound for
// workers, the local dca-worker processes the options ask for, and a clean stop that tells
// every worker why.
#pragma once

#include <chrono>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "common/config.h"
#include "master/broker/broker.h"
#include "master/local_workers.h"
#include "master/run.h"
#include "master/store/run_store.h"

namespace dca {

// Binds the broker (with the config's transport settings and `runner` as the welcome's runner
// spec), starts the local workers, runs `play` and stops the workers with a reason that says
// how `play` ended (`finished` when it returned); rethrows what it threw.
void WithWorkers(const Config& config, RunStore& store, const RunOptions& options,
                 const nlohmann::json& runner, const std::string& finished,
                 const std::function<void(Broker&)>& play);

}  // namespace dca
