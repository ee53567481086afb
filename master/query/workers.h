// The `workers` query: every worker that took part in a run, with the slots it offered, its
// leases, counted games and failures, and when the master last heard of it. The CLI, the API
// and the pages of `dca-master serve` all read workers through ReadWorkers.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "master/query/formats.h"
#include "master/store/run_store.h"

namespace dca {

// table, csv, json.
std::vector<Format> WorkerFormats();

// Every worker of the run, by name.
std::vector<WorkerTotals> ReadWorkers(const RunStore& store);

//   csv    worker,slots,leases,games,failures,first_leased_at,last_leased_at,last_seen, values
//          as stored, empty when absent
//   json   an array of objects with the csv keys, null for absent values
//   table  the same columns, times to the second
// Throws std::invalid_argument for other formats.
std::string FormatWorkers(const std::vector<WorkerTotals>& workers, Format format);

}  // namespace dca
