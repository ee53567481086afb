// Processes of a game, for the worker's rcss runner and for the game programs of the process
// kind (worker slots and the master's in-process evaluator alike). Each command starts in a process
// group of its own, so that a team's start script and the players it leaves running in the
// background end together; ending a game sends SIGTERM to every group, SIGKILL after a grace
// period, and sweeps /proc for any process that carries the game's marker in its environment (one
// that left its group with setsid) or belongs to one of its groups, until none is left.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace dca {

// The command could not be started (not found, not executable, bad working directory).
class SpawnError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The children that Spawn and GameNamespace made and that are not reaped yet, shared by the
// slots of a worker. A zombie child outside it is an orphan this process adopted as a
// subreaper (a player whose start script exited, or one that left with setsid), which only
// the sweep of EndGameProcesses reaps; the registry keeps that sweep off other slots' children.
class ChildRegistry {
 public:
  // Holds the registry while `fork` runs, so no sweep can see the new child unregistered.
  pid_t Fork(const std::function<pid_t()>& fork);
  void Remove(pid_t pid);
  bool Contains(pid_t pid) const;

 private:
  mutable std::mutex mutex_;
  std::set<pid_t> children_;
};

struct SpawnOptions {
  std::vector<std::string> argv;  // argv[0] is looked up on the PATH of `env` if it has no '/'
  std::vector<std::string> env;   // the complete environment, "NAME=value"
  std::string cwd;                // empty: the worker's
  int stdin_fd = -1;              // -1: /dev/null
  int stdout_fd = -1;             // -1: /dev/null
  int stderr_fd = -1;
  // SIGKILL when the thread that spawned it ends (PR_SET_PDEATHSIG), so that a kill -9 of this
  // process leaves no child running. Only for a child whose spawning thread outlives it.
  bool die_with_parent = false;
  // > 0: run inside the namespaces of this process (a GameNamespace's holder). The returned
  // pid is then a small relay in this namespace that waits for the command and exits as it did.
  pid_t namespace_holder = -1;
  ChildRegistry* registry = nullptr;  // where the child is registered, if anywhere
};

// Starts the command as the leader of a new process group (its pid is the group's id), with
// signals unblocked and at their defaults. Throws SpawnError naming the reason.
pid_t Spawn(const SpawnOptions& options);

// "exited with code 1", "killed by signal 6 (Aborted)".
std::string DescribeStatus(int wait_status);

// The marker every process of one game carries in its environment.
std::string GameMarker(const std::string& token);

// Running processes that belong to `groups` or whose environment holds the entry `marker`.
std::vector<pid_t> FindGameProcesses(const std::set<pid_t>& groups, const std::string& marker);

// Ends every process of the game as the header says and reaps those that are, or became,
// children of this process (see BecomeSubreaper). `children` are the pids Spawn returned (not
// reaped yet: see PeekExit); `seen` are processes of the game found earlier (FindGameProcesses
// during the game), so that one that escaped its group and died is still reaped; with a
// registry, zombie orphans adopted here are reaped too and reaped children leave it. Returns
// how many processes needed SIGKILL.
int EndGameProcesses(const std::set<pid_t>& groups, const std::set<pid_t>& children,
                     const std::set<pid_t>& seen, const std::string& marker,
                     std::chrono::milliseconds grace, ChildRegistry* registry = nullptr);

// The wait status of `child` if it has exited, without reaping it: a group leader stays a
// zombie until EndGameProcesses, so its group id cannot be reused while the game is ended.
std::optional<int> PeekExit(pid_t child);

// True when every port of `ports` has a UDP socket bound, in the network namespace of the
// group's leader, by a process of `group`: rcssserver is ready for its clients (it prints
// nothing that says so before its output is flushed).
bool GroupHoldsUdpPorts(pid_t group, const std::vector<int>& ports);

// Makes this process the parent of orphans of its descendants (prctl PR_SET_CHILD_SUBREAPER),
// so that players whose start script exited are reaped here, not left as zombies. Idempotent.
void BecomeSubreaper();

}  // namespace dca
