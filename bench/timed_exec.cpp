// dca-bench-timed-exec FILE PROGRAM [ARGS...]: runs PROGRAM and appends one line to FILE when it
// exits: "<seed> <start_ns> <end_ns>", the seed from a `player::random_seed=N` argument and the
// times from CLOCK_MONOTONIC (the clock of std::chrono::steady_clock, shared by every process
// of the machine). bench/worker_overhead puts it in front of fake_rcssserver to learn how long
// each game itself took, from server start to server exit.
//
// It stays in the game's process group, forwards the signals that end a game to PROGRAM, and
// exits as PROGRAM did, so the rcss runner sees the server it expects.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>

namespace {

volatile pid_t g_child = -1;

void Forward(int signal) {
  if (g_child > 0) {
    kill(g_child, signal);
  }
}

long long NowNs() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<long long>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: dca-bench-timed-exec FILE PROGRAM [ARGS...]\n");
    return 2;
  }
  std::string seed = "-";
  for (int i = 3; i < argc; ++i) {
    const char* prefix = "player::random_seed=";
    if (std::strncmp(argv[i], prefix, std::strlen(prefix)) == 0) {
      seed = argv[i] + std::strlen(prefix);
    }
  }
  for (int signal : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction action {};
    action.sa_handler = Forward;
    sigaction(signal, &action, nullptr);
  }
  const long long start = NowNs();
  const pid_t child = fork();
  if (child == 0) {
    execv(argv[2], argv + 2);
    _exit(127);
  }
  g_child = child;
  int status = 0;
  while (waitpid(child, &status, 0) < 0) {
  }
  const long long end = NowNs();
  const std::string line = seed + " " + std::to_string(start) + " " + std::to_string(end) + "\n";
  const int fd = open(argv[1], O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd >= 0) {
    (void)!write(fd, line.data(), line.size());
    close(fd);
  }
  if (WIFSIGNALED(status)) {
    signal(WTERMSIG(status), SIG_DFL);
    raise(WTERMSIG(status));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}
