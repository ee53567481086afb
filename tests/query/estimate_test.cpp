// What `status` says is left of a phase: exact in phase 2, an upper bound in phase 1.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "master/query/status.h"
#include "tests/query/fixture.h"

namespace dca {
namespace {

// The fixture config: elements 4 2 3 (n = 3), three opponents; phase 1 plays 2 games per
// opponent (initial_games 2 too), phase 2 re-evaluates with 4 and anneals two tests of 2.
const nlohmann::json& Config() {
  static const nlohmann::json config = testing::FixtureConfig().effective;
  return config;
}

TestRecord Record(int index, int phase, const std::string& note, bool annealing = false) {
  TestRecord test;
  test.index = index;
  test.phase = phase;
  test.note = note;
  if (annealing) {
    test.temperature = 0.1;
  }
  return test;
}

CurrentTest Playing(int64_t test, int phase, int64_t done, int64_t asked, int64_t failed = 0) {
  CurrentTest current;
  current.test = test;
  current.phase = phase;
  current.games_done = done;
  current.games_asked = asked;
  current.games_failed = failed;
  return current;
}

void ExpectEstimate(const std::optional<PhaseEstimate>& estimate, int phase, bool at_most,
                    int64_t tests, int64_t games) {
  ASSERT_TRUE(estimate.has_value());
  EXPECT_EQ(estimate->phase, phase);
  EXPECT_EQ(estimate->at_most, at_most);
  EXPECT_EQ(estimate->tests, tests);
  EXPECT_EQ(estimate->games, games);
  EXPECT_FALSE(estimate->seconds.has_value());  // the caller times them
}

TEST(EstimatePhaseTest, PhaseOneBeforeAnythingIsStored) {
  // The initial test and three scans of at most two new design points: 7 tests.
  ExpectEstimate(EstimatePhase(Config(), {}, std::nullopt, 0), 1, true, 7, 6 + 6 * 6);
  ExpectEstimate(EstimatePhase(Config(), {}, Playing(0, 1, 2, 6), 1), 1, true, 7, 4 + 6 * 6);
}

TEST(EstimatePhaseTest, PhaseOneCountsTheScansLeftFromTheLastNote) {
  const std::vector<TestRecord> initial = {Record(0, 1, "initial design point")};
  ExpectEstimate(EstimatePhase(Config(), initial, std::nullopt, 1), 1, true, 6, 36);

  // Element 4 (first of 4 2 3) was tried at rank 2: rank 3 of its scan, then two scans left.
  const std::vector<TestRecord> two = {Record(0, 1, "initial design point"),
                                       Record(1, 1, "insert 4 at rank 2")};
  ExpectEstimate(EstimatePhase(Config(), two, std::nullopt, 1), 1, true, 5, 30);
  // The test being played is one of them; its failed games will not be played.
  ExpectEstimate(EstimatePhase(Config(), two, Playing(2, 1, 3, 6, 1), 1), 1, true, 5, 2 + 24);
  // A current test that is stored already is no longer open.
  CurrentTest stored = Playing(1, 1, 6, 6);
  stored.stored = true;
  ExpectEstimate(EstimatePhase(Config(), two, stored, 1), 1, true, 5, 30);

  // The last scan (element 3) at its last rank: nothing left but the test being played.
  std::vector<TestRecord> last = two;
  last.push_back(Record(2, 1, "insert 3 at rank 3"));
  ExpectEstimate(EstimatePhase(Config(), last, std::nullopt, 1), 1, true, 0, 0);
  ExpectEstimate(EstimatePhase(Config(), last, Playing(3, 1, 5, 6), 1), 1, true, 1, 1);
}

TEST(EstimatePhaseTest, PhaseOneWithoutReadableNotesFallsBackToTheWorstCase) {
  const std::vector<TestRecord> tests = {Record(0, 1, "initial design point"), Record(1, 1, "?"),
                                         Record(2, 1, "?")};
  // 1 + n(n - 1) = 7 tests at most, 3 of them stored.
  ExpectEstimate(EstimatePhase(Config(), tests, std::nullopt, 1), 1, true, 4, 24);
}

TEST(EstimatePhaseTest, PhaseTwoKnowsItsTests) {
  const std::vector<TestRecord> phase1 = {Record(0, 1, "initial design point"),
                                          Record(1, 1, "insert 4 at rank 2")};
  // The re-evaluation (4 games per opponent) under way, then two annealing tests.
  ExpectEstimate(EstimatePhase(Config(), phase1, Playing(2, 2, 4, 12), 2), 2, false, 3, 8 + 2 * 6);
  std::vector<TestRecord> tests = phase1;
  tests.push_back(Record(2, 2, "re-evaluation of test 1"));
  ExpectEstimate(EstimatePhase(Config(), tests, std::nullopt, 2), 2, false, 2, 12);
  ExpectEstimate(EstimatePhase(Config(), tests, Playing(3, 2, 1, 6), 2), 2, false, 2, 5 + 6);
  tests.push_back(Record(3, 2, "insert 3 at rank 2", true));
  ExpectEstimate(EstimatePhase(Config(), tests, Playing(4, 2, 2, 6), 2), 2, false, 1, 4);
  tests.push_back(Record(4, 2, "insert 2 at rank 3", true));
  ExpectEstimate(EstimatePhase(Config(), tests, std::nullopt, 2), 2, false, 0, 0);
}

TEST(EstimatePhaseTest, NeedsAConfig) {
  EXPECT_FALSE(EstimatePhase(nlohmann::json::object(), {}, std::nullopt, 1).has_value());
  nlohmann::json no_phase2 = Config();
  no_phase2["search"].erase("phase2");
  EXPECT_FALSE(EstimatePhase(no_phase2, {}, std::nullopt, 2).has_value());
  EXPECT_TRUE(EstimatePhase(no_phase2, {}, std::nullopt, 1).has_value());
}

}  // namespace
}  // namespace dca
