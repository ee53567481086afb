#include "master/report/graphviz.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

extern char** environ;

namespace dca::report {

namespace {

// Output beyond this is a runaway program, not a graph of a few dozen nodes.
constexpr size_t kMaxOutput = size_t{64} << 20;

// Closes a file descriptor when it goes out of scope.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { Close(); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  void Reset(int fd) {
    Close();
    fd_ = fd;
  }
  void Close() {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }

 private:
  int fd_ = -1;
};

bool IsExecutableFile(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// A pipe-like pair for the child's input. A socket rather than a pipe: send() with
// MSG_NOSIGNAL reports a child that exited without reading as EPIPE, where writing to a pipe
// would raise SIGPIPE and kill the master.
bool MakeInputChannel(Fd& parent, Fd& child, std::string& error) {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0) {
    error = std::string("socketpair: ") + std::strerror(errno);
    return false;
  }
  parent.Reset(fds[0]);
  child.Reset(fds[1]);
  return true;
}

bool MakePipe(Fd& read_end, Fd& write_end, std::string& error) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    error = std::string("pipe: ") + std::strerror(errno);
    return false;
  }
  read_end.Reset(fds[0]);
  write_end.Reset(fds[1]);
  return true;
}

int ExitCodeOf(int status) {
  if (WIFEXITED(status)) {
    return WEXITSTATUS(status);
  }
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
}

}  // namespace

std::optional<std::filesystem::path> FindProgram(std::string_view program) {
  if (program.empty()) {
    return std::nullopt;
  }
  if (program.find('/') != std::string_view::npos) {
    const std::filesystem::path path(program);
    return IsExecutableFile(path) ? std::optional(path) : std::nullopt;
  }
  const char* path_env = std::getenv("PATH");
  const std::string_view dirs = path_env ? path_env : "";
  size_t begin = 0;
  while (begin <= dirs.size()) {
    size_t end = dirs.find(':', begin);
    if (end == std::string_view::npos) {
      end = dirs.size();
    }
    // An empty entry means the current directory, as for the shell.
    const std::string_view dir = dirs.substr(begin, end - begin);
    const std::filesystem::path candidate =
        std::filesystem::path(dir.empty() ? "." : std::string(dir)) / std::string(program);
    if (IsExecutableFile(candidate)) {
      return candidate;
    }
    begin = end + 1;
  }
  return std::nullopt;
}

FilterResult RunFilter(const std::filesystem::path& program, const std::vector<std::string>& args,
                       std::string_view input, std::chrono::milliseconds timeout) {
  FilterResult result;
  Fd in_parent, in_child, out_read, out_write, err_read, err_write;
  if (!MakeInputChannel(in_parent, in_child, result.error) ||
      !MakePipe(out_read, out_write, result.error) ||
      !MakePipe(err_read, err_write, result.error)) {
    return result;
  }

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, in_child.get(), STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, out_write.get(), STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_write.get(), STDERR_FILENO);
  std::vector<std::string> argv_storage = {program.string()};
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& arg : argv_storage) {
    argv.push_back(arg.data());
  }
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int spawned = ::posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    result.error = program.string() + ": " + std::strerror(spawned);
    return result;
  }
  result.started = true;
  // The child holds its own copies; ours must go so that its exit reads as end of file.
  in_child.Close();
  out_write.Close();
  err_write.Close();
  ::fcntl(in_parent.get(), F_SETFL, O_NONBLOCK);

  const auto deadline = std::chrono::steady_clock::now() + timeout;
  size_t written = 0;
  if (input.empty()) {
    in_parent.Close();
  }
  char buffer[65536];
  while (out_read.get() >= 0 || err_read.get() >= 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      result.timed_out = true;
      break;
    }
    pollfd fds[3];
    nfds_t count = 0;
    Fd* owners[3];
    for (Fd* fd : {&in_parent, &out_read, &err_read}) {
      if (fd->get() >= 0) {
        fds[count] = {fd->get(), static_cast<short>(fd == &in_parent ? POLLOUT : POLLIN), 0};
        owners[count++] = fd;
      }
    }
    const int ready = ::poll(fds, count, static_cast<int>(left.count()));
    if (ready < 0 && errno != EINTR) {
      result.error = std::string("poll: ") + std::strerror(errno);
      result.timed_out = true;  // not really, but the child must go all the same
      break;
    }
    for (nfds_t i = 0; i < count && ready > 0; ++i) {
      if (fds[i].revents == 0) {
        continue;
      }
      Fd& fd = *owners[i];
      if (&fd == &in_parent) {
        const ssize_t n =
            ::send(fd.get(), input.data() + written, input.size() - written, MSG_NOSIGNAL);
        if (n > 0) {
          written += static_cast<size_t>(n);
        }
        // Done, or the child stopped reading (EPIPE): either way there is no more to send.
        if (written == input.size() || (n < 0 && errno != EAGAIN && errno != EINTR)) {
          fd.Close();
        }
        continue;
      }
      const ssize_t n = ::read(fd.get(), buffer, sizeof buffer);
      if (n > 0) {
        std::string& sink = &fd == &out_read ? result.out : result.err;
        if (sink.size() < kMaxOutput) {
          sink.append(buffer, static_cast<size_t>(n));
        }
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        fd.Close();
      }
    }
  }
  in_parent.Close();

  // Closed output is not the end of a process: wait for it, still within the deadline.
  int status = 0;
  while (!result.timed_out) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid || (done < 0 && errno != EINTR)) {
      result.exit_code = ExitCodeOf(status);
      return result;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      result.timed_out = true;
      break;
    }
    ::usleep(5000);
  }
  ::kill(pid, SIGKILL);
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = ExitCodeOf(status);
  return result;
}

std::string StripXmlProlog(std::string_view svg) {
  // The root is the first "<svg" followed by white space or '>' that is not inside one of
  // the comments Graphviz writes before it ("Generated by graphviz ...", "Title: ...").
  size_t at = 0;
  while ((at = svg.find("<svg", at)) != std::string_view::npos) {
    const size_t next = at + 4;
    const bool element =
        next < svg.size() && svg[next] != '\0' && std::strchr(" \t\r\n>", svg[next]) != nullptr;
    const size_t comment = svg.rfind("<!--", at);
    const bool in_comment = comment != std::string_view::npos && svg.find("-->", comment) > at;
    if (element && !in_comment) {
      return std::string(svg.substr(at));
    }
    at = next;
  }
  return std::string(svg);
}

GraphvizSvg RenderDot(std::string_view dot, std::string_view dot_program,
                      const std::vector<std::string>& extra_args,
                      std::chrono::milliseconds timeout) {
  GraphvizSvg result;
  const std::optional<std::filesystem::path> program = FindProgram(dot_program);
  if (!program) {
    result.problem = "Graphviz (" + std::string(dot_program) +
                     ") was not found on PATH, so the graph is shown as DOT text; install "
                     "Graphviz (Debian package graphviz) to see it drawn.";
    return result;
  }
  std::vector<std::string> args = extra_args;
  args.push_back("-Tsvg");
  const FilterResult run = RunFilter(*program, args, dot, timeout);
  if (!run.started) {
    result.problem = "Graphviz could not be started (" + run.error + ").";
  } else if (run.timed_out) {
    result.problem = "Graphviz " + program->string() + " did not finish within " +
                     std::to_string(timeout.count()) + " ms and was stopped.";
  } else if (run.exit_code != 0 || run.out.find("<svg") == std::string::npos) {
    std::string err = run.err.substr(0, 500);
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) {
      err.pop_back();
    }
    result.problem = "Graphviz " + program->string() + " failed (exit code " +
                     std::to_string(run.exit_code) + (err.empty() ? "" : ": " + err) + ").";
  } else {
    result.svg = StripXmlProlog(run.out);
  }
  return result;
}

}  // namespace dca::report
