// The worker's command line, as main.cpp parsed it.
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>

namespace dca::worker {

// What SIGTERM/SIGINT does to games in progress (docs/worker.md).
enum class OnTerm {
  kFinish,   // play every job already received, report, wait for acks, exit
  kAbandon,  // report jobs not yet started as abandoned, exit once running games end
};

struct WorkerOptions {
  std::string endpoint;                       // the master's ROUTER, e.g. tcp://node1:5555
  std::optional<int> slots;                   // unset: DefaultSlots(cores_per_game)
  int prefetch = 0;                           // jobs asked for beyond the slots (ready.prefetch)
  std::string name;                           // empty: "host:pid"
  std::optional<std::filesystem::path> keys;  // CURVE key directory; unset: plain TCP
  OnTerm on_term = OnTerm::kFinish;
  // Give up (exit code kExitUnreached) when no master has welcomed this worker this long after
  // it started or lost its master; 0: keep trying for ever (a master that starts later is
  // found).
  std::chrono::seconds connect_timeout{0};
};

// The worker found no master within --connect-timeout-s.
inline constexpr int kExitUnreached = 4;

}  // namespace dca::worker
