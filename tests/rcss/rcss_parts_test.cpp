// The rcss runner's parts on their own: reading rcssserver's output and log names (on lines
// as the real server prints them), port blocks, and process supervision.
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "common/process/child_processes.h"
#include "tests/rcss/rcss_test_support.h"
#include "worker/runners/game_dir.h"
#include "worker/runners/game_logs.h"
#include "worker/runners/game_namespace.h"
#include "worker/runners/log_name.h"
#include "worker/runners/ports.h"
#include "worker/runners/server_output.h"

namespace dca::worker {
namespace {

using testing::ProcessesTagged;
using testing::TempDir;
using testing::UniqueTag;

ServerOutput Read(const std::vector<std::string>& lines) {
  ServerOutput output;
  for (const std::string& line : lines) {
    output.Feed(line);
  }
  return output;
}

std::vector<std::string> Connections(const std::string& team, int from, int to) {
  std::vector<std::string> lines;
  for (int n = from; n <= to; ++n) {
    lines.push_back("A new (v19) player (" + team + " " + std::to_string(n) + ") connected.");
  }
  return lines;
}

// rcssserver 19's end of a game on stdout: stadium.cpp and stdoutsaver.cpp, with the tab
// indents, the stray space after the score line, and the disconnects of killTeams.
const std::vector<std::string> kEnd = {"Waiting after end of match",
                                       "A player disconnected : (HELIOS_base 3)",
                                       "",
                                       "Game Over. Exiting...",
                                       "",
                                       "Game Results:",
                                       "\t2024-05-01 12:00:00",
                                       "\t'HELIOS_base' vs 'Opp-2_x'",
                                       "\tScore: 2 - 1",
                                       " ",
                                       ""};

TEST(ServerOutputTest, CountsPlayersPerTeamInTheOrderTeamsConnected) {
  std::vector<std::string> lines = {"rcssserver-19.0.0", "", "Hit CTRL-C to exit"};
  for (const std::string& line : Connections("HELIOS_base", 1, 11)) {
    lines.push_back(line);
  }
  for (const std::string& line : Connections("Opp-2_x", 1, 4)) {
    lines.push_back(line);
  }
  lines.push_back("A new (v19) player (HELIOS_base 5) connected.");  // a repeat counts once
  lines.push_back("A new (v19) online coach (HELIOS_base) connected.");
  const ServerOutput output = Read(lines);
  EXPECT_EQ(output.teams(), (std::vector<std::string>{"HELIOS_base", "Opp-2_x"}));
  EXPECT_EQ(output.players("HELIOS_base"), 11);
  EXPECT_EQ(output.players("Opp-2_x"), 4);
  EXPECT_EQ(output.players("nobody"), 0);
  EXPECT_FALSE(output.ended());
  EXPECT_FALSE(output.lost_player());
}

TEST(ServerOutputTest, ReadsTheResultBlockAndIgnoresDisconnectsAfterTheEnd) {
  std::vector<std::string> lines = Connections("HELIOS_base", 1, 11);
  lines.insert(lines.end(), kEnd.begin(), kEnd.end());
  const ServerOutput output = Read(lines);
  EXPECT_TRUE(output.ended());
  EXPECT_FALSE(output.lost_player());
  ASSERT_TRUE(output.result());
  EXPECT_EQ(output.result()->left, "HELIOS_base");
  EXPECT_EQ(output.result()->right, "Opp-2_x");
  EXPECT_EQ(output.result()->left_score, 2);
  EXPECT_EQ(output.result()->right_score, 1);
  EXPECT_FALSE(output.result()->penalties);
}

TEST(ServerOutputTest, ReadsPenaltiesAndNullTeams) {
  const ServerOutput shoot_out =
      Read({"Game Results:", "\t2024-05-01 12:00:00", "\t'A' vs 'B'", "\tScore: 1 - 1",
            " \tPenalties: 4 (5) - 3 (5)", "\tCoin Toss Winner: Left Team"});
  ASSERT_TRUE(shoot_out.result());
  EXPECT_EQ(shoot_out.result()->penalties, std::make_pair(4, 3));

  const ServerOutput alone = Read({"Game Results:", "\t'A' vs null", "\tScore: 0 - 0"});
  ASSERT_TRUE(alone.result());
  EXPECT_EQ(alone.result()->left, "A");
  EXPECT_FALSE(alone.result()->right);
}

TEST(ServerOutputTest, NotesTheFirstPlayerLostBeforeTheEnd) {
  const ServerOutput output =
      Read({"A new (v19) player (A 1) connected.", "A player disconnected : (A 1)",
            "A player disconnected : (B 2)"});
  EXPECT_EQ(output.lost_player(), "A 1");
}

TEST(ServerOutputTest, CollectsStartErrors) {
  // rcss/conf/streamstatushandler.cpp and stadium.cpp, on stderr.
  const ServerOutput bad = Read({"cmd line args: 1: error: while parsing \"server::foo\"",
                                 "cmd line args: 1: error: 'server' has no parameter called 'foo'",
                                 "Usage: rcssserver [[-[-]]namespace::option=VALUE]"});
  EXPECT_EQ(bad.parameter_errors().size(), 2U);
  const ServerOutput busy =
      Read({"Error initializing sockets: port=20001. Address already in use"});
  EXPECT_TRUE(busy.ports_in_use());
  EXPECT_TRUE(busy.parameter_errors().empty());
  const ServerOutput gave_up =
      Read({"Someone missed a cycle at 12", "Waiting too long for clients! Exiting"});
  EXPECT_TRUE(gave_up.gave_up_on_clients());
  EXPECT_NE(gave_up.Tail(1).find("Waiting too long"), std::string::npos);
}

TEST(GameLogNameTest, ReadsScoresWithTeamNamesThatHoldSeparators) {
  const auto name =
      ParseGameLogName("20240501120000-HELIOS_base_2-vs-Opp-2_x_1.rcg", "HELIOS_base", "Opp-2_x");
  ASSERT_TRUE(name);
  EXPECT_EQ(name->left_score, 2);
  EXPECT_EQ(name->right_score, 1);
  EXPECT_FALSE(name->penalties);

  const auto undated = ParseGameLogName("A_0-vs-B_13.rcg.gz", "A", "B");
  ASSERT_TRUE(undated);
  EXPECT_EQ(undated->right_score, 13);
}

TEST(GameLogNameTest, ReadsPenaltiesCoachesAndNull) {
  const auto shoot_out = ParseGameLogName("20240501120000-A_1_4w-vs-B_1_3.rcg", "A", "B");
  ASSERT_TRUE(shoot_out);
  EXPECT_EQ(shoot_out->left_score, 1);
  EXPECT_EQ(shoot_out->penalties, std::make_pair(4, 3));

  const auto coached = ParseGameLogName("20240501120000-A_Coach_3-vs-B_0.rcg", "A", "B");
  ASSERT_TRUE(coached);
  EXPECT_EQ(coached->left_score, 3);

  const auto alone = ParseGameLogName("20240501120000-A_0-vs-null.rcg", "A", std::nullopt);
  ASSERT_TRUE(alone);
  EXPECT_EQ(alone->right_score, 0);
}

TEST(GameLogNameTest, RejectsOtherShapesAndOtherTeams) {
  EXPECT_FALSE(ParseGameLogName("incomplete.rcg", "A", "B"));
  EXPECT_FALSE(ParseGameLogName("20240501120000-A_1-vs-C_0.rcg", "A", "B"));
  EXPECT_FALSE(ParseGameLogName("20240501120000-A_1-vs-B_0.rcl", "A", "B"));
  EXPECT_FALSE(ParseGameLogName("20240501120000-A_x-vs-B_0.rcg", "A", "B"));
}

TEST(PortBlockTest, BlocksOfOneMachineNeverOverlapAndBusyPortsAreSkipped) {
  TempDir dir;
  // A port of the first block is in use by someone outside dca.
  const int outsider = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  address.sin_port = htons(31001);
  ASSERT_EQ(bind(outsider, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
  std::vector<PortBlock> blocks;
  for (int i = 0; i < 3; ++i) {
    std::optional<PortBlock> block =
        PortBlock::Acquire(31000, 31011, dir.path(), std::chrono::milliseconds(50));
    ASSERT_TRUE(block) << i;
    EXPECT_NE(block->port(), 31000);  // 31001 is taken
    blocks.push_back(std::move(*block));
  }
  EXPECT_FALSE(PortBlock::Acquire(31000, 31011, dir.path(),
                                  std::chrono::milliseconds(50)));  // all four blocks are out
  blocks.pop_back();
  EXPECT_TRUE(PortBlock::Acquire(31000, 31011, dir.path(),
                                 std::chrono::milliseconds(50)));  // a released block is free again
  close(outsider);
}

TEST(ProcessTest, EndsAGroupWithBackgroundChildrenAndLeavesNothing) {
  const std::string tag = UniqueTag();
  SpawnOptions options;
  options.argv = {"/bin/sh", "-c", "sleep 60 & sleep 60 & exec sleep 60"};
  options.env = {"PATH=/usr/bin:/bin", "DCA_TEST_TAG=" + tag, GameMarker(tag)};
  const pid_t pid = Spawn(options);
  EXPECT_EQ(getpgid(pid), pid);
  ASSERT_TRUE(
      testing::WaitFor([&] { return ProcessesTagged(tag).size() == 3; }, std::chrono::seconds(5)));
  EXPECT_EQ(EndGameProcesses({pid}, {pid}, {}, GameMarker(tag), std::chrono::seconds(2)), 0);
  EXPECT_TRUE(ProcessesTagged(tag).empty());
}

TEST(ProcessTest, KillsWhatIgnoresSigtermAndWhatLeftItsGroup) {
  BecomeSubreaper();
  const std::string tag = UniqueTag();
  SpawnOptions options;
  // One child ignores SIGTERM; another leaves the group with setsid, as a daemon would.
  options.argv = {"/bin/sh", "-c",
                  "trap '' TERM; setsid sleep 60 & (trap '' TERM; sleep 60) & exec sleep 60"};
  options.env = {"PATH=/usr/bin:/bin", "DCA_TEST_TAG=" + tag, GameMarker(tag)};
  const pid_t pid = Spawn(options);
  ASSERT_TRUE(
      testing::WaitFor([&] { return ProcessesTagged(tag).size() >= 3; }, std::chrono::seconds(5)));
  EXPECT_GE(EndGameProcesses({pid}, {pid}, {}, GameMarker(tag), std::chrono::milliseconds(200)), 1);
  EXPECT_TRUE(ProcessesTagged(tag).empty()) << ProcessesTagged(tag).front();
}

TEST(ProcessTest, SaysWhyACommandCannotStart) {
  SpawnOptions options;
  options.argv = {"no-such-program-dca"};
  options.env = {"PATH=/usr/bin:/bin"};
  EXPECT_THROW(Spawn(options), SpawnError);
  options.argv = {"/bin/true"};
  options.cwd = "/no/such/dir";
  try {
    Spawn(options);
    FAIL() << "started in a missing directory";
  } catch (const SpawnError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/dir"), std::string::npos) << e.what();
  }
}

TEST(ProcessTest, PeekExitLeavesTheChildToReap) {
  SpawnOptions options;
  options.argv = {"/bin/sh", "-c", "exit 3"};
  options.env = {"PATH=/usr/bin:/bin"};
  const pid_t pid = Spawn(options);
  std::optional<int> status;
  ASSERT_TRUE(testing::WaitFor([&] { return (status = PeekExit(pid)).has_value(); },
                               std::chrono::seconds(5)));
  EXPECT_EQ(DescribeStatus(*status), "exited with code 3");
  int reaped = 0;
  EXPECT_EQ(waitpid(pid, &reaped, 0), pid);  // still there to reap
  EXPECT_EQ(WEXITSTATUS(reaped), 3);
}

TEST(GameNamespaceTest, ANamespaceEndsEverythingInItWhenItGoes) {
  std::unique_ptr<GameNamespace> space;
  try {
    space = GameNamespace::Create();
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no namespaces here: " << e.what();
  }
  const std::string tag = UniqueTag();
  SpawnOptions options;
  // The relay stays here (it has this process's environment); the command and the process it
  // detaches with setsid run inside, where setsid does not get them out.
  options.argv = {"/bin/sh", "-c", "setsid sleep 60 & exec sleep 60"};
  options.env = {"PATH=/usr/bin:/bin", "DCA_TEST_TAG=" + tag};
  options.namespace_holder = space->holder();
  const pid_t relay = Spawn(options);
  ASSERT_TRUE(
      testing::WaitFor([&] { return ProcessesTagged(tag).size() >= 2; }, std::chrono::seconds(5)));
  space.reset();
  int status = 0;
  EXPECT_EQ(waitpid(relay, &status, 0), relay);
  EXPECT_TRUE(
      testing::WaitFor([&] { return ProcessesTagged(tag).empty(); }, std::chrono::seconds(5)));
}

TEST(GameNamespaceTest, ANamespaceDiesWithAWorkerKilledWithSigkill) {
  try {
    GameNamespace::Create();
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no namespaces here: " << e.what();
  }
  const std::string tag = UniqueTag();
  const pid_t worker = fork();
  ASSERT_GE(worker, 0);
  if (worker == 0) {
    // The "worker": a game in its namespace, then it waits to be killed.
    const std::unique_ptr<GameNamespace> space = GameNamespace::Create();
    SpawnOptions options;
    options.argv = {"/bin/sh", "-c", "setsid sleep 60 & exec sleep 60"};
    options.env = {"PATH=/usr/bin:/bin", "DCA_TEST_TAG=" + tag};
    options.namespace_holder = space->holder();
    Spawn(options);
    pause();
    _exit(0);
  }
  ASSERT_TRUE(
      testing::WaitFor([&] { return ProcessesTagged(tag).size() >= 2; }, std::chrono::seconds(5)));
  kill(worker, SIGKILL);
  int status = 0;
  EXPECT_EQ(waitpid(worker, &status, 0), worker);
  // No destructor ran: the kernel ended the game's processes (they were not this test's
  // children, so they leave no zombie here).
  const bool gone =
      testing::WaitFor([&] { return ProcessesTagged(tag).empty(); }, std::chrono::seconds(5));
  EXPECT_TRUE(gone) << ProcessesTagged(tag).front();
}

// A worker killed with SIGKILL leaves its games' directories; the next sweep (a worker starting)
// removes those and leaves the directories of games still being played.
TEST(GameDirectoryTest, ASweepRemovesTheDirectoriesOfKilledWorkersOnly) {
  testing::TempDir work;
  const std::filesystem::path dir(work.path());
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t killed = fork();
  ASSERT_GE(killed, 0);
  if (killed == 0) {
    // The "worker" of two games, killed while they run.
    GameDirectory a(dir, "killed-1"), b(dir, "killed-2");
    std::ofstream(a.path() / "logs" / "incomplete.rcg") << "ULG6\n";
    (void)!write(ready[1], "x", 1);
    pause();
    _exit(0);
  }
  char byte = 0;
  ASSERT_EQ(read(ready[0], &byte, 1), 1);
  kill(killed, SIGKILL);
  int status = 0;
  ASSERT_EQ(waitpid(killed, &status, 0), killed);
  close(ready[0]);
  close(ready[1]);
  EXPECT_TRUE(std::filesystem::exists(dir / "dca-rcss-killed-1" / "logs" / "incomplete.rcg"))
      << "no destructor ran";
  const std::filesystem::path other = dir / "not-a-game";
  std::filesystem::create_directories(other);
  {
    GameDirectory live(dir, "live");  // another worker's game, in progress
    EXPECT_TRUE(std::filesystem::exists(live.path() / "conf"));
    EXPECT_EQ(SweepAbandonedGameDirectories(dir), 2);
    EXPECT_FALSE(std::filesystem::exists(dir / "dca-rcss-killed-1"));
    EXPECT_FALSE(std::filesystem::exists(dir / "dca-rcss-killed-2"));
    EXPECT_TRUE(std::filesystem::exists(live.path())) << "a live game's directory stays";
    EXPECT_TRUE(std::filesystem::exists(other)) << "what is not dca's stays";
    EXPECT_EQ(SweepAbandonedGameDirectories(dir), 0);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "dca-rcss-live")) << "a game removes its own";
  EXPECT_EQ(SweepAbandonedGameDirectories(dir / "missing"), 0) << "never throws";
}

TEST(GameLogsTest, KeepsFilesCompressedInAFreshDirectoryEachTime) {
  TempDir dir;
  const std::filesystem::path from = dir.path() + "/game";
  std::filesystem::create_directories(from / "logs");
  std::filesystem::create_directories(from / "conf");
  std::ofstream(from / "server.out") << "hello\n";
  std::ofstream(from / "logs" / "a.rcg") << "ULG6\n";
  std::ofstream(from / "conf" / "server.conf") << "x\n";
  const auto first = KeepGameFiles(from, dir.path() + "/kept", "Opp-game-3", true, {"conf"});
  const auto second = KeepGameFiles(from, dir.path() + "/kept", "Opp-game-3", false, {"conf"});
  EXPECT_EQ(first.filename(), "Opp-game-3");
  EXPECT_EQ(second.filename(), "Opp-game-3-2");
  EXPECT_TRUE(std::filesystem::exists(first / "server.out.gz"));
  EXPECT_TRUE(std::filesystem::exists(first / "logs" / "a.rcg.gz"));
  EXPECT_FALSE(std::filesystem::exists(first / "conf"));
  EXPECT_TRUE(std::filesystem::exists(second / "logs" / "a.rcg"));
}

}  // namespace
}  // namespace dca::worker
