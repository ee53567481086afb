// Another user of the same machine, as a real second Unix account (useradd, removed after):
// against a run started by hand, with its own local worker, it tries every door the master
// holds (each port and socket the master process listens on, its database with -wal and -shm,
// its lock, its keys, the workers' socket directory) and every door of `serve` (the pages, the
// API, the metrics and the live updates, without a token and with wrong ones). Each is
// refused, and the owner's run ends with the table of a run nobody tried. The owner's own
// dashboard URL and Prometheus scrape still work. Needs root to make the account; skipped
// with the reason otherwise.
#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "tests/support/configs.h"
#include "tests/support/process.h"

namespace dca {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WaitFor;

const std::string kMaster = DCA_MASTER_BINARY;
const std::string kWorker = DCA_WORKER_BINARY;
const std::string kSource = DCA_SOURCE_DIR;

// A plain account for the test's lifetime: useradd on construction, userdel on destruction.
class SecondUser {
 public:
  SecondUser() : name_("dca-other-" + std::to_string(::getpid())) {
    const testing::CommandResult made =
        RunCommand("useradd --system --no-create-home --shell /usr/sbin/nologin " + name_);
    if (made.exit_code != 0) {
      error_ = "useradd " + name_ + " failed: " + made.err;
      return;
    }
    const passwd* entry = ::getpwnam(name_.c_str());
    if (entry == nullptr) {
      error_ = "useradd made no " + name_;
      return;
    }
    uid_ = entry->pw_uid;
    gid_ = entry->pw_gid;
  }
  ~SecondUser() {
    if (uid_ != 0) {
      RunCommand("userdel " + name_);
    }
  }
  SecondUser(const SecondUser&) = delete;
  SecondUser& operator=(const SecondUser&) = delete;

  const std::string& error() const { return error_; }

  // Runs `body` in a child process that is this user alone (no root, no groups of root's) and
  // returns what it returned: by convention the list of doors that opened, empty if none.
  std::string Try(const std::function<std::string()>& body) const {
    int pipe_fds[2];
    if (::pipe(pipe_fds) != 0) {
      return "pipe failed";
    }
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::close(pipe_fds[0]);
      std::string out;
      if (::setgroups(0, nullptr) != 0 || ::setgid(gid_) != 0 || ::setuid(uid_) != 0 ||
          ::getuid() != uid_ || ::geteuid() != uid_) {
        out = "could not become " + name_;
      } else {
        out = body();
      }
      for (size_t sent = 0; sent < out.size();) {
        const ssize_t n = ::write(pipe_fds[1], out.data() + sent, out.size() - sent);
        if (n <= 0) {
          break;
        }
        sent += static_cast<size_t>(n);
      }
      ::_exit(0);
    }
    ::close(pipe_fds[1]);
    std::string out;
    char buffer[4096];
    for (ssize_t n; (n = ::read(pipe_fds[0], buffer, sizeof buffer)) > 0;) {
      out.append(buffer, static_cast<size_t>(n));
    }
    ::close(pipe_fds[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      out += "the child of " + name_ + " died (status " + std::to_string(status) + ")";
    }
    return out;
  }

  // `args` run as this user (setpriv), e.g. a dca-worker.
  std::vector<std::string> Command(const std::vector<std::string>& args) const {
    std::vector<std::string> command = {"/usr/bin/setpriv", "--reuid=" + std::to_string(uid_),
                                        "--regid=" + std::to_string(gid_), "--clear-groups", "--"};
    command.insert(command.end(), args.begin(), args.end());
    return command;
  }

 private:
  std::string name_;
  std::string error_;
  uid_t uid_ = 0;
  gid_t gid_ = 0;
};

// configs/demo.json with few games, each taking wall time, so that a run on workers lasts
// some seconds: long enough for the second user's tries.
std::string WriteConfig(const TempDir& dir) {
  std::ifstream in(kSource + "/configs/demo.json");
  nlohmann::json config = nlohmann::json::parse(in);
  config["search"] = testing::SmallSearch();
  config["surrogate"] = {{"game_seconds", 0.06}};
  const std::string path = dir.File("config.json");
  testing::WriteFile(path, config.dump(2));
  return path;
}

std::string TestsCsv(const std::string& db) {
  const testing::CommandResult r = RunCommand(kMaster + " tests --db " + db + " --format csv");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

// The socket inodes the process holds open (/proc/PID/fd).
std::set<std::string> SocketInodes(pid_t pid) {
  std::set<std::string> inodes;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", error)) {
    const std::string target = fs::read_symlink(entry.path(), error).string();
    if (target.starts_with("socket:[")) {
      inodes.insert(target.substr(8, target.size() - 9));
    }
  }
  return inodes;
}

// Every endpoint a worker could try on the process `pid`: a tcp:// for each TCP port it
// listens on (IPv4 and IPv6) and an ipc:// for each Unix socket path it holds, as
// /proc/net/{tcp,tcp6,unix} list them.
std::vector<std::string> EndpointsOf(pid_t pid) {
  const std::set<std::string> inodes = SocketInodes(pid);
  std::vector<std::string> endpoints;
  for (const char* table : {"/proc/net/tcp", "/proc/net/tcp6"}) {
    std::istringstream lines(ReadFile(table));
    std::string line;
    std::getline(lines, line);  // the header
    while (std::getline(lines, line)) {
      std::istringstream fields(line);
      std::string slot, local, remote, state, queues, timer, retransmits, uid, timeout, inode;
      fields >> slot >> local >> remote >> state >> queues >> timer >> retransmits >> uid >>
          timeout >> inode;
      if (state == "0A" && inodes.contains(inode)) {  // LISTEN
        const int port = std::stoi(local.substr(local.find(':') + 1), nullptr, 16);
        endpoints.push_back("tcp://127.0.0.1:" + std::to_string(port));
      }
    }
  }
  std::istringstream lines(ReadFile("/proc/net/unix"));
  std::string line;
  std::getline(lines, line);
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string num, refs, protocol, flags, type, state, inode, path;
    fields >> num >> refs >> protocol >> flags >> type >> state >> inode >> path;
    if (inodes.contains(inode) && !path.empty()) {
      endpoints.push_back("ipc://" + path);
    }
  }
  return endpoints;
}

// As the second user: connect(2) to a Unix socket path, "" when refused with EACCES.
std::string ConnectUnix(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, path.c_str(), sizeof address.sun_path - 1);
  const int rc = ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  const int error = errno;
  ::close(fd);
  if (rc == 0) {
    return "connected to " + path + "\n";
  }
  return error == EACCES ? "" : "connect " + path + ": " + std::strerror(error) + "\n";
}

// As the second user: a hand-made worker on `endpoint` says hello, then sends a result with a
// made-up lease; "" when no answer at all comes back (no welcome, no ack).
std::string SendForgedResult(const std::string& endpoint) {
  zmq::context_t context;
  zmq::socket_t dealer(context, zmq::socket_type::dealer);
  dealer.set(zmq::sockopt::linger, 0);
  dealer.connect(endpoint);
  const nlohmann::json hello = {{"type", "hello"}, {"protocol", 2},     {"worker", "other"},
                                {"host", "other"}, {"pid", ::getpid()}, {"runners", {"surrogate"}}};
  const nlohmann::json result = {
      {"type", "result"},
      {"job", 1},
      {"attempt", 1},
      {"lease", "00000000000000000000000000000000"},
      {"outcome", {{"goals_for", 9}, {"goals_against", 0}, {"duration_s", 1.0}}}};
  dealer.send(zmq::buffer(hello.dump()), zmq::send_flags::dontwait);
  dealer.send(zmq::buffer(result.dump()), zmq::send_flags::dontwait);
  zmq::pollitem_t item{dealer.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, 2000ms) > 0) {
    zmq::message_t answer;
    (void)dealer.recv(answer, zmq::recv_flags::dontwait);
    return "an answer on " + endpoint + ": " + answer.to_string() + "\n";
  }
  return "";
}

// As the second user: open(2) for reading, "" when refused with EACCES (or absent).
std::string Read(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  const int error = errno;
  if (fd >= 0) {
    ::close(fd);
    return "read " + path + "\n";
  }
  return error == EACCES || error == ENOENT ? "" : path + ": " + std::strerror(error) + "\n";
}

// As the second user: GET `path` of serve with `headers`; "" when answered 401.
std::string Get(int port, const std::string& path, const httplib::Headers& headers) {
  httplib::Client client("127.0.0.1", port);
  client.set_read_timeout(10);
  const httplib::Result r = client.Get(path, headers);
  if (!r) {
    return "no answer to GET " + path + "\n";
  }
  return r->status == 401 ? "" : "GET " + path + ": " + std::to_string(r->status) + "\n";
}

class OtherUserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) {
      GTEST_SKIP() << "needs root, to make a second Unix user with useradd";
    }
    if (RunCommand("command -v useradd >/dev/null && test -x /usr/bin/setpriv").exit_code != 0) {
      GTEST_SKIP() << "needs useradd and setpriv (Debian packages passwd and util-linux)";
    }
    user_ = std::make_unique<SecondUser>();
    if (!user_->error().empty()) {
      GTEST_SKIP() << user_->error();
    }
    // The runs' folder is open to everyone, as a new folder in a home usually is: only the
    // files' own modes keep the second user out.
    ::chmod(dir_.path().c_str(), 0755);
    config_ = WriteConfig(dir_);
  }

  TempDir dir_;
  std::unique_ptr<SecondUser> user_;
  std::string config_;
};

TEST_F(OtherUserTest, CannotJoinSendResultsOrReadARunStartedByHand) {
  const std::string reference_db = dir_.File("reference.db");
  const testing::CommandResult reference =
      RunCommand(kMaster + " run --config " + config_ + " --db " + reference_db + " --in-process");
  ASSERT_EQ(reference.exit_code, 0) << reference.err;

  // The owner's run as README starts it, with one local worker.
  const std::string db = dir_.File("run.db");
  ::setenv("DCA_WORKER_BINARY", kWorker.c_str(), 1);
  ChildProcess master({kMaster, "run", "--config", config_, "--db", db, "--local-workers", "1"},
                      dir_.File("master.log"));
  ASSERT_TRUE(WaitFor(
      [&] { return master.Log().find("listening for workers on") != std::string::npos; }, 30s))
      << master.Log();
  std::vector<std::string> endpoints;
  ASSERT_TRUE(WaitFor(
      [&] {
        endpoints = EndpointsOf(master.pid());
        return !endpoints.empty();
      },
      10s));
  const std::string log = master.Log();
  std::smatch bound;
  ASSERT_TRUE(std::regex_search(log, bound, std::regex("listening for workers on (ipc://\\S+)")))
      << log;
  EXPECT_NE(std::find(endpoints.begin(), endpoints.end(), bound[1].str()), endpoints.end())
      << "the log's endpoint is not among the sockets the master holds";
  const std::string socket_dir = fs::path(bound[1].str().substr(6)).parent_path().string();
  // The owner's own worker, started by hand on the endpoint the log printed, is welcomed.
  ChildProcess mine({kWorker, "--connect", bound[1].str(), "--name", "mine", "--slots", "2"},
                    dir_.File("mine.log"));

  // A worker started by the second user, on every port and socket the master holds.
  std::vector<std::unique_ptr<ChildProcess>> intruders;
  for (size_t i = 0; i < endpoints.size(); ++i) {
    intruders.push_back(std::make_unique<ChildProcess>(
        user_->Command({"timeout", "4", kWorker, "--connect", endpoints[i], "--name",
                        "intruder-" + std::to_string(i), "--log-level", "debug"}),
        dir_.File("intruder" + std::to_string(i) + ".log")));
  }
  // Results and reads, as the second user, while the run goes on.
  EXPECT_EQ(user_->Try([&] {
    std::string opened;
    for (const std::string& endpoint : endpoints) {
      if (endpoint.starts_with("ipc://")) {
        opened += ConnectUnix(endpoint.substr(6));
      }
      opened += SendForgedResult(endpoint);
    }
    for (const std::string& file : {db, db + "-wal", db + "-shm", db + ".lock", socket_dir}) {
      opened += Read(file);
    }
    return opened;
  }),
            "");
  EXPECT_TRUE(master.Running()) << "the run ended before the tries did: make it longer";
  EXPECT_TRUE(fs::exists(db + "-wal")) << "the run's -wal should be there to try";
  for (const std::string& file : {db, db + "-wal", db + "-shm", db + ".lock"}) {
    struct stat info {};
    if (::stat(file.c_str(), &info) == 0) {
      EXPECT_EQ(info.st_mode & 077, 0u) << file;
    }
  }

  for (size_t i = 0; i < intruders.size(); ++i) {
    intruders[i]->Wait(20s);
    EXPECT_EQ(intruders[i]->Log().find("welcome"), std::string::npos) << intruders[i]->Log();
  }
  ASSERT_EQ(master.Wait(120s), 0) << master.Log();
  EXPECT_EQ(mine.Wait(30s), 0) << mine.Log();
  EXPECT_NE(mine.Log().find("welcome to run"), std::string::npos) << mine.Log();
  EXPECT_EQ(master.Log().find("intruder"), std::string::npos) << master.Log();
  EXPECT_EQ(TestsCsv(db), TestsCsv(reference_db));
  const testing::CommandResult workers =
      RunCommand(kMaster + " workers --db " + db + " --format json");
  ASSERT_EQ(workers.exit_code, 0) << workers.err;
  for (const nlohmann::json& worker : nlohmann::json::parse(workers.out)) {
    const std::string name = worker["worker"].get<std::string>();
    EXPECT_TRUE(name == "local-1" || name.starts_with("mine")) << workers.out;
  }
  EXPECT_FALSE(fs::exists(socket_dir)) << "the socket's directory outlived the master";
}

TEST_F(OtherUserTest, CannotJoinARunOnLoopbackTcpWithKeys) {
  const std::string keys = dir_.File("keys");
  ASSERT_EQ(RunCommand(kMaster + " keygen --out " + keys).exit_code, 0);
  const std::string db = dir_.File("run.db");
  const int port = testing::FreeTcpPort();
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(port);
  ::setenv("DCA_WORKER_BINARY", kWorker.c_str(), 1);
  ChildProcess master({kMaster, "run", "--config", config_, "--db", db, "--bind", endpoint,
                       "--keys", keys, "--local-workers", "1"},
                      dir_.File("master.log"));
  ASSERT_TRUE(WaitFor(
      [&] { return master.Log().find("listening for workers on") != std::string::npos; }, 30s))
      << master.Log();
  // Keys of its own, which the run's allow-list does not hold, and none at all.
  const std::string other_keys = "/tmp/dca-other-keys-" + std::to_string(::getpid());
  std::string keygen;
  for (const std::string& word : user_->Command({kMaster, "keygen", "--out", other_keys})) {
    keygen += word + " ";
  }
  const testing::CommandResult made = RunCommand(keygen);
  ASSERT_EQ(made.exit_code, 0) << made.err;
  ChildProcess keyless(user_->Command({"timeout", "4", kWorker, "--connect", endpoint, "--name",
                                       "intruder-keyless"}),
                       dir_.File("keyless.log"));
  ChildProcess keyed(user_->Command({"timeout", "4", kWorker, "--connect", endpoint, "--name",
                                     "intruder-keyed", "--keys", other_keys}),
                     dir_.File("keyed.log"));
  EXPECT_EQ(user_->Try([&] {
    std::string opened = SendForgedResult(endpoint);
    for (const std::string& file : {keys + "/master.secret", keys + "/worker.secret",
                                    keys + "/worker.public", keys + "/authorized_workers"}) {
      opened += Read(file);
    }
    return opened;
  }),
            "");
  keyless.Wait(20s);
  keyed.Wait(20s);
  ASSERT_EQ(master.Wait(120s), 0) << master.Log();
  fs::remove_all(other_keys);
  EXPECT_EQ(keyless.Log().find("welcome"), std::string::npos) << keyless.Log();
  EXPECT_EQ(keyed.Log().find("welcome"), std::string::npos) << keyed.Log();
  EXPECT_EQ(master.Log().find("intruder"), std::string::npos) << master.Log();
  const testing::CommandResult status = RunCommand(kMaster + " status --db " + db);
  EXPECT_NE(status.out.find("CURVE: only workers with an authorized key can join"),
            std::string::npos)
      << status.out;
}

// `serve` of the run: the second user gets 401 for everything, whatever token it makes up;
// the owner opens the printed URL, and Prometheus scrapes with the token file.
TEST_F(OtherUserTest, CannotReadTheDashboardApiMetricsOrLiveUpdates) {
  const std::string db = dir_.File("run.db");
  const testing::CommandResult run = RunCommand("DCA_WORKER_BINARY=" + kWorker + " " + kMaster +
                                                " run --config " + config_ + " --db " + db);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string token_file = dir_.File("serve.token");
  const int port = testing::FreeTcpPort();
  ChildProcess serve({kMaster, "serve", "--db", db, "--listen", "127.0.0.1:" + std::to_string(port),
                      "--token-file", token_file},
                     dir_.File("serve.log"));
  std::smatch printed;
  std::string log;
  ASSERT_TRUE(WaitFor(
      [&] {
        log = serve.Log();
        return std::regex_search(log, printed,
                                 std::regex("open (http://127\\.0\\.0\\.1:" + std::to_string(port) +
                                            "/\\?token=([0-9a-f]{32}))\\n"));
      },
      30s))
      << serve.Log();
  const std::string token = printed[2].str();
  EXPECT_EQ(ReadFile(token_file), token + "\n");

  const std::vector<std::string> paths = {"/",     "/api/runs",      "/api/runs/run", "/metrics",
                                          "/live", "/runs/run/live", "/runs/run"};
  EXPECT_EQ(user_->Try([&] {
    std::string opened = Read(token_file);
    const std::string wrong = "0123456789abcdef0123456789abcdef";
    for (const std::string& path : paths) {
      opened += Get(port, path, {});
      opened += Get(port, path, {{"Authorization", "Bearer " + wrong}});
      opened += Get(port, path, {{"Cookie", "dca-token-" + std::to_string(port) + "=" + wrong}});
      opened += Get(port, path + "?token=" + wrong, {});
    }
    return opened;
  }),
            "");

  // The owner: the printed URL gives the cookie that opens the pages.
  httplib::Client client("127.0.0.1", port);
  const httplib::Result first = client.Get("/?token=" + token);
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 303);
  const std::string cookie = first->get_header_value("Set-Cookie");
  const httplib::Result page = client.Get("/", {{"Cookie", cookie.substr(0, cookie.find(';'))}});
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("data-run=\"run\""), std::string::npos) << page->body;
  // Prometheus: authorization: {credentials_file: serve.token}, i.e. a bearer token.
  const httplib::Result metrics =
      client.Get("/metrics", {{"Authorization", "Bearer " + ReadFile(token_file).substr(0, 32)}});
  ASSERT_TRUE(metrics);
  EXPECT_EQ(metrics->status, 200);
  EXPECT_NE(metrics->body.find("dca_tests{run=\"run\""), std::string::npos) << metrics->body;
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(20s), 0) << serve.Log();
}

}  // namespace
}  // namespace dca
