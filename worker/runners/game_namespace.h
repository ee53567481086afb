// A user, network and PID namespace for one game, so that its ports cannot meet any other
// game's and none of its processes can outlive it: the namespace's first process (the holder)
// only waits; killing it makes the kernel kill everything else inside. Needs unprivileged user
// namespaces (or root); Create says why when the kernel refuses.
#pragma once

#include <sys/types.h>

#include <memory>

#include "common/process/child_processes.h"

namespace dca::worker {

class GameNamespace {
 public:
  // Loopback is up inside; nothing else is reachable. The child that makes the namespace is
  // registered in `registry` if given. Throws std::runtime_error.
  static std::unique_ptr<GameNamespace> Create(ChildRegistry* registry = nullptr);
  ~GameNamespace();
  GameNamespace(const GameNamespace&) = delete;
  GameNamespace& operator=(const GameNamespace&) = delete;

  // The holder's pid as this process sees it: SpawnOptions::namespace_holder.
  pid_t holder() const { return holder_; }

 private:
  GameNamespace(pid_t middle, pid_t holder, ChildRegistry* registry)
      : middle_(middle), holder_(holder), registry_(registry) {}

  pid_t middle_;  // the child that made the namespaces and waits for the holder
  pid_t holder_;
  ChildRegistry* registry_;
};

}  // namespace dca::worker
