#include "worker/runners/rcss_runner.h"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <functional>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "common/process/child_processes.h"
#include "common/process/game_failure.h"
#include "worker/runners/game_dir.h"
#include "worker/runners/game_logs.h"
#include "worker/runners/game_namespace.h"
#include "worker/runners/log_name.h"
#include "worker/runners/ports.h"
#include "worker/runners/server_output.h"

namespace dca::worker {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

constexpr int kPlayersPerTeam = 11;
constexpr int kPortAttempts = 5;  // port blocks tried when another program takes a port
constexpr std::chrono::milliseconds kTick{20};
constexpr std::chrono::seconds kDrainTime{2};  // for the output of a server that exited
constexpr int kNamespacePort = 6000;           // inside a namespace no other game can be met
// How often a game looks for its processes in /proc, to find any that leave their process
// group (setsid) while they are alive.
constexpr std::chrono::milliseconds kScanEvery{500};

// A program outside dca took one of the game's ports before rcssserver bound it.
class PortsTaken : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

[[noreturn]] void Fail(const char* kind, const std::string& detail) {
  throw GameFailure(kind, detail);
}

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0));
}

std::string SideName(Side side) {
  return side == Side::kLeft ? "left" : "right";
}

// Unique across the slots and workers of a machine: the pid and 64 random bits.
std::string NewToken() {
  std::random_device entropy;
  const uint64_t bits = (static_cast<uint64_t>(entropy()) << 32) | entropy();
  std::ostringstream out;
  out << getpid() << "-" << std::hex << bits;
  return out.str();
}

fs::path WorkDirectory(const RcssConfig& rcss) {
  return rcss.work_dir.empty() ? fs::temp_directory_path() : fs::path(rcss.work_dir);
}

std::string ParameterValue(const json& value) {
  if (value.is_boolean()) {
    return value.get<bool>() ? "true" : "false";
  }
  if (value.is_string()) {
    return value.get<std::string>();
  }
  return value.dump();
}

// The worker's environment without what the runner sets itself.
std::vector<std::string> BaseEnvironment() {
  std::vector<std::string> env;
  for (char** entry = environ; entry != nullptr && *entry != nullptr; ++entry) {
    const std::string text = *entry;
    if (!text.starts_with("DCA_") && !text.starts_with("RCSS_CONF_DIR=")) {
      env.push_back(text);
    }
  }
  return env;
}

// Lines from a pipe that never blocks the game loop; every byte is also copied to a file.
class LineReader {
 public:
  LineReader(int fd, const fs::path& copy) : fd_(fd), copy_(copy, std::ios::binary) {
    fcntl(fd_, F_SETFL, fcntl(fd_, F_GETFL) | O_NONBLOCK);
  }
  ~LineReader() { Close(); }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  int fd() const { return fd_; }

  // Reads what is there and hands over each complete line; at end of file also the last,
  // unterminated one. Returns false once the pipe is closed.
  bool Pump(const std::function<void(std::string_view)>& on_line) {
    char buffer[4096];
    while (fd_ >= 0) {
      const ssize_t got = read(fd_, buffer, sizeof(buffer));
      if (got > 0) {
        copy_.write(buffer, got);
        pending_.append(buffer, static_cast<size_t>(got));
        for (size_t end = pending_.find('\n'); end != std::string::npos;
             end = pending_.find('\n')) {
          on_line(std::string_view(pending_).substr(0, end));
          pending_.erase(0, end + 1);
        }
      } else if (got == 0) {
        if (!pending_.empty()) {
          on_line(pending_);
          pending_.clear();
        }
        Close();
      } else if (errno != EINTR) {
        break;  // EAGAIN: nothing more for now
      }
    }
    copy_.flush();
    return fd_ >= 0;
  }

  void Close() {
    if (fd_ >= 0) {
      close(fd_);
      fd_ = -1;
    }
  }

 private:
  int fd_;
  std::ofstream copy_;
  std::string pending_;
};

// One attempt at one game, on one block of ports. The destructor ends every process and
// removes the game's directory; Play's caller ends it earlier (End) to keep the logs first.
class Game {
 public:
  Game(const RcssGames& games, const MatchJob& job, const std::atomic<bool>& cancelled)
      : games_(games),
        cancelled_(cancelled),
        rcss_(games.rcss),
        job_(job),
        token_(NewToken()),
        opponent_(rcss_.opponents.at(games.opponents.at(static_cast<size_t>(job.opponent)))),
        optimised_left_(job.side == Side::kLeft),
        directory_(WorkDirectory(rcss_), token_),
        dir_(directory_.path()) {}

  ~Game() { End(); }  // then directory_ goes

  Game(const Game&) = delete;
  Game& operator=(const Game&) = delete;

  GameOutcome Play();
  void End();
  void KeepLogs(const GameOutcome* outcome, const GameFailure* failure);

 private:
  enum class Phase { kStarting, kLeftConnecting, kRightConnecting, kPlaying };

  const std::string& TeamName(Side side) const {
    return (side == Side::kLeft) == optimised_left_ ? rcss_.team.name : opponent_.name;
  }
  std::string Describe(Side side) const {
    return SideName(side) + " team '" + TeamName(side) + "' (" +
           ((side == Side::kLeft) == optimised_left_ ? "the optimised team" : "the opponent") + ")";
  }

  void ReservePorts();
  void WriteDesignFile();
  std::map<std::string, std::string, std::less<>> Placeholders(Side side) const;
  void StartServer();
  void StartTeam(Side side);
  void Pump();
  void CheckConnections(Phase phase);
  std::string ConnectionReport() const;
  GameOutcome Finish(int status, Phase phase);

  const RcssGames& games_;
  const std::atomic<bool>& cancelled_;
  const RcssConfig& rcss_;
  const MatchJob& job_;
  const std::string token_;
  const RcssTeam& opponent_;
  const bool optimised_left_;
  GameDirectory directory_;
  const fs::path dir_;  // directory_'s

  std::unique_ptr<GameNamespace> namespace_;
  std::optional<PortBlock> ports_;
  int port_ = 0;
  pid_t server_ = -1;
  std::vector<pid_t> teams_;
  std::unique_ptr<LineReader> out_;
  std::unique_ptr<LineReader> err_;
  ServerOutput output_;
  std::set<pid_t> seen_;  // processes of the game found so far, for EndGameProcesses
  Clock::time_point last_scan_;
  Clock::time_point start_;
  bool ended_ = false;
};

void Game::ReservePorts() {
  if (games_.isolate) {
    namespace_ = GameNamespace::Create(games_.children.get());
    port_ = kNamespacePort;
    return;
  }
  ports_ = PortBlock::Acquire(rcss_.first_port, rcss_.last_port, rcss_.lock_dir,
                              Millis(rcss_.start_timeout_s));
  if (!ports_) {
    Fail(failure::kServerFailedToStart,
         "no free block of 3 UDP ports in " + std::to_string(rcss_.first_port) + ".." +
             std::to_string(rcss_.last_port) + " for " + std::to_string(rcss_.start_timeout_s) +
             " s (all locked by other games or in use); widen rcss.ports or run fewer slots");
  }
  port_ = ports_->port();
}

void Game::WriteDesignFile() {
  const json design = {{"design", job_.design.order()},
                       {"seed", job_.seed},
                       {"side", SideName(job_.side)},
                       {"team", rcss_.team.name},
                       {"opponent", opponent_.name}};
  std::ofstream(dir_ / "design.json") << design.dump() << "\n";
}

std::map<std::string, std::string, std::less<>> Game::Placeholders(Side side) const {
  std::map<std::string, std::string, std::less<>> values = {
      {"host", rcss_.host},
      {"port", std::to_string(port_)},
      {"coach_port", std::to_string(port_ + 1)},
      {"olcoach_port", std::to_string(port_ + 2)},
      {"seed", std::to_string(job_.seed)},
      {"match_dir", dir_.string()},
      {"team", TeamName(side)},
      {"side", SideName(side)},
      {"design", job_.design.ToString()},
      {"design_file", (dir_ / "design.json").string()}};
  return values;
}

void Game::StartServer() {
  const auto values = Placeholders(Side::kLeft);
  SpawnOptions options;
  for (const std::string& arg : rcss_.server.argv) {
    options.argv.push_back(ExpandPlaceholders(arg, values));
  }
  for (const auto& [name, value] : rcss_.parameters) {
    options.argv.push_back(name + "=" + ParameterValue(value));
  }
  // The runner's own: its ports, synchronous play started and ended by the server itself, the
  // logs where the runner finds them (renamed at the end, uncompressed: the name carries the
  // score), and the heterogeneous player types from the job's seed. connect_wait (cycles of
  // 100 ms before kick-off) outlasts the runner's own wait for the players, so the server
  // never kicks off with a team short of players: such a game fails team_not_connected.
  const std::string logs = (dir_ / "logs").string();
  const int connect_wait =
      static_cast<int>((rcss_.start_timeout_s + rcss_.connect_timeout_s) * 10.0) + 50;
  for (const std::string& forced :
       {"server::connect_wait=" + std::to_string(connect_wait),
        "server::port=" + std::to_string(port_), "server::coach_port=" + std::to_string(port_ + 1),
        "server::olcoach_port=" + std::to_string(port_ + 2), std::string("server::synch_mode=true"),
        std::string("server::auto_mode=true"), std::string("server::game_logging=true"),
        std::string("server::game_log_fixed=false"), std::string("server::game_log_compression=0"),
        "server::game_log_dir=" + logs, "server::text_log_dir=" + logs,
        "player::random_seed=" + std::to_string(job_.seed)}) {
    options.argv.push_back(forced);
  }
  options.env = BaseEnvironment();
  options.env.push_back("RCSS_CONF_DIR=" + (dir_ / "conf").string());
  options.env.push_back(GameMarker(token_));
  for (const auto& [name, value] : rcss_.server.env) {
    options.env.push_back(name + "=" + ExpandPlaceholders(value, values));
  }
  options.cwd = ExpandPlaceholders(rcss_.server.cwd, values);
  options.namespace_holder = namespace_ ? namespace_->holder() : -1;
  options.registry = games_.children.get();

  int out[2];
  int err[2];
  if (pipe2(out, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  if (pipe2(err, O_CLOEXEC) != 0) {
    close(out[0]);
    close(out[1]);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  out_ = std::make_unique<LineReader>(out[0], dir_ / "server.out");
  err_ = std::make_unique<LineReader>(err[0], dir_ / "server.err");
  options.stdout_fd = out[1];
  options.stderr_fd = err[1];
  std::ofstream(dir_ / "server.command") << json(options.argv).dump() << "\n";
  start_ = Clock::now();
  try {
    server_ = Spawn(options);
  } catch (const SpawnError& e) {
    close(out[1]);
    close(err[1]);
    Fail(failure::kServerFailedToStart, e.what());
  }
  close(out[1]);
  close(err[1]);
}

void Game::StartTeam(Side side) {
  const bool optimised = (side == Side::kLeft) == optimised_left_;
  const RcssTeam& team = optimised ? rcss_.team : opponent_;
  const auto values = Placeholders(side);
  SpawnOptions options;
  for (const std::string& arg : team.command.argv) {
    options.argv.push_back(ExpandPlaceholders(arg, values));
  }
  options.env = BaseEnvironment();
  options.env.push_back(GameMarker(token_));
  options.env.push_back("DCA_SEED=" + std::to_string(job_.seed));
  options.env.push_back("DCA_SIDE=" + SideName(side));
  if (optimised && rcss_.design_delivery != "file") {
    options.env.push_back("DCA_DESIGN=" + job_.design.ToString());
  }
  if (optimised && rcss_.design_delivery != "list") {
    options.env.push_back("DCA_DESIGN_FILE=" + (dir_ / "design.json").string());
  }
  for (const auto& [name, value] : team.command.env) {
    options.env.push_back(name + "=" + ExpandPlaceholders(value, values));
  }
  options.cwd = ExpandPlaceholders(team.command.cwd, values);
  if (options.cwd.starts_with(dir_.string())) {  // a folder of the game's own, e.g. per team
    std::error_code error;
    fs::create_directories(options.cwd, error);
  }
  options.namespace_holder = namespace_ ? namespace_->holder() : -1;
  options.registry = games_.children.get();
  const fs::path log = dir_ / (optimised ? "team.log" : "opponent.log");
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
  options.stdout_fd = fd;
  options.stderr_fd = fd;
  try {
    teams_.push_back(Spawn(options));
  } catch (const SpawnError& e) {
    if (fd >= 0) {
      close(fd);
    }
    Fail(failure::kTeamNotConnected, "cannot start the " + Describe(side) + ": " + e.what());
  }
  if (fd >= 0) {
    close(fd);
  }
}

void Game::Pump() {
  pollfd fds[2] = {{out_->fd(), POLLIN, 0}, {err_->fd(), POLLIN, 0}};
  poll(fds, 2, static_cast<int>(kTick.count()));
  const auto feed = [this](std::string_view line) { output_.Feed(line); };
  out_->Pump(feed);
  err_->Pump(feed);
}

std::string Game::ConnectionReport() const {
  std::string report;
  for (Side side : {Side::kLeft, Side::kRight}) {
    const int players = output_.players(TeamName(side));
    if (players < kPlayersPerTeam) {
      report += (report.empty() ? "" : "; ") + Describe(side) + " connected " +
                std::to_string(players) + " of " + std::to_string(kPlayersPerTeam) + " players";
    }
  }
  return report;
}

// rcssserver gives the left side to the first team that connects, and takes any name.
void Game::CheckConnections(Phase phase) {
  const std::vector<std::string>& teams = output_.teams();
  for (const std::string& team : teams) {
    if (team != rcss_.team.name && team != opponent_.name) {
      Fail(failure::kTeamNotConnected,
           "players of a team named '" + team + "' connected; expected the left team '" +
               TeamName(Side::kLeft) + "' and the right team '" + TeamName(Side::kRight) +
               "' (is a team's name in the config the one it sends?)");
    }
  }
  if (!teams.empty() && teams[0] != TeamName(Side::kLeft)) {
    Fail(failure::kTeamNotConnected,
         "the " + Describe(Side::kRight) + " connected before the left team");
  }
  if (const auto& lost = output_.lost_player()) {
    Fail(failure::kPlayerDisconnected,
         "player " + *lost + " disconnected before the end of the match" +
             (phase == Phase::kPlaying ? "" : " (while the teams were connecting)"));
  }
}

GameOutcome Game::Play() {
  ReservePorts();
  if (rcss_.design_delivery != "list") {
    WriteDesignFile();
  }
  StartServer();
  const std::vector<int> ports = {port_, port_ + 1, port_ + 2};
  Phase phase = Phase::kStarting;
  Clock::time_point connect_deadline = Clock::time_point::max();
  while (true) {
    Pump();
    if (cancelled_.load()) {
      throw Cancelled();
    }
    if (const std::optional<int> status = PeekExit(server_)) {
      const Clock::time_point drain_until = Clock::now() + kDrainTime;
      while ((out_->fd() >= 0 || err_->fd() >= 0) && Clock::now() < drain_until) {
        Pump();
      }
      return Finish(*status, phase);
    }
    CheckConnections(phase);
    const Clock::time_point now = Clock::now();
    switch (phase) {
      case Phase::kStarting:
        if (GroupHoldsUdpPorts(server_, ports)) {
          StartTeam(Side::kLeft);
          phase = Phase::kLeftConnecting;
          connect_deadline = now + Millis(rcss_.connect_timeout_s);
        } else if (now - start_ > Millis(rcss_.start_timeout_s)) {
          Fail(failure::kServerFailedToStart,
               "rcssserver did not bind its UDP ports " + std::to_string(port_) + ".." +
                   std::to_string(port_ + 2) + " within " + std::to_string(rcss_.start_timeout_s) +
                   " s: " + output_.Tail());
        }
        break;
      case Phase::kLeftConnecting:
        // The right team starts only once the left one holds the left side.
        if (output_.players(TeamName(Side::kLeft)) > 0) {
          StartTeam(Side::kRight);
          phase = Phase::kRightConnecting;
        }
        break;
      case Phase::kRightConnecting:
        if (ConnectionReport().empty()) {
          phase = Phase::kPlaying;
          last_scan_ = Clock::time_point();  // every player is up: look now
        }
        break;
      case Phase::kPlaying:
        break;
    }
    if (phase == Phase::kPlaying && now - last_scan_ > kScanEvery) {
      const std::vector<pid_t> found = FindGameProcesses({}, GameMarker(token_));
      seen_.insert(found.begin(), found.end());
      last_scan_ = now;
    }
    if (phase != Phase::kPlaying && phase != Phase::kStarting && now > connect_deadline) {
      Fail(failure::kTeamNotConnected,
           ConnectionReport() + " within " + std::to_string(rcss_.connect_timeout_s) + " s");
    }
    if (now - start_ > Millis(rcss_.game_timeout_s)) {
      Fail(failure::kTimeout, "the game did not end within " +
                                  std::to_string(rcss_.game_timeout_s) +
                                  " s (rcss.timeouts.game_s): " + output_.Tail(3));
    }
  }
}

GameOutcome Game::Finish(int status, Phase phase) {
  const double duration = std::chrono::duration<double>(Clock::now() - start_).count();
  const std::string how = "rcssserver " + DescribeStatus(status);
  if (phase == Phase::kStarting) {
    if (!output_.parameter_errors().empty()) {
      std::string errors;
      for (const std::string& line : output_.parameter_errors()) {
        errors += (errors.empty() ? "" : " ") + line;
      }
      Fail(failure::kBadServerParameter, "rcssserver rejected its parameters: " + errors);
    }
    if (output_.ports_in_use()) {
      throw PortsTaken("port block " + std::to_string(port_) +
                       " was taken before rcssserver "
                       "bound it: " +
                       output_.Tail(2));
    }
    Fail(failure::kServerFailedToStart, how + " before binding its ports: " + output_.Tail());
  }
  CheckConnections(phase);
  if (output_.gave_up_on_clients()) {
    Fail(failure::kTimeout,
         "a client stopped answering in synch mode and rcssserver gave up waiting: " +
             output_.Tail(3));
  }
  if (!output_.ended()) {
    Fail(failure::kServerCrashed, how + " before the end of the match: " + output_.Tail());
  }
  // The phase may lag: the last connections and the end can come in one read.
  if (const std::string missing = ConnectionReport(); !missing.empty()) {
    Fail(failure::kTeamNotConnected, missing + " before the match ended");
  }
  const std::optional<ServerResult>& result = output_.result();
  if (!result) {
    Fail(failure::kUnparseable, how + " after the match without a score line: " + output_.Tail());
  }
  const std::string left = TeamName(Side::kLeft);
  const std::string right = TeamName(Side::kRight);
  if (result->left != left || result->right != right) {
    Fail(failure::kUnparseable, "the result names the teams '" + result->left.value_or("null") +
                                    "' vs '" + result->right.value_or("null") + "', expected '" +
                                    left + "' vs '" + right + "'");
  }
  const std::string score =
      std::to_string(result->left_score) + " - " + std::to_string(result->right_score);
  std::vector<std::string> logs;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir_ / "logs", error)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".rcg") != std::string::npos && !name.starts_with("incomplete")) {
      logs.push_back(name);
    }
  }
  if (logs.size() != 1) {
    Fail(failure::kUnparseable, "expected one renamed game log (.rcg) after the match, found " +
                                    std::to_string(logs.size()) + " (score " + score + ")");
  }
  const std::optional<GameLogName> named = ParseGameLogName(logs[0], left, right);
  if (!named || named->left_score != result->left_score ||
      named->right_score != result->right_score ||
      (result->penalties && named->penalties && named->penalties != result->penalties)) {
    Fail(failure::kUnparseable,
         "the game log " + logs[0] + " disagrees with the printed score " + score);
  }
  GameOutcome outcome;
  outcome.goals_for = optimised_left_ ? result->left_score : result->right_score;
  outcome.goals_against = optimised_left_ ? result->right_score : result->left_score;
  outcome.duration_s = duration;
  return outcome;
}

void Game::End() {
  if (ended_) {
    return;
  }
  ended_ = true;
  std::set<pid_t> groups(teams_.begin(), teams_.end());
  if (server_ > 0) {
    groups.insert(server_);
  }
  const int killed = EndGameProcesses(groups, groups, seen_, GameMarker(token_),
                                      Millis(rcss_.kill_grace_s), games_.children.get());
  if (killed > 0) {
    spdlog::debug("game {}: {} processes needed SIGKILL", token_, killed);
  }
  namespace_.reset();
  out_.reset();
  err_.reset();
  ports_.reset();  // only now: nothing of the game holds the ports any more
}

void Game::KeepLogs(const GameOutcome* outcome, const GameFailure* failure) {
  const bool keep = rcss_.keep_logs == "all" || (rcss_.keep_logs == "failed" && failure);
  if (!keep) {
    return;
  }
  json summary = {{"run", games_.run},
                  {"test", job_.test},
                  {"opponent", games_.opponents.at(static_cast<size_t>(job_.opponent))},
                  {"game_index", job_.game_index},
                  {"seed", job_.seed},
                  {"side", SideName(job_.side)},
                  {"design", job_.design.order()},
                  {"port", port_}};
  if (outcome) {
    summary["outcome"] = {{"goals_for", outcome->goals_for},
                          {"goals_against", outcome->goals_against},
                          {"duration_s", outcome->duration_s}};
  }
  if (failure) {
    summary["failure"] = {{"kind", failure->kind()}, {"detail", failure->what()}};
  }
  try {
    std::ofstream(dir_ / "result.json") << summary.dump(2) << "\n";
    const fs::path parent =
        fs::path(rcss_.log_dir) / games_.run / ("test-" + std::to_string(job_.test));
    const std::string name = games_.opponents.at(static_cast<size_t>(job_.opponent)) + "-game-" +
                             std::to_string(job_.game_index);
    const fs::path kept = KeepGameFiles(dir_, parent, name, rcss_.compress_logs, {"conf", ".lock"});
    spdlog::debug("game {}: logs kept in {}", token_, kept.string());
  } catch (const std::exception& e) {
    spdlog::warn("could not keep the logs of test {} game {} against {}: {}", job_.test,
                 job_.game_index, games_.opponents.at(static_cast<size_t>(job_.opponent)),
                 e.what());
  }
}

}  // namespace

std::shared_ptr<const RcssGames> MakeRcssGames(const Config& config) {
  auto games = std::make_shared<RcssGames>();
  games->run = config.name;
  games->elements = config.elements;
  for (const OpponentConfig& o : config.opponents) {
    games->opponents.push_back(o.name);
  }
  games->rcss = config.rcss;
  if (config.rcss.isolation != "none") {
    try {
      GameNamespace::Create(games->children.get());  // a probe: made and dropped at once
      games->isolate = true;
    } catch (const std::exception& e) {
      if (config.rcss.isolation == "namespaces") {
        throw std::runtime_error(std::string("rcss.isolation \"namespaces\": ") + e.what());
      }
      spdlog::warn("rcss.isolation \"auto\": games run without namespaces ({})", e.what());
    }
  }
  BecomeSubreaper();
  // Games of a worker killed on this machine left their directories; their locks went with it.
  SweepAbandonedGameDirectories(WorkDirectory(games->rcss));
  return games;
}

GameOutcome RcssRunner::Play(const MatchJob& job) {
  job.design.Validate(games_->elements);
  if (job.opponent < 0 || job.opponent >= static_cast<int>(games_->opponents.size())) {
    throw std::invalid_argument("opponent " + std::to_string(job.opponent) +
                                " does not exist; the run has " +
                                std::to_string(games_->opponents.size()) + " opponents");
  }
  for (int attempt = 1;; ++attempt) {
    if (cancelled_.load()) {
      throw Cancelled();
    }
    Game game(*games_, job, cancelled_);
    try {
      const GameOutcome outcome = game.Play();
      game.End();
      game.KeepLogs(&outcome, nullptr);
      return outcome;
    } catch (const GameFailure& failed) {
      game.End();
      if (failed.kind() != failure::kAbandoned) {  // not the game's fault: nothing to look at
        game.KeepLogs(nullptr, &failed);
      }
      throw;
    } catch (const PortsTaken& e) {
      if (attempt == kPortAttempts) {
        Fail(failure::kServerFailedToStart, std::string(e.what()) + "; gave up after " +
                                                std::to_string(kPortAttempts) + " blocks of ports");
      }
      spdlog::info("{}; trying other ports", e.what());
    }
  }
}

}  // namespace dca::worker
