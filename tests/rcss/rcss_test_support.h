// Shared by the rcss runner's tests: a config that plays against the fakes, a scratch
// directory, and the process-table check that nothing of a game survived it.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace dca::testing {

// A value no other test process uses, for DCA_TEST_TAG.
std::string UniqueTag();

// An experiment config of evaluation.kind "rcss": fake_rcssserver and two fake_teams, the
// optimised team "Optimised" and the opponent "Opp" (opponent 0), fast short games, work,
// lock and log directories under `dir`, and DCA_TEST_TAG=`tag` in every command's environment.
nlohmann::json FakeRcssConfig(const std::string& dir, const std::string& tag);

// Processes whose environment holds DCA_TEST_TAG=`tag`, zombies included, as "pid (name)".
std::vector<std::string> ProcessesTagged(const std::string& tag);

// The score fake_rcssserver plays for a seed when FAKE_RCSS_SCORE is not set.
int FakeLeftGoals(uint64_t seed);
int FakeRightGoals(uint64_t seed);

}  // namespace dca::testing
