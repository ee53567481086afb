#include "common/process/game_program.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <set>
#include <sstream>
#include <thread>

#include "common/process/game_failure.h"

extern char** environ;

namespace dca {

namespace {

using Clock = std::chrono::steady_clock;

constexpr size_t kStderrLines = 20;        // kept for a failure's detail
constexpr size_t kStderrLineLength = 400;  // longer lines are cut
constexpr size_t kLongestAnswer = 1 << 20;
constexpr int kMostGoals = 1000000;

void CloseFd(int& fd) {
  if (fd >= 0) {
    close(fd);
    fd = -1;
  }
}

// This process's environment with `extra` in the place of any variable of the same name.
std::vector<std::string> Environment(const std::vector<std::string>& extra) {
  auto name_of = [](const std::string& entry) { return entry.substr(0, entry.find('=')); };
  std::set<std::string> replaced;
  for (const std::string& entry : extra) {
    replaced.insert(name_of(entry));
  }
  std::vector<std::string> env;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    if (!replaced.contains(name_of(*entry))) {
      env.emplace_back(*entry);
    }
  }
  env.insert(env.end(), extra.begin(), extra.end());
  return env;
}

// A goal count of the answer: a JSON integer in [0, kMostGoals].
int ReadGoals(const nlohmann::json& answer, const char* key, std::string* problem) {
  const auto it = answer.find(key);
  if (it == answer.end()) {
    *problem = std::string("no \"") + key + "\"";
    return 0;
  }
  if (!it->is_number_integer() || it->get<int64_t>() < 0 || it->get<int64_t>() > kMostGoals) {
    *problem = std::string("\"") + key + "\" must be an integer from 0 to " +
               std::to_string(kMostGoals) + ", got " + it->dump();
    return 0;
  }
  return static_cast<int>(it->get<int64_t>());
}

std::string Quoted(const std::string& line) {
  constexpr size_t kShown = 200;
  return nlohmann::json(line.size() > kShown ? line.substr(0, kShown) + "..." : line)
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

GameProgram::GameProgram(Options options) : options_(std::move(options)) {
  wake_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_ < 0) {
    throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
  }
}

GameProgram::~GameProgram() {
  End();
  CloseFd(stderr_);
  CloseFd(wake_);
}

void GameProgram::Cancel() {
  cancelled_.store(true);
  const uint64_t one = 1;
  (void)!write(wake_, &one, sizeof(one));
}

void GameProgram::Start() {
  // A new program: nothing of the last one's output may be taken for its own.
  CloseFd(stderr_);
  pending_.clear();
  stderr_partial_.clear();
  stderr_lines_.clear();
  int pair[2];
  int err[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, pair) != 0) {
    Fail(failure::kProgramFailedToStart, std::string("socketpair: ") + std::strerror(errno));
  }
  if (pipe2(err, O_CLOEXEC) != 0) {
    const int error = errno;
    close(pair[0]);
    close(pair[1]);
    Fail(failure::kProgramFailedToStart, std::string("pipe: ") + std::strerror(error));
  }
  // Unique among the programs alive on this machine: this process's pid and this object.
  marker_ = GameMarker("program-" + std::to_string(getpid()) + "-" +
                       std::to_string(reinterpret_cast<uintptr_t>(this)));
  std::vector<std::string> extra = options_.env;
  extra.push_back(marker_);
  SpawnOptions spawn;
  spawn.argv = options_.argv;
  spawn.env = Environment(extra);
  spawn.stdin_fd = pair[1];
  spawn.stdout_fd = pair[1];
  spawn.stderr_fd = err[1];
  spawn.die_with_parent = true;
  spawn.registry = options_.registry;
  try {
    pid_ = Spawn(spawn);
  } catch (const SpawnError& e) {
    close(pair[0]);
    close(pair[1]);
    close(err[0]);
    close(err[1]);
    Fail(failure::kProgramFailedToStart, e.what());
  }
  close(pair[1]);
  close(err[1]);
  socket_ = pair[0];
  stderr_ = err[0];
}

void GameProgram::End() {
  CloseFd(socket_);  // its stdin ends: a program that reads to the end exits by itself
  if (pid_ > 0) {
    EndGameProcesses({pid_}, {pid_}, {}, marker_, options_.kill_grace, options_.registry);
    pid_ = 0;
  }
}

bool GameProgram::ReadStderr() {
  if (stderr_ < 0) {
    return true;
  }
  char buffer[4096];
  const ssize_t got = read(stderr_, buffer, sizeof(buffer));
  if (got < 0 && (errno == EINTR || errno == EAGAIN)) {
    return false;
  }
  if (got <= 0) {
    CloseFd(stderr_);
    return true;
  }
  stderr_partial_.append(buffer, static_cast<size_t>(got));
  size_t start = 0;
  for (size_t end; (end = stderr_partial_.find('\n', start)) != std::string::npos;
       start = end + 1) {
    stderr_lines_.push_back(
        stderr_partial_.substr(start, std::min(end - start, kStderrLineLength)));
    if (stderr_lines_.size() > kStderrLines) {
      stderr_lines_.pop_front();
    }
  }
  stderr_partial_.erase(0, start);
  if (stderr_partial_.size() > kStderrLineLength) {
    stderr_partial_.resize(kStderrLineLength);  // a line without end: its start is enough
  }
  return false;
}

std::string GameProgram::StderrTail() const {
  std::string tail;
  for (const std::string& line : stderr_lines_) {
    tail += "\n  " + line;
  }
  if (!stderr_partial_.empty()) {
    tail += "\n  " + stderr_partial_;
  }
  return tail.empty() ? "; its stderr is empty" : "; its last stderr lines:" + tail;
}

std::string GameProgram::DescribeEnd() {
  // Its stdout ended: usually because it exited, which may take a moment to be seen.
  const Clock::time_point until = Clock::now() + std::chrono::milliseconds(500);
  while (pid_ > 0) {
    if (const std::optional<int> status = PeekExit(pid_)) {
      return "the program " + DescribeStatus(*status);
    }
    if (Clock::now() >= until) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return "the program closed its stdout";
}

void GameProgram::Fail(const char* kind, const std::string& detail) {
  End();
  // Whatever it wrote to stderr before it ended, up to the end of its stderr (the pipe may
  // stay open in a process of its that escaped: then what came within a moment).
  const Clock::time_point until = Clock::now() + std::chrono::milliseconds(200);
  while (stderr_ >= 0 && Clock::now() < until) {
    pollfd p{stderr_, POLLIN, 0};
    if (poll(&p, 1, 20) > 0 && ReadStderr()) {
      break;
    }
  }
  CloseFd(stderr_);
  throw GameFailure(kind, detail + StderrTail());
}

std::string GameProgram::ReadLine(Clock::time_point deadline) {
  while (true) {
    const size_t end = pending_.find('\n');
    if (end != std::string::npos) {
      std::string line = pending_.substr(0, end);
      pending_.erase(0, end + 1);
      if (!line.empty() && line.back() == '\r') {
        line.pop_back();
      }
      return line;
    }
    if (pending_.size() > kLongestAnswer) {
      Fail(failure::kProgramNotJson,
           "the program wrote a line of more than " + std::to_string(kLongestAnswer) + " bytes");
    }
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      std::ostringstream limit;
      limit << static_cast<double>(options_.timeout.count()) / 1000.0;
      Fail(failure::kProgramTimeout, "no answer within " + limit.str() + " s (process.timeout_s)");
    }
    pollfd fds[3] = {{socket_, POLLIN, 0}, {wake_, POLLIN, 0}, {stderr_, POLLIN, 0}};
    const int ready = poll(fds, stderr_ >= 0 ? 3 : 2, static_cast<int>(left.count()) + 1);
    if (ready < 0 && errno != EINTR) {
      Fail(failure::kProgramExited, std::string("poll: ") + std::strerror(errno));
    }
    if (cancelled_.load()) {
      End();
      CloseFd(stderr_);
      throw Cancelled();
    }
    if (stderr_ >= 0 && fds[2].revents != 0) {
      ReadStderr();
    }
    if (fds[0].revents != 0) {
      char buffer[4096];
      const ssize_t got = recv(socket_, buffer, sizeof(buffer), MSG_DONTWAIT);
      if (got > 0) {
        pending_.append(buffer, static_cast<size_t>(got));
      } else if (got == 0 || (errno != EINTR && errno != EAGAIN)) {
        Fail(failure::kProgramExited, DescribeEnd() + " before answering");
      }
    }
  }
}

GameOutcome GameProgram::Play(const nlohmann::json& request) {
  const Clock::time_point start = Clock::now();
  const nlohmann::json answer = Ask(request);
  std::string problem;
  GameOutcome outcome;
  outcome.goals_for = ReadGoals(answer, "goals_for", &problem);
  if (problem.empty()) {
    outcome.goals_against = ReadGoals(answer, "goals_against", &problem);
  }
  if (!problem.empty()) {
    Fail(failure::kProgramBadGoals,
         "the program answered " + Quoted(answer.dump()) + ": " + problem);
  }
  outcome.duration_s = std::chrono::duration<double>(Clock::now() - start).count();
  return outcome;
}

nlohmann::json GameProgram::Ask(const nlohmann::json& request) {
  if (cancelled_.load()) {
    throw Cancelled();
  }
  const Clock::time_point deadline = Clock::now() + options_.timeout;
  if (pid_ == 0) {
    Start();
  }
  const std::string& id = request.at("id").get_ref<const std::string&>();
  const std::string line = request.dump() + "\n";
  for (size_t sent = 0; sent < line.size();) {
    const ssize_t n = send(socket_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n < 0) {
      Fail(failure::kProgramExited, DescribeEnd() + " before reading its request");
    }
    sent += static_cast<size_t>(n);
  }

  const std::string text = ReadLine(deadline);
  nlohmann::json answer;
  try {
    answer = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error&) {
    Fail(failure::kProgramNotJson, "the program answered a line that is not JSON: " + Quoted(text));
  }
  if (!answer.is_object()) {
    Fail(failure::kProgramNotJson,
         "the program answered " + Quoted(text) + ", not a JSON object {\"id\", ...}");
  }
  const auto answered = answer.find("id");
  if (answered == answer.end() || !answered->is_string() || *answered != id) {
    Fail(failure::kProgramWrongId,
         "the program answered " + Quoted(text) + " to the request of id \"" + id + "\"");
  }
  if (const auto error = answer.find("error"); error != answer.end()) {
    Fail(failure::kProgramError,
         "the program could not play the game: " +
             (error->is_string() ? error->get<std::string>() : error->dump()));
  }
  return answer;
}

}  // namespace dca
