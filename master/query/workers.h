// The `workers` query: every worker that took part in a run, with its identity (docs/protocol.md)
// and quarantine state, the slots it offered, its leases, counted games and failures, and when
// the master last heard of it. The CLI, the API and the pages of `dca-master serve` all read
// workers through ReadWorkers.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "master/query/formats.h"
#include "master/store/run_store.h"

namespace dca {

// One worker: what the summaries count of it (worker_totals) and what the workers table keeps
// of its identity. A worker that said hello but never took a lease has zero counts; one of a
// file older than schema 3, or seen by no hello since, has no identity row.
struct WorkerLine {
  WorkerTotals totals;
  std::optional<WorkerRecord> identity;
  // The later of the two rows' last_seen.
  std::string last_seen() const;
};

// table, csv, json.
std::vector<Format> WorkerFormats();

// Every worker of the run, by name.
std::vector<WorkerLine> ReadWorkers(const RunStore& store);

//   csv    worker,authenticated,host,slots,leases,games,failures,first_leased_at,last_leased_at,
//          last_seen,quarantined_at,quarantine_reason, values as stored, empty when absent
//          (quarantined_at and quarantine_reason only while it is in quarantine)
//   json   an array of objects with the csv keys, null for absent values, authenticated a bool
//   table  worker, host, slots, leases, games, failures, first_leased_at, last_leased_at,
//          last_seen, quarantined (since when), times to the second
// Throws std::invalid_argument for other formats.
std::string FormatWorkers(const std::vector<WorkerLine>& workers, Format format);

}  // namespace dca
