// Random surrogate landscapes for the search-efficiency benchmark: each is a whole dca config
// (validated by ParseConfig, so its goal lines stay valid binomial means) with its truth: the
// initial design point's, and the optimum's by exhaustive search.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "common/design_point.h"
#include "common/surrogate.h"

namespace dca::bench {

struct LandscapeOptions {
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

// Landscape `index` of the run with `seed`: the same numbers on every machine. Draws again
// (deterministically) until the initial design point is not already optimal.
Landscape DrawLandscape(uint64_t seed, int index, const LandscapeOptions& options);

// A config like `landscape.document` with `search` merged over its search section; throws
// ConfigError when ParseConfig rejects the result.
Config Variant(const Landscape& landscape, const nlohmann::json& search);

}  // namespace dca::bench
