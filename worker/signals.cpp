#include "worker/signals.h"

#include <signal.h>

#include <atomic>

namespace dca::worker {

namespace {

// The program's only global: a signal handler can reach nothing else, and may only touch a
// lock-free atomic. Everything else reads it through StopSignalCount().
std::atomic<int> g_stop_signals{0};
static_assert(std::atomic<int>::is_always_lock_free);

void CountStopSignal(int /*signal*/) {
  g_stop_signals.fetch_add(1);
}

}  // namespace

void InstallStopSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = CountStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: the main thread's poll must wake up
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

int StopSignalCount() {
  return g_stop_signals.load();
}

void BlockStopSignalsInThisThread() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

}  // namespace dca::worker
