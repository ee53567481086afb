// The search section: phase1, phase2 (the annealing), sequential early stopping and the game
// budget.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca::config_parsing {

namespace {

Phase1Config ParsePhase1(const json& value) {
  const Section phase1(value, "search.phase1", {"initial_games", "games", "threshold_se"});
  Phase1Config out;
  out.initial_games = phase1.IntOr("initial_games", 2000, 2);
  out.games = phase1.IntOr("games", 1000, 2);
  out.threshold_se = phase1.NumberOr("threshold_se", 1.0, Sign::kNonNegative);
  return out;
}

// A near-zero last temperature would make exp(-delta / T) underflow to a silent "reject all",
// so a difference that is only rounding (0.1 - 10 * 0.01) counts as zero.
void CheckLastTemperature(const Phase2Config& phase2, const std::string& path) {
  if (phase2.tests < 1) {
    return;
  }
  double last = phase2.t_start - (phase2.tests - 1) * phase2.t_step;
  if (std::abs(last) <= 1e-9 * phase2.t_start) {
    last = 0.0;
  }
  if (last <= 0.0) {
    Fail(path, "with t_start " + FormatNumber(phase2.t_start) + " and " +
                   std::to_string(phase2.tests) + " tests the last temperature would be " +
                   FormatNumber(last) + "; must stay > 0");
  }
}

int ParseMaxShift(const Section& phase2, int n) {
  const json* value = phase2.Find("max_shift_at_start");
  const int largest = n - 1;
  if (value == nullptr) {
    return largest;
  }
  const std::string path = phase2.PathOf("max_shift_at_start");
  const int shift = ReadInt(*value, path, std::numeric_limits<int>::min());
  if (shift < 0 || shift > largest) {
    Fail(path, "must be 0 (meaning n - 1 = " + std::to_string(largest) + ") or between 1 and " +
                   std::to_string(largest) + ", got " + std::to_string(shift));
  }
  return shift == 0 ? largest : shift;
}

// A sequential search's decisions are cheap, so by default its annealing runs three times the
// paper's tests over the same temperatures (the search benchmark's best, docs/benchmarks.md).
constexpr int kSequentialPhase2Tests = 30;

Phase2Config ParsePhase2(const json& value, int n, bool sequential) {
  const Section phase2(
      value, "search.phase2",
      {"enabled", "reevaluate_games", "games", "tests", "t_start", "t_step", "max_shift_at_start"});
  Phase2Config out;
  out.enabled = phase2.BoolOr("enabled", true);
  out.reevaluate_games = phase2.IntOr("reevaluate_games", 16000, 2);
  out.games = phase2.IntOr("games", 16000, 2);
  const bool stretched = sequential && !phase2.Find("tests") && !phase2.Find("t_step");
  out.tests = phase2.IntOr("tests", stretched ? kSequentialPhase2Tests : 10, 0);
  out.t_start = phase2.NumberOr("t_start", 0.10, Sign::kPositive);
  out.t_step =
      phase2.NumberOr("t_step", stretched ? out.t_start / out.tests : 0.01, Sign::kPositive);
  out.max_shift_at_start = ParseMaxShift(phase2, n);
  CheckLastTemperature(out, phase2.PathOf("t_step"));
  return out;
}

double ErrorRateOr(const Section& section, std::string_view key, double fallback) {
  const double rate = section.NumberOr(key, fallback, Sign::kPositive);
  if (rate >= 0.5) {
    Fail(section.PathOf(key), "expected an error rate in (0, 0.5), got " + FormatNumber(rate));
  }
  return rate;
}

SequentialConfig ParseSequential(const json& value) {
  const Section sequential(value, "search.sequential",
                           {"enabled", "first_stage", "stage", "alpha", "beta", "indifference"});
  SequentialConfig out;
  out.enabled = sequential.BoolOr("enabled", false);
  // Ten games per opponent at least: the plug-in variance of fewer is too rough to stop on.
  out.first_stage = sequential.IntOr("first_stage", out.first_stage, 10);
  out.stage = sequential.IntOr("stage", out.stage, 1);
  out.test.alpha = ErrorRateOr(sequential, "alpha", out.test.alpha);
  out.test.beta = ErrorRateOr(sequential, "beta", out.test.beta);
  out.test.indifference =
      sequential.NumberOr("indifference", out.test.indifference, Sign::kPositive);
  return out;
}

BudgetConfig ParseBudget(const json& value) {
  const Section budget(value, "search.budget", {"games"});
  BudgetConfig out;
  out.games = ReadInteger(budget.Get("games", "the most games the run may play"),
                          budget.PathOf("games"), 1, int64_t{1} << 50);
  return out;
}

ModelConfig ParseModel(const json& value) {
  const Section model(value, "search.model", {"enabled"});
  ModelConfig out;
  out.enabled = model.BoolOr("enabled", false);
  return out;
}

}  // namespace

void ParseSearch(const json& value, Config* config) {
  const Section search(value, "search", {"phase1", "phase2", "sequential", "budget", "model"});
  const json empty = json::object();
  const json* phase1 = search.Find("phase1");
  const json* phase2 = search.Find("phase2");
  const json* sequential = search.Find("sequential");
  config->phase1 = ParsePhase1(phase1 ? *phase1 : empty);
  config->sequential = ParseSequential(sequential ? *sequential : empty);
  config->phase2 = ParsePhase2(phase2 ? *phase2 : empty, static_cast<int>(config->elements.size()),
                               config->sequential.enabled);
  if (const json* budget = search.Find("budget")) {
    config->budget = ParseBudget(*budget);
    if (!config->sequential.enabled) {
      Fail("search.budget.games",
           "needs search.sequential.enabled: the paper-faithful search plays fixed game counts");
    }
  }
  if (const json* model = search.Find("model")) {
    config->model = ParseModel(*model);
    if (config->model.enabled && config->budget.games <= 0) {
      Fail("search.model.enabled",
           "needs search.budget.games (and search.sequential.enabled): the model spends what "
           "is left of a budget");
    }
  }
  if (config->sequential.enabled && config->evaluation_kind == "table") {
    Fail("search.sequential.enabled",
         "needs the score of every game; evaluation.kind \"table\" has only each test's summary");
  }
}

}  // namespace dca::config_parsing
