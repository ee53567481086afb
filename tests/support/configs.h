// Configs the tests share: header-only, for targets that link nlohmann_json.
#pragma once

#include <nlohmann/json.hpp>

namespace dca::testing {

// A search section with few games (phase 1: 40 then 20 per test; phase 2: three tests of 40),
// so that a run of the demo's landscape takes seconds.
inline nlohmann::json SmallSearch() {
  return {{"phase1", {{"initial_games", 40}, {"games", 20}}},
          {"phase2",
           {{"reevaluate_games", 40},
            {"games", 40},
            {"tests", 3},
            {"t_start", 0.1},
            {"t_step", 0.03}}}};
}

}  // namespace dca::testing
