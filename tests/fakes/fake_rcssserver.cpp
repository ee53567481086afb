// fake_rcssserver: rcssserver 19 as the rcss runner sees it, for tests: its arguments
// (server::name=value, player::name=value; an unknown one prints the help and exits 1), its
// configuration directory (RCSS_CONF_DIR, else ~/.rcssserver), its three UDP ports,
// "(init TEAM (version V))" from players answered from a socket per player, synch mode
// ("(think)" to every player, then wait for each one's "(done)"), its output lines, and its
// game log: incomplete.rcg while it runs, renamed as the real one names it when it closes.
// SIGINT, SIGTERM and SIGHUP end the game as they end the real one.
//
// Faster than the real server: a cycle lasts only as long as the players take to answer, and
// kick_off_wait and game_over_wait count 1 ms steps, not 100 ms. connect_wait counts 100 ms
// as in rcssserver, where it runs in real time.
//
// Test hooks, from the environment:
//   FAKE_RCSS_SCORE=L-R        the score (default: from player::random_seed)
//   FAKE_RCSS_MAX_WAIT_MS=N    how long a cycle waits for "(done)" (default 1250, as real)
//   FAKE_RCSS_FAULT=exit_early | no_bind | ports_in_use | crash | hang | no_score | bad_score
//   FAKE_RCSS_MARKER=<file>    the fault happens once: only while the file does not exist,
//                              which the faulty run creates
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

volatile sig_atomic_t g_stop = 0;  // set by the signal handler; the only way out of a wait

void OnSignal(int) {
  g_stop = 1;
}

std::string Env(const char* name, const std::string& fallback = "") {
  const char* value = std::getenv(name);
  return value ? value : fallback;
}

// The parameters this fake knows, with rcssserver's defaults.
std::map<std::string, std::string> DefaultParameters() {
  return {{"server::port", "6000"},
          {"server::coach_port", "6001"},
          {"server::olcoach_port", "6002"},
          {"server::synch_mode", "false"},
          {"server::auto_mode", "false"},
          {"server::game_log_dir", "./"},
          {"server::text_log_dir", "./"},
          {"server::game_logging", "true"},
          {"server::text_logging", "true"},
          {"server::game_log_compression", "0"},
          {"server::text_log_compression", "0"},
          {"server::game_log_dated", "true"},
          {"server::text_log_dated", "true"},
          {"server::game_log_fixed", "false"},
          {"server::text_log_fixed", "false"},
          {"server::log_date_format", "%Y%m%d%H%M%S-"},
          {"server::nr_normal_halfs", "2"},
          {"server::nr_extra_halfs", "2"},
          {"server::penalty_shoot_outs", "true"},
          {"server::connect_wait", "300"},
          {"server::kick_off_wait", "100"},
          {"server::game_over_wait", "100"},
          {"server::half_time", "300"},
          {"server::extra_half_time", "100"},
          {"server::sim_step", "100"},
          {"server::synch_micro_sleep", "1"},
          {"server::drop_ball_time", "100"},
          {"player::random_seed", "-1"},
          {"player::player_types", "18"},
          {"player::pt_max", "1"},
          {"player::subs_max", "3"},
          {"CSVSaver::save", "false"}};
}

bool IsTrue(const std::string& value) {
  return value == "true" || value == "on" || value == "1" || value == "yes";
}

void PrintHelp() {
  std::cout << "\nUsage: rcssserver [[-[-]]namespace::option=VALUE]\n"
               "                  [[-[-]]namespace::option VALUE]...\n"
               "  (this is fake_rcssserver; it knows only a few of rcssserver's options)\n";
  for (const auto& [name, value] : DefaultParameters()) {
    std::cout << "  " << name << "=<" << value << ">\n";
  }
  std::cout << std::flush;
}

int BindUdp(int port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  address.sin_port = htons(static_cast<uint16_t>(port));
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    std::cerr << "Error initializing sockets: port=" << port << ". " << std::strerror(errno)
              << std::endl;
    std::exit(1);
  }
  return fd;
}

struct Player {
  std::string team;
  int unum = 0;
  int socket = -1;  // connected to the player's address, as rcssserver's per-client sockets
  bool enabled = true;
  bool done = false;
};

class FakeServer {
 public:
  explicit FakeServer(std::map<std::string, std::string> parameters)
      : p_(std::move(parameters)),
        fault_(Env("FAKE_RCSS_FAULT")),
        max_wait_(std::chrono::milliseconds(std::stoi(Env("FAKE_RCSS_MAX_WAIT_MS", "1250")))),
        started_(std::time(nullptr)) {}

  int Run();

 private:
  int Int(const std::string& name) const { return std::stoi(p_.at(name)); }
  bool Bool(const std::string& name) const { return IsTrue(p_.at(name)); }

  void OpenLogs();
  void AcceptInits(int timeout_ms);
  void Init(const std::string& message, const sockaddr_in& from);
  void Disconnect(Player& player);
  bool PlayCycle(int cycle);
  void ComputeScore();
  [[noreturn]] void Finalize(const std::string& message);
  std::string TeamPart(int side) const;

  std::map<std::string, std::string> p_;
  std::string fault_;
  std::chrono::milliseconds max_wait_;
  std::time_t started_;
  int player_socket_ = -1;
  std::vector<std::string> teams_;  // [0] left, [1] right, by first connection
  std::vector<Player> players_;
  int missed_in_a_row_ = 0;
  fs::path game_log_;
  fs::path text_log_;
  std::ofstream rcg_;
  int score_[2] = {0, 0};
  int penalties_[2] = {0, 0};
  bool shoot_out_ = false;
  long seed_ = 0;
};

void FakeServer::OpenLogs() {
  if (Bool("server::game_logging")) {
    game_log_ = fs::path(p_["server::game_log_dir"]) / "incomplete.rcg";
    rcg_.open(game_log_);
    rcg_ << "ULG6\n(server_param (fake 1))\n" << std::flush;
  }
  if (Bool("server::text_logging")) {
    text_log_ = fs::path(p_["server::text_log_dir"]) / "incomplete.rcl";
    std::ofstream(text_log_) << "0,0\tRecv fake: started\n";
  }
}

void FakeServer::Init(const std::string& message, const sockaddr_in& from) {
  // "(init TEAM (version V))" or "(init TEAM (version V) (goalie))"
  char team[64] = {};
  double version = 0.0;
  if (std::sscanf(message.c_str(), "(init %63s (version %lf", team, &version) != 2) {
    return;
  }
  std::string name = team;
  int side = -1;
  for (size_t i = 0; i < teams_.size(); ++i) {
    if (teams_[i] == name) {
      side = static_cast<int>(i);
    }
  }
  int unum = 0;
  for (const Player& p : players_) {
    unum += p.team == name ? 1 : 0;
  }
  ++unum;
  const bool refused = (side < 0 && teams_.size() == 2) || unum > 11;
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  connect(fd, reinterpret_cast<const sockaddr*>(&from), sizeof(from));
  if (refused) {
    const std::string error = "(error no_more_team_or_player_or_goalie)";
    send(fd, error.data(), error.size(), 0);
    close(fd);
    return;
  }
  if (side < 0) {
    teams_.push_back(name);
    side = static_cast<int>(teams_.size()) - 1;
  }
  const std::string reply = std::string("(init ") + (side == 0 ? "l " : "r ") +
                            std::to_string(unum) + " before_kick_off)";
  send(fd, reply.data(), reply.size(), 0);
  players_.push_back(Player{name, unum, fd, true, false});
  std::cout << "A new (v" << static_cast<int>(version) << ") player (" << name << ' ' << unum
            << ") connected." << std::endl;
}

void FakeServer::AcceptInits(int timeout_ms) {
  pollfd fd{player_socket_, POLLIN, 0};
  if (poll(&fd, 1, timeout_ms) <= 0) {
    return;
  }
  char buffer[8192];
  sockaddr_in from{};
  socklen_t length = sizeof(from);
  const ssize_t got = recvfrom(player_socket_, buffer, sizeof(buffer) - 1, MSG_DONTWAIT,
                               reinterpret_cast<sockaddr*>(&from), &length);
  if (got > 0) {
    buffer[got] = '\0';
    Init(buffer, from);
  }
}

void FakeServer::Disconnect(Player& player) {
  if (player.enabled) {
    player.enabled = false;
    std::cout << "A player disconnected : (" << player.team << " " << player.unum << ")\n";
  }
}

// One synchronous cycle: "(think)" to everyone, then each one's "(done)". False when the
// server gives up on its clients, as the real one does after 20 missed cycles.
bool FakeServer::PlayCycle(int cycle) {
  for (Player& p : players_) {
    p.done = !p.enabled;
    if (p.enabled && send(p.socket, "(think)", 7, 0) < 0 && errno == ECONNREFUSED) {
      Disconnect(p);
      p.done = true;
    }
  }
  const Clock::time_point deadline = Clock::now() + max_wait_;
  while (!g_stop) {
    std::vector<pollfd> fds;
    std::vector<Player*> waiting;
    for (Player& p : players_) {
      if (!p.done) {
        fds.push_back({p.socket, POLLIN, 0});
        waiting.push_back(&p);
      }
    }
    if (fds.empty()) {
      missed_in_a_row_ = 0;
      return true;
    }
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      std::cerr << "Someone missed a cycle at " << cycle << std::endl;
      return ++missed_in_a_row_ <= 20;
    }
    poll(fds.data(), fds.size(), static_cast<int>(left.count()));
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].revents == 0) {
        continue;
      }
      char buffer[8192];
      const ssize_t got = recv(fds[i].fd, buffer, sizeof(buffer) - 1, MSG_DONTWAIT);
      if (got < 0 && errno == ECONNREFUSED) {  // the player's port is gone: it died
        Disconnect(*waiting[i]);
        waiting[i]->done = true;
      } else if (got > 0) {
        buffer[got] = '\0';
        if (std::strstr(buffer, "(done)") != nullptr) {
          waiting[i]->done = true;
        }
      }
    }
    AcceptInits(0);  // late players may still join, as in the real server
  }
  return true;
}

void FakeServer::ComputeScore() {
  seed_ = std::stol(p_["player::random_seed"]);
  if (seed_ < 0) {
    seed_ = static_cast<long>(std::time(nullptr));
  }
  const std::string fixed = Env("FAKE_RCSS_SCORE");
  if (!fixed.empty() && std::sscanf(fixed.c_str(), "%d-%d", &score_[0], &score_[1]) == 2) {
  } else {
    score_[0] = static_cast<int>(seed_ % 4);
    score_[1] = static_cast<int>((seed_ / 4) % 3);
  }
  if (score_[0] == score_[1] && Bool("server::penalty_shoot_outs")) {
    shoot_out_ = true;
    penalties_[0] = 2 + static_cast<int>(seed_ % 4);
    penalties_[1] = penalties_[0] == 5 ? 3 : penalties_[0] + 1;
  }
}

std::string FakeServer::TeamPart(int side) const {
  if (static_cast<int>(teams_.size()) <= side) {
    return "null";
  }
  std::string part = teams_[static_cast<size_t>(side)] + "_" + std::to_string(score_[side]);
  if (shoot_out_ && teams_.size() == 2) {
    part += "_" + std::to_string(penalties_[side]);
    part += penalties_[side] > penalties_[1 - side] ? "w" : "";
  }
  return part;
}

void FakeServer::Finalize(const std::string& message) {
  for (Player& p : players_) {
    if (p.enabled) {
      send(p.socket, "(bye)", 5, 0);
    }
  }
  std::cout << '\n' << message << '\n';
  char date[64] = "";
  std::strftime(date, sizeof(date), p_["server::log_date_format"].c_str(),
                std::localtime(&started_));
  const std::string base = (Bool("server::game_log_dated") ? std::string(date) : std::string()) +
                           TeamPart(0) + "-vs-" + TeamPart(1);
  if (!game_log_.empty()) {
    rcg_ << "(result " << base << ")\n";
    rcg_.close();
    fs::rename(game_log_, game_log_.parent_path() / (base + ".rcg"));
  }
  if (!text_log_.empty()) {
    fs::rename(text_log_, text_log_.parent_path() / (base + ".rcl"));
  }
  if (fault_ != "no_score") {
    char when[64] = "";
    std::strftime(when, sizeof(when), "%Y-%m-%d %H:%M:%S", std::localtime(&started_));
    auto quoted = [this](int side) {
      return static_cast<int>(teams_.size()) > side ? "'" + teams_[static_cast<size_t>(side)] + "'"
                                                    : std::string("null");
    };
    std::cout << "\nGame Results:\n\t" << when << "\n\t" << quoted(0) << " vs " << quoted(1)
              << "\n\tScore: " << score_[0] + (fault_ == "bad_score" ? 1 : 0) << " - " << score_[1]
              << "\n ";
    if (shoot_out_) {
      std::cout << "\tPenalties: " << penalties_[0] << " (5) - " << penalties_[1] << " (5)\n";
    }
    std::cout << std::endl;
  }
  std::cout.flush();
  std::exit(0);
}

int FakeServer::Run() {
  const std::string marker = Env("FAKE_RCSS_MARKER");
  if (!marker.empty()) {
    if (fs::exists(marker)) {
      fault_.clear();
    } else {
      std::ofstream(marker) << "1\n";
    }
  }
  if (fault_ == "exit_early") {
    std::cerr << "fake_rcssserver: simulated failure before binding" << std::endl;
    return 1;
  }
  if (fault_ == "ports_in_use") {
    std::cerr << "Error initializing sockets: port=" << p_["server::port"]
              << ". Address already in use" << std::endl;
    return 1;
  }
  if (fault_ == "no_bind") {
    while (!g_stop) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return 0;
  }
  player_socket_ = BindUdp(Int("server::port"));
  const int trainer = BindUdp(Int("server::coach_port"));
  const int coach = BindUdp(Int("server::olcoach_port"));
  OpenLogs();
  ComputeScore();
  std::cout << "\nHit CTRL-C to exit\n";  // not flushed: the real one does not either
  std::cout << "Waiting for players to connect\n";

  // Before kick-off: auto mode starts the game when 22 players are in, or connect_wait ends.
  const Clock::time_point connect_deadline =
      Clock::now() + std::chrono::milliseconds(100) * Int("server::connect_wait");
  int kick_off_wait = Int("server::kick_off_wait");
  bool announced = false;
  while (!g_stop && Clock::now() < connect_deadline && kick_off_wait > 0) {
    AcceptInits(1);
    if (players_.size() == 22) {
      if (!announced) {
        std::cout << "Waiting to kick off\n";
        announced = true;
      }
      --kick_off_wait;
    }
  }
  const int halves = Int("server::nr_normal_halfs");
  const int cycles = Int("server::half_time") * 10 * halves;
  for (int cycle = 1; cycle <= cycles && !g_stop; ++cycle) {
    if (fault_ == "crash" && cycle == cycles / 2) {
      std::abort();
    }
    if (fault_ == "hang" && cycle == cycles / 2) {
      while (!g_stop) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      break;
    }
    if (!PlayCycle(cycle)) {
      std::cerr << "Waiting too long for clients! Exiting" << std::endl;
      Finalize("Server Killed. Exiting...");
    }
    if (rcg_.is_open()) {
      rcg_ << "(show " << cycle << ")\n";
    }
  }
  if (g_stop) {
    Finalize("Server Killed. Exiting...");
  }
  std::cout << "Waiting after end of match\n";
  for (int wait = Int("server::game_over_wait"); wait > 0 && !g_stop; --wait) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  close(trainer);
  close(coach);
  Finalize("Game Over. Exiting...");
}

}  // namespace

int main(int argc, char** argv) {
  std::cout << "rcssserver-19.0.0\n\nCopyright (C) 1995, 1996, 1997, 1998, 1999 "
               "Electrotechnical Laboratory.\n2000 - 2024 RoboCup Soccer Simulator Maintenance "
               "Group.\n(fake_rcssserver, for tests)\n"
            << std::endl;
  std::map<std::string, std::string> parameters = DefaultParameters();
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    while (arg.starts_with("-")) {
      arg.erase(0, 1);
    }
    if (arg == "help") {
      PrintHelp();
      return 1;
    }
    const size_t equals = arg.find('=');
    const std::string name = arg.substr(0, equals);
    if (equals == std::string::npos || !parameters.contains(name)) {
      const size_t colons = name.find("::");
      const std::string module = colons == std::string::npos ? name : name.substr(0, colons);
      std::cerr << "cmd line args: 1: error: while parsing \"" << name << "\"\n"
                << "cmd line args: 1: error: '" << module << "' has no parameter called '"
                << (colons == std::string::npos ? name : name.substr(colons + 2)) << "'"
                << std::endl;
      PrintHelp();
      return 1;
    }
    parameters[name] = arg.substr(equals + 1);
  }

  // As the real server: the configuration directory is created if missing.
  const std::string home = Env("HOME");
  const fs::path conf = !Env("RCSS_CONF_DIR").empty() ? fs::path(Env("RCSS_CONF_DIR"))
                        : !home.empty()               ? fs::path(home) / ".rcssserver"
                                                      : fs::path("~/.rcssserver");
  std::error_code error;
  fs::create_directories(conf, error);
  if (!fs::exists(conf / "server.conf")) {
    std::ofstream(conf / "server.conf") << "# fake_rcssserver\n";
  }

  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGHUP, &action, nullptr);
  return FakeServer(std::move(parameters)).Run();
}
