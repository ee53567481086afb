// Turns the runner spec of a welcome ({"kind", "cores_per_game", "config"}) into match runners.
// The worker plays the kinds RunnerKinds() lists; it says so in its hello.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/match.h"

namespace dca::worker {

// The spec cannot be played here (unknown kind, bad config); the worker exits with code 3.
class RunnerSpecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Makes runners of one spec. Shared by the slot threads: NewRunner is safe to call from any
// thread, each runner it returns serves one thread at a time (MatchRunner's contract).
class RunnerFactory {
 public:
  virtual ~RunnerFactory() = default;
  virtual const std::string& kind() const = 0;
  // Cores one game occupies; sets the default slot count (worker/cores.h).
  virtual double cores_per_game() const = 0;
  // `slot`: the slot thread's index, 0-based (the process kind's {slot}).
  virtual std::unique_ptr<MatchRunner> NewRunner(int slot) const = 0;
};

// The runner kinds this worker can play, for its hello.
std::vector<std::string> RunnerKinds();

// Throws RunnerSpecError naming the problem. "cores_per_game" defaults to 1.0 when absent.
//
// kind "surrogate": config is an experiment config (ParseConfig); games come from
// SurrogateModel, and each takes surrogate.game_seconds of wall time (the runner sleeps out
// the rest), so that orchestration benchmarks see games that last.
//
// kind "process": games from the config's process.command (common/process/program_runner.h),
// one program per slot, started at the slot's first game and kept for the next ones.
std::shared_ptr<const RunnerFactory> MakeRunnerFactory(const nlohmann::json& spec);

}  // namespace dca::worker
