// The JSON API and the Prometheus metrics of `dca-master serve`, for scripts and for a cluster's
// monitoring. The API's objects have the field names of the query commands' `--format json`
// (docs/queries.md); this file adds only the list of runs and the metrics.
#pragma once

#include <string>
#include <vector>

#include "master/serve/pages.h"

namespace dca::serve {

// /api/runs: a JSON array, one object per run: {"name", "db", "status": the object of `status
// --format json`, or null, "error": null, or why the database could not be read}.
std::string RunsJson(const std::vector<RunLine>& runs);

// /metrics in Prometheus' text exposition format (version 0.0.4): per run (label `run`) whether
// it could be read, its kind and state, games done, failed, queued and asked, games per second,
// workers, slots and busy slots, failed attempts by kind, tests per phase, the best fitness and
// the seconds since the master last wrote. docs/serve.md lists every metric.
std::string MetricsText(const std::vector<RunLine>& runs);

}  // namespace dca::serve
