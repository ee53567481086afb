// Random surrogate landscapes for the search-efficiency benchmark: each is a whole dca config
// (validated by ParseConfig, so its goal lines stay valid binomial means) with its truth: the
// initial design point's, and the optimum's by exhaustive search.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/design_point.h"
#include "common/surrogate.h"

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
};

struct FamilyInfo {
  Family family;
  const char* key;          // --families name
  const char* description;  // one line for the report
};
// Every family, kMixed (the benchmark's original landscapes) first.
const std::vector<FamilyInfo>& Families();
// The family named `key`; throws std::invalid_argument naming the known ones.
Family FamilyOf(const std::string& key);
const char* KeyOf(Family family);

struct LandscapeOptions {
  Family family = Family::kMixed;
  int elements = 10;  // design elements 2..elements+1 (the paper's 2..11 at 10)
  // The search section every landscape gets: the paper-faithful one unless told otherwise.
  nlohmann::json search;
};

// The paper's search section (configs/demo.json): 2,000 + 1,000 games per phase-1 test,
// 16,000 per phase-2 test, 10 annealing tests from T = 0.1 down by 0.01.
nlohmann::json PaperSearch();

struct Landscape {
  int index = 0;
  nlohmann::json document;  // the config as JSON: what variants of the search are made from
  Config config;
  SurrogateModel model;
  DesignPoint optimum;
  double truth_initial = 0.0;
  double truth_optimum = 0.0;
  // Share of the possible improvement reached by sorting roles by their weight alone: 1 on an
  // additive landscape, far from it when the couplings dominate.
  double additive_share = 0.0;
  double max_coupling_ratio = 0.0;  // largest |coupling| / mean role weight
  int interactions = 0;

  // (truth(design) - truth(initial)) / (truth(optimum) - truth(initial)).
  double ShareOf(const DesignPoint& design) const;
};

// Landscape `index` of `options.family` from `seed`: the same numbers on every machine (kMixed
// draws exactly the landscapes it drew before there were families). Draws again
// (deterministically) until the initial design point is not already optimal.
Landscape DrawLandscape(uint64_t seed, int index, const LandscapeOptions& options);

// A config like `landscape.document` with `search` merged over its search section; throws
// ConfigError when ParseConfig rejects the result.
Config Variant(const Landscape& landscape, const nlohmann::json& search);

}  // namespace dca::bench
