// SIGTERM and SIGINT: the handler only counts them; the session's loop reads the count between
// polls, so a signal never interrupts anything but the main thread's wait.
#pragma once

namespace dca::worker {

// Installs the counting handler for SIGTERM and SIGINT (without SA_RESTART, so a blocked
// zmq_poll returns with EINTR and the loop notices at once).
void InstallStopSignalHandlers();

// How many SIGTERM/SIGINT arrived since start.
int StopSignalCount();

// Blocks SIGTERM and SIGINT in the calling thread, for threads that must not take them (slot
// threads), so that they are delivered to the main thread.
void BlockStopSignalsInThisThread();

}  // namespace dca::worker
