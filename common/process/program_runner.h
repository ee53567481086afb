// The process kind's MatchRunner: turns each job into a request of the protocol
// (docs/evaluation.md "Games from a program") and plays it on one GameProgram, the slot's.
// Worker slots and the master's in-process evaluator both play through it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/match.h"
#include "common/process/child_processes.h"
#include "common/process/game_program.h"

namespace dca {

// What every program game of a run needs, shared by the runners of its slots.
struct ProgramGames {
  ProcessConfig process;
  std::string run;  // the run's name: {run}
  std::vector<Element> elements;
  std::vector<std::string> opponents;  // names, by index
  BatchGames batch = BatchGames::kSearch;
  std::vector<BatchVariant> variants;  // kEvaluate: by test index
  // The programs' processes, so that a sweep of adopted orphans leaves them to their runner.
  std::shared_ptr<ChildRegistry> registry = std::make_shared<ChildRegistry>();
};

ProgramGames MakeProgramGames(const Config& config, BatchGames batch);

// The request line of one game (without its newline); `id` is the job's id as a string.
// Throws std::invalid_argument for a job that is not of the run (a design that is not a
// permutation of its elements, an opponent, variant or team that does not exist).
nlohmann::json ProgramRequest(const ProgramGames& games, const MatchJob& job,
                              const std::string& id);

class ProgramRunner : public MatchRunner {
 public:
  // `slot` fills {slot} of process.command; the program starts at the first game.
  ProgramRunner(std::shared_ptr<const ProgramGames> games, int slot);

  // The id is the job's (MatchJob::id), or "<test>.<opponent>.<game>" for a job without one.
  GameOutcome Play(const MatchJob& job) override;
  void Cancel() override { program_.Cancel(); }
  // A request other than a game, on the same program (GameProgram::Ask).
  nlohmann::json Ask(const nlohmann::json& request) { return program_.Ask(request); }

  pid_t program_pid() const { return program_.pid(); }

 private:
  std::shared_ptr<const ProgramGames> games_;
  GameProgram program_;
};

}  // namespace dca
