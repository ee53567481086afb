// GameProgram and ProgramRunner against real child processes (tests/process/fake_game.py):
// the requests they write, the answers they accept, and each way a program can fail.
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "common/process/game_failure.h"
#include "common/process/program_runner.h"
#include "tests/process/process_checks.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using process_testing::FakeCommand;
using process_testing::FakeRuns;
using process_testing::RunningFakes;
using process_testing::StartedPrograms;
using testing::TempDir;

GameProgram::Options FakeOptions(const std::string& mode, const TempDir& state,
                                 std::chrono::milliseconds timeout = 5s) {
  GameProgram::Options options;
  options.argv = FakeCommand(mode, state.path());
  options.timeout = timeout;
  return options;
}

nlohmann::json Request(const std::string& id, int game, uint64_t seed) {
  return {{"id", id},          {"game", game},        {"seed", seed}, {"design", {2, 3}},
          {"opponent", "Opp"}, {"opponent_index", 0}, {"test", 0},    {"side", "left"}};
}

TEST(GameProgram, PlaysEveryGameOnTheProgramItStartedOnce) {
  TempDir state;
  GameProgram program(FakeOptions("ok", state));
  EXPECT_EQ(program.pid(), 0) << "nothing starts before the first game";
  for (int i = 0; i < 200; ++i) {
    const uint64_t seed = 1000 + static_cast<uint64_t>(i);
    const GameOutcome outcome = program.Play(Request(std::to_string(i), i, seed));
    EXPECT_EQ(outcome.goals_for, static_cast<int>(seed % 3));
    EXPECT_EQ(outcome.goals_against, static_cast<int>((seed / 3) % 3));
  }
  EXPECT_EQ(StartedPrograms(state.path()).size(), 1u);
  const pid_t pid = program.pid();
  EXPECT_TRUE(FakeRuns(pid));
}

TEST(GameProgram, EndsItsProgramWhenDestroyed) {
  TempDir state;
  {
    GameProgram program(FakeOptions("ok", state));
    program.Play(Request("1", 0, 5));
    ASSERT_EQ(RunningFakes(state.path()), 1);
  }
  EXPECT_EQ(RunningFakes(state.path()), 0);
}

struct FailureCase {
  std::string mode;
  std::string kind;
  std::string detail;  // a part of the failure's detail
};

class GameProgramFailure : public ::testing::TestWithParam<FailureCase> {};

// Game 0 is played, game 1 fails once in the mode's way: the failure has its class, the
// program's last stderr line, the program is gone, and the next game runs on a new one.
TEST_P(GameProgramFailure, FailsTheGameEndsTheProgramAndStartsANewOneForTheNext) {
  const FailureCase& c = GetParam();
  TempDir state;
  // A short timeout for the hang only: a loaded machine may take seconds to start Python.
  GameProgram program(FakeOptions(c.mode, state, c.mode == "hang" ? 2s : 20s));
  program.Play(Request("7", 0, 11));
  const pid_t first = program.pid();
  try {
    program.Play(Request("8", 1, 12));
    FAIL() << "the game of a misbehaving program succeeded";
  } catch (const GameFailure& e) {
    EXPECT_EQ(e.kind(), c.kind);
    EXPECT_NE(std::string(e.what()).find(c.detail), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fake_game: misbehaving (" + c.mode + ") on request 8"),
              std::string::npos)
        << "the program's last stderr lines belong in the detail: " << e.what();
  }
  EXPECT_EQ(program.pid(), 0);
  EXPECT_FALSE(FakeRuns(first));
  const GameOutcome again = program.Play(Request("8", 1, 12));  // the fake misbehaves once
  EXPECT_EQ(again.goals_for, 0);
  EXPECT_EQ(again.goals_against, 1);
  EXPECT_NE(program.pid(), first);
  EXPECT_EQ(StartedPrograms(state.path()).size(), 2u);
}

INSTANTIATE_TEST_SUITE_P(
    EachWay, GameProgramFailure,
    ::testing::Values(FailureCase{"exit", failure::kProgramExited, "exited with code 3"},
                      FailureCase{"hang", failure::kProgramTimeout, "no answer within 2 s"},
                      FailureCase{"not_json", failure::kProgramNotJson, "\"goals: 2 - 1\""},
                      FailureCase{"wrong_id", failure::kProgramWrongId, "8x"},
                      FailureCase{"negative", failure::kProgramBadGoals, "got -1"},
                      FailureCase{"fraction", failure::kProgramBadGoals, "got 1.5"},
                      FailureCase{"error", failure::kProgramError,
                                  "the fake cannot play this game"}),
    [](const ::testing::TestParamInfo<FailureCase>& param) { return param.param.mode; });

TEST(GameProgram, AProgramThatCannotStartFailsItsGame) {
  GameProgram::Options options;
  options.argv = {"/nonexistent/dca-game-program"};
  GameProgram program(options);
  try {
    program.Play(Request("1", 0, 1));
    FAIL() << "a missing program played a game";
  } catch (const GameFailure& e) {
    EXPECT_EQ(e.kind(), failure::kProgramFailedToStart);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dca-game-program"), std::string::npos);
  }
}

TEST(GameProgram, CancelEndsAGameInProgressAndEveryLaterOne) {
  TempDir state;
  GameProgram program(FakeOptions("hang", state, 60s));
  program.Play(Request("1", 0, 1));
  std::thread canceller([&] {
    std::this_thread::sleep_for(200ms);
    program.Cancel();
  });
  const auto start = std::chrono::steady_clock::now();
  try {
    program.Play(Request("2", 1, 2));
    FAIL() << "a cancelled game ended with an outcome";
  } catch (const GameFailure& e) {
    EXPECT_EQ(e.kind(), failure::kAbandoned);
  }
  canceller.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, 10s);
  EXPECT_EQ(RunningFakes(state.path()), 0);
  EXPECT_THROW(program.Play(Request("3", 0, 3)), GameFailure);
}

ProgramGames TwoOpponents(BatchGames batch) {
  ProgramGames games;
  games.run = "r";
  games.elements = {2, 3, 4};
  games.opponents = {"Alpha", "Beta"};
  games.batch = batch;
  BatchVariant initial;
  initial.name = "initial";
  initial.design = DesignPoint({2, 3, 4});
  BatchVariant strong = initial;
  strong.name = "strong";
  strong.strength = 0.75;
  games.variants = {initial, strong};
  return games;
}

MatchJob Job(int64_t test, int opponent) {
  MatchJob job;
  job.id = 41;
  job.test = test;
  job.opponent = opponent;
  job.game_index = 5;
  job.seed = 123456;
  job.side = Side::kRight;
  job.design = DesignPoint({4, 2, 3});
  return job;
}

TEST(ProgramRequest, SaysEverythingOfTheGame) {
  EXPECT_EQ(ProgramRequest(TwoOpponents(BatchGames::kSearch), Job(3, 1), "41"),
            nlohmann::json::parse(R"({"id": "41", "design": [4, 2, 3], "opponent": "Beta",
              "opponent_index": 1, "seed": 123456, "game": 5, "test": 3, "side": "right"})"));
}

TEST(ProgramRequest, NamesTheVariantOfABatchAndTheTeamOfATournament) {
  const nlohmann::json variant =
      ProgramRequest(TwoOpponents(BatchGames::kEvaluate), Job(1, 0), "41");
  EXPECT_EQ(variant["variant"], "strong");
  EXPECT_EQ(variant["strength"], 0.75);
  EXPECT_EQ(variant["design"], nlohmann::json({4, 2, 3}));
  const nlohmann::json duel =
      ProgramRequest(TwoOpponents(BatchGames::kTournament), Job(1, 0), "41");
  EXPECT_EQ(duel["team"], "Beta");
  EXPECT_EQ(duel["team_index"], 1);
  EXPECT_EQ(duel["opponent"], "Alpha");
  EXPECT_FALSE(duel.contains("design"));
}

TEST(ProgramRequest, RefusesAJobThatIsNotOfTheRun) {
  const ProgramGames games = TwoOpponents(BatchGames::kSearch);
  EXPECT_THROW(ProgramRequest(games, Job(0, 2), "1"), std::invalid_argument);
  MatchJob other = Job(0, 0);
  other.design = DesignPoint({2, 3, 9});
  EXPECT_THROW(ProgramRequest(games, other, "1"), std::invalid_argument);
  EXPECT_THROW(ProgramRequest(TwoOpponents(BatchGames::kEvaluate), Job(2, 0), "1"),
               std::invalid_argument);
  EXPECT_THROW(ProgramRequest(TwoOpponents(BatchGames::kTournament), Job(1, 1), "1"),
               std::invalid_argument);
}

TEST(ProgramRunner, FillsInTheSlotAndTheRunAndSendsTheJobsId) {
  TempDir state;
  // A shell program of one line: its slot and run as the goals, answered to the id it got
  // (braces of the command are doubled: single ones are placeholders).
  ProgramGames games = TwoOpponents(BatchGames::kSearch);
  games.run = "7";
  games.process.command = {
      "sh",
      "-c",
      "while read -r line; do id=$(echo \"$line\" | sed 's/.*\"id\": *\"\\([^\"]*\\)\".*/\\1/'); "
      "echo \"{{\\\"id\\\": \\\"$id\\\", \\\"goals_for\\\": $1, \\\"goals_against\\\": $2}}\"; "
      "done",
      "sh",
      "{slot}",
      "{run}"};
  ProgramRunner runner(std::make_shared<const ProgramGames>(games), 4);
  MatchJob job = Job(0, 0);
  job.design = DesignPoint({2, 3, 4});
  const GameOutcome outcome = runner.Play(job);
  EXPECT_EQ(outcome.goals_for, 4);
  EXPECT_EQ(outcome.goals_against, 7);
  job.id = 0;  // a game without a store's id (in process) is named by its test, opponent, game
  EXPECT_EQ(runner.Play(job).goals_for, 4);
  EXPECT_EQ(ProgramRequest(games, job, "0.0.5")["id"], "0.0.5");
}

}  // namespace
}  // namespace dca
