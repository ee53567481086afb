// fake_team: a team of minimal players for rcssserver (the real one in synch mode, or
// fake_rcssserver), started as helios-base's start.sh is:
//
//   fake_team -h HOST -p PORT -t NAME [--players N] [--mode passive|kicker]
//             [--fault F] [--at CYCLE] [--detach]
//
// Each player has its own UDP socket, sends "(init NAME (version 19))" (the first with
// "(goalie)"), talks to the address the answer came from, and answers every "(think)" with
// "(done)", which is what synch mode needs. In kicker mode a player also turns to the ball,
// runs to it and kicks it at the opponents' goal, so real games have goals. The team exits on
// "(bye)" or when the server has been silent for 3 s, as real players do after ~5 s.
//
// Faults, for the runner's tests: never_connect (wait without connecting), some (connect
// 7 players), wrong_name (connect as NAME + "X"), crash (die by SIGKILL at --at), hang (stop
// answering at --at and ignore SIGTERM). --detach forks, leaves the process group (setsid)
// and lets the launcher exit at once, as a team that daemonises.
// It also writes the DCA_* variables it received to dca_env.txt in its working directory.
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Options {
  std::string host = "127.0.0.1";
  int port = 6000;
  std::string team = "fake";
  int players = 11;
  std::string mode = "passive";
  std::string fault = "none";
  int at = 20;
  bool detach = false;
};

// What a player saw last: the ball and the goal it attacks, relative to its body.
struct Sight {
  bool ball = false;
  double ball_dist = 0.0;
  double ball_dir = 0.0;
  bool goal = false;
  double goal_dir = 0.0;
};

struct Player {
  int socket = -1;
  bool connected = false;
  char side = 'l';
  int unum = 0;
  bool moved = false;
  Sight sight;
};

[[noreturn]] void Usage(const std::string& why) {
  std::cerr << "fake_team: " << why
            << "\nusage: fake_team -h HOST -p PORT -t NAME [--players N] [--mode passive|kicker] "
               "[--fault never_connect|some|wrong_name|crash|hang] [--at CYCLE] [--detach]\n";
  std::exit(2);
}

Options ParseOptions(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        Usage("missing value for " + arg);
      }
      return argv[++i];
    };
    if (arg == "-h" || arg == "--host") {
      o.host = value();
    } else if (arg == "-p" || arg == "--port") {
      o.port = std::stoi(value());
    } else if (arg == "-t" || arg == "--team") {
      o.team = value();
    } else if (arg == "--players") {
      o.players = std::stoi(value());
    } else if (arg == "--mode") {
      o.mode = value();
    } else if (arg == "--fault") {
      o.fault = value();
    } else if (arg == "--at") {
      o.at = std::stoi(value());
    } else if (arg == "--detach") {
      o.detach = true;
    } else {
      Usage("unknown argument " + arg);
    }
  }
  return o;
}

sockaddr_in Resolve(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), nullptr, &hints, &found) != 0 || found == nullptr) {
    Usage("cannot resolve " + host);
  }
  sockaddr_in address = *reinterpret_cast<sockaddr_in*>(found->ai_addr);
  freeaddrinfo(found);
  address.sin_port = htons(static_cast<uint16_t>(port));
  return address;
}

void Send(const Player& p, const std::string& message) {
  send(p.socket, message.c_str(), message.size() + 1, 0);  // with its NUL, as librcsc does
}

// Sends init until the server answers (it may not be listening yet); true when connected.
// A resent init that the server did get would make a second player of the same socket, so
// the wait for an answer is long.
bool Connect(Player* p, const sockaddr_in& server, const std::string& team, bool goalie) {
  p->socket = socket(AF_INET, SOCK_DGRAM, 0);
  const std::string init =
      "(init " + team + " (version 19)" + (goalie ? std::string(" (goalie)") : "") + ")";
  for (int attempt = 0; attempt < 10; ++attempt) {
    sendto(p->socket, init.c_str(), init.size() + 1, 0, reinterpret_cast<const sockaddr*>(&server),
           sizeof(server));
    pollfd fd{p->socket, POLLIN, 0};
    if (poll(&fd, 1, 2000) <= 0) {
      continue;
    }
    char buffer[8192] = {};
    sockaddr_in from{};
    socklen_t length = sizeof(from);
    const ssize_t got = recvfrom(p->socket, buffer, sizeof(buffer) - 1, 0,
                                 reinterpret_cast<sockaddr*>(&from), &length);
    if (got <= 0) {
      continue;
    }
    if (std::sscanf(buffer, "(init %c %d", &p->side, &p->unum) != 2) {
      std::cerr << "fake_team: refused: " << buffer << "\n";
      return false;
    }
    connect(p->socket, reinterpret_cast<const sockaddr*>(&from), sizeof(from));
    p->connected = true;
    return true;
  }
  return false;
}

// Reads "((b) DIST DIR" and "((g l|r) DIST DIR" out of a see message.
void ReadSight(const std::string& see, char attacked_goal, Sight* sight) {
  sight->ball = false;
  sight->goal = false;
  double dist = 0.0;
  double dir = 0.0;
  const size_t ball = see.find("((b) ");
  if (ball != std::string::npos &&
      std::sscanf(see.c_str() + ball, "((b) %lf %lf", &dist, &dir) == 2) {
    sight->ball = true;
    sight->ball_dist = dist;
    sight->ball_dir = dir;
  }
  const std::string goal = std::string("((g ") + attacked_goal + ") ";
  const size_t at = see.find(goal);
  if (at != std::string::npos &&
      std::sscanf(see.c_str() + at + goal.size(), "%lf %lf", &dist, &dir) == 2) {
    sight->goal = true;
    sight->goal_dir = dir;
  }
}

// One body command per cycle: to the ball, and at the goal once there.
std::string KickerCommand(Player* p, bool before_kick_off) {
  if (before_kick_off && !p->moved) {
    p->moved = true;
    const int row = p->unum - 6;
    return "(move " + std::to_string(-5 - (p->unum % 5) * 6) + " " + std::to_string(row * 5) + ")";
  }
  const Sight& s = p->sight;
  if (!s.ball) {
    return "(turn 40)";
  }
  if (s.ball_dist < 0.8) {
    return "(kick 100 " + std::to_string(s.goal ? s.goal_dir : 0.0) + ")";
  }
  if (std::abs(s.ball_dir) > 15.0) {
    return "(turn " + std::to_string(s.ball_dir) + ")";
  }
  return "(dash 100)";
}

void WriteEnvironment() {
  std::ofstream out("dca_env.txt");
  for (const char* name : {"DCA_DESIGN", "DCA_DESIGN_FILE", "DCA_SEED", "DCA_SIDE"}) {
    const char* value = std::getenv(name);
    out << name << "=" << (value ? value : "") << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o = ParseOptions(argc, argv);
  WriteEnvironment();
  if (o.detach) {
    if (fork() != 0) {
      return 0;  // the launcher's part is done, like start.sh
    }
    setsid();
  }
  if (o.fault == "never_connect") {
    while (true) {
      pause();
    }
  }
  if (o.fault == "wrong_name") {
    o.team = (o.team + "X").substr(0, 15);
  }
  if (o.fault == "some") {
    o.players = 7;
  }
  const sockaddr_in server = Resolve(o.host, o.port);
  std::vector<Player> players(static_cast<size_t>(o.players));
  for (size_t i = 0; i < players.size(); ++i) {
    if (!Connect(&players[i], server, o.team, i == 0)) {
      std::cerr << "fake_team: player " << i + 1 << " could not connect\n";
    }
  }

  int cycle = 0;
  bool before_kick_off = true;
  auto last_heard = std::chrono::steady_clock::now();
  while (true) {
    std::vector<pollfd> fds;
    for (const Player& p : players) {
      fds.push_back({p.connected ? p.socket : -1, POLLIN, 0});
    }
    poll(fds.data(), fds.size(), 100);
    if (std::chrono::steady_clock::now() - last_heard > std::chrono::seconds(3)) {
      return 0;  // the server went silent: it is gone
    }
    for (size_t i = 0; i < players.size(); ++i) {
      if (!(fds[i].revents & POLLIN)) {
        continue;
      }
      char buffer[16384] = {};
      const ssize_t got = recv(players[i].socket, buffer, sizeof(buffer) - 1, 0);
      if (got <= 0) {
        continue;
      }
      last_heard = std::chrono::steady_clock::now();
      const std::string message(buffer);
      Player& p = players[i];
      if (message.starts_with("(bye)")) {
        return 0;
      }
      if (message.find("before_kick_off") == std::string::npos && message.starts_with("(hear ") &&
          message.find("referee") != std::string::npos) {
        before_kick_off = false;
      }
      if (message.starts_with("(see ")) {
        ReadSight(message, p.side == 'l' ? 'r' : 'l', &p.sight);
      } else if (message.starts_with("(think)")) {
        if (i == 0) {
          ++cycle;
        }
        if (o.fault == "crash" && cycle >= o.at) {
          kill(getpid(), SIGKILL);
        }
        if (o.fault == "hang" && cycle >= o.at) {
          signal(SIGTERM, SIG_IGN);
          while (true) {
            pause();
          }
        }
        if (o.mode == "kicker") {
          Send(p, KickerCommand(&p, before_kick_off));
        }
        Send(p, "(done)");
      }
    }
  }
}
