// Evaluation kind "table": answers each design point from recorded results, a JSON file in the
// shape of the paper's tables (configs/paper_tables.json). Replays published or recorded runs
// through the search.
#pragma once

#include <filesystem>
#include <map>
#include <vector>

#include "master/evaluation/evaluator.h"

namespace dca {

class TableEvaluator : public Evaluator {
 public:
  // Reads every entry of "tests", "phase1.tests" and "phase2.tests" (each with assignment,
  // goal_diff, std_error, games, optional points). Throws std::runtime_error naming the file
  // and entry on a malformed one.
  explicit TableEvaluator(const std::filesystem::path& file);

  // The entry of the design point whose game count is nearest the request (a re-evaluation
  // with 16000 games gets the 16000-game entry). Throws std::runtime_error naming the design
  // point if the table lacks it.
  Evaluation Evaluate(const EvaluationRequest& request) override;

 private:
  std::filesystem::path file_;
  std::map<std::vector<Element>, std::vector<Fitness>> entries_;
};

}  // namespace dca
