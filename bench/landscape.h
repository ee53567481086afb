// Random landscapes for the search-efficiency benchmark: each is a whole dca config (validated
// by ParseConfig) with what plays its games and knows its truth: the built-in surrogate, or a
// game program of the process kind (bench/programs/landscape_game.cpp) for the families the
// surrogate's formula cannot express. The optimum is found by exhaustive search.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/design_point.h"
#include "common/match.h"

namespace dca::bench {

// Kinds of landscape, each reported on its own: the search must do well on all of them.
enum class Family {
  kMixed,          // couplings of either sign at one of four scales, 1-3 opponents
  kNeighbours,     // strong couplings between neighbouring roles of a formation
  kGroups,         // couplings of one sign inside groups of 3-4 roles, 2-3 opponents
  kDeceptive,      // sorting the roles by weight is wrong: strong roles crowd each other out
  kOneOpponent,    // the mixed couplings against a single opponent
  kManyOpponents,  // the mixed couplings against 5-8 opponents
  kLowScoring,     // goal rates of real short games: most games end 0-0 or 1-0
  // From a game program, outside an additive or pairwise model's class:
  kTriples,      // couplings of three roles that pay only when all three are strong
  kSaturating,   // goals saturate in the attacking and defending strengths
  kWeakestLine,  // the team is as strong as its weakest line of a 4-3-3
  // Opponents that beat each other in a cycle, each beaten by another line of the team, and a
  // round robin among them (the program answers tournament requests): dca-bench-weights.
  kIntransitive,
};

struct FamilyInfo {
  Family family;
  const char* key;            // --families name
  const char* description;    // one line for the report
  bool from_program = false;  // games and truth from dca-bench-landscape-game
};
// Every family, kMixed (the benchmark's original landscapes) first.
const std::vector<FamilyInfo>& Families();
// The family named `key`; throws std::invalid_argument naming the known ones.
Family FamilyOf(const std::string& key);
const char* KeyOf(Family family);
// Whether the family's games and truth come from dca-bench-landscape-game.
bool FromProgram(Family family);

struct LandscapeOptions {
  Family family = Family::kMixed;
  int elements = 10;  // design elements 2..elements+1 (the paper's 2..11 at 10)
  // The search section every landscape gets: the paper-faithful one unless told otherwise.
  nlohmann::json search;
  // dca-bench-landscape-game, for the families from a program.
  std::string program;
};

// The paper's search section (configs/demo.json): 2,000 + 1,000 games per phase-1 test,
// 16,000 per phase-2 test, 10 annealing tests from T = 0.1 down by 0.01.
nlohmann::json PaperSearch();

// What plays a landscape's games and knows its truth. Used from one thread at a time.
class LandscapeGames {
 public:
  virtual ~LandscapeGames() = default;
  virtual MatchRunner& runner() = 0;
  // The exact expected weighted goal difference against the pool: what the search maximises.
  virtual double Truth(const DesignPoint& design) = 0;
  // The exact expected goal difference against each opponent (the program families).
  virtual std::vector<double> TruthByOpponent(const DesignPoint& design) = 0;
  // A request of the benchmark's protocol to the landscape program (docs/evaluation.md
  // "Landscapes for the search benchmark"); the surrogate's landscapes have none and throw
  // std::logic_error.
  virtual nlohmann::json Ask(const nlohmann::json& request) = 0;
};

struct Landscape {
  int index = 0;
  nlohmann::json document;  // the config as JSON: what variants of the search are made from
  Config config;
  std::shared_ptr<LandscapeGames> games;  // copies share it, as they share its one program
  DesignPoint optimum;
  double truth_initial = 0.0;
  double truth_optimum = 0.0;
  // Share of the possible improvement reached by sorting roles by their weight alone: 1 on an
  // additive landscape, far from it when the couplings dominate. Surrogate families only.
  double additive_share = 0.0;
  double max_coupling_ratio = 0.0;  // largest |coupling| / mean role weight (surrogate)
  int interactions = 0;
  // The program's answer to "describe" (the program families; null for the surrogate's).
  nlohmann::json description;

  MatchRunner& runner() const { return games->runner(); }
  double Truth(const DesignPoint& design) const { return games->Truth(design); }
  // (truth(design) - truth(initial)) / (truth(optimum) - truth(initial)).
  double ShareOf(const DesignPoint& design) const;
};

// Landscape `index` of `options.family` from `seed`: the same numbers on every machine (kMixed
// draws exactly the landscapes it drew before there were families). Draws again
// (deterministically) until the initial design point is not already optimal. A family from a
// program starts options.program, which draws the landscape from (seed, index) and describes
// it; throws std::runtime_error if it cannot.
Landscape DrawLandscape(uint64_t seed, int index, const LandscapeOptions& options);

// A config like `landscape.document` with `search` merged over its search section; throws
// ConfigError when ParseConfig rejects the result.
Config Variant(const Landscape& landscape, const nlohmann::json& search);

}  // namespace dca::bench
