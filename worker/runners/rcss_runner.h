// Real games: per game one rcssserver in synch mode and both teams, started from the config's
// rcss section (docs/rcss.md). Play returns the outcome of a valid game or throws GameFailure
// with the failure's class; either way no process of the game outlives Play.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "common/config.h"
#include "common/match.h"
#include "common/process/child_processes.h"

namespace dca::worker {

// What all games of a run share; made once per run (MakeRcssGames), read by every slot.
struct RcssGames {
  std::string run;
  std::vector<Element> elements;
  std::vector<std::string> opponents;  // the config's opponent names, by index
  RcssConfig rcss;
  bool isolate = false;  // each game in its own namespaces (rcss.isolation resolved)
  // The worker's children across slots (see ChildRegistry); the only mutable part.
  std::shared_ptr<ChildRegistry> children = std::make_shared<ChildRegistry>();
};

// Resolves rcss.isolation: "auto" uses namespaces when the kernel allows them. Makes this
// process a subreaper (BecomeSubreaper) so orphaned players are reaped. Throws
// std::runtime_error when "namespaces" were asked for and cannot be had.
std::shared_ptr<const RcssGames> MakeRcssGames(const Config& config);

class RcssRunner : public MatchRunner {
 public:
  explicit RcssRunner(std::shared_ptr<const RcssGames> games) : games_(std::move(games)) {}

  // Throws GameFailure for a game that failed, std::invalid_argument for a job that does not
  // belong to the run (design or opponent).
  GameOutcome Play(const MatchJob& job) override;
  // The game in progress ends within a tick (its processes as after any game) with a
  // GameFailure of kind "abandoned".
  void Cancel() override { cancelled_.store(true); }

 private:
  std::shared_ptr<const RcssGames> games_;
  std::atomic<bool> cancelled_{false};
};

}  // namespace dca::worker
