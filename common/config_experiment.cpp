// The sections that say what a run optimises, against whom and how it is judged: run, design,
// evaluation and opponents.
#include <algorithm>
#include <filesystem>
#include <set>
#include <string>
#include <string_view>
#include <utility>

#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca::config_parsing {

namespace {

GoalLine ParseGoalLine(const json& value, const std::string& path) {
  const json& array = ArrayAt(value, path);
  if (array.size() != 2) {
    Fail(path, "expected two numbers [at_weakest, at_strongest], got " +
                   std::to_string(array.size()) + " values");
  }
  return {ReadNumber(array[0], IndexPath(path, 0)), ReadNumber(array[1], IndexPath(path, 1))};
}

SurrogateOpponent ParseOpponentSurrogate(const json& value, const std::string& path) {
  const Section surrogate(value, path, {"goals_for", "goals_against", "strength"});
  constexpr std::string_view kLine = "two numbers [at_weakest, at_strongest]";
  SurrogateOpponent out;
  out.goals_for = ParseGoalLine(surrogate.Get("goals_for", kLine), surrogate.PathOf("goals_for"));
  out.goals_against =
      ParseGoalLine(surrogate.Get("goals_against", kLine), surrogate.PathOf("goals_against"));
  if (const json* strength = surrogate.Find("strength")) {
    out.strength = ReadNumber(*strength, surrogate.PathOf("strength"));
  }
  return out;
}

OpponentConfig ParseOpponent(const json& value, const std::string& path, bool needs_surrogate) {
  const Section opponent(value, path, {"name", "weight", "surrogate"});
  OpponentConfig out;
  out.name = ReadName(opponent.Get("name", "a string (the opponent's name)"),
                      opponent.PathOf("name"), "_.+-");
  out.weight = opponent.NumberOr("weight", 1.0, Sign::kNonNegative);
  if (const json* surrogate = opponent.Find("surrogate")) {
    out.surrogate = ParseOpponentSurrogate(*surrogate, opponent.PathOf("surrogate"));
  } else if (needs_surrogate) {
    Fail(opponent.PathOf("surrogate"),
         "missing; expected {\"goals_for\": [a, b], \"goals_against\": [a, b]} (required when "
         "evaluation.kind is \"surrogate\")");
  }
  return out;
}

}  // namespace

void ParseRun(const json& value, Config* config) {
  const Section run(value, "run", {"name", "seed"});
  config->name = ReadName(run.Get("name", "a string (the run's name)"), run.PathOf("name"), "_.-");
  const json* seed = run.Find("seed");
  config->seed = seed ? ReadUnsigned64(*seed, run.PathOf("seed")) : 1;
}

void ParseDesign(const json& value, Config* config) {
  const Section design(value, "design", {"elements", "initial"});
  config->elements = kPaperElements;
  if (const json* elements = design.Find("elements")) {
    const std::string path = design.PathOf("elements");
    config->elements = ReadElementArray(*elements, path);
    std::set<Element> seen;
    for (size_t i = 0; i < config->elements.size(); ++i) {
      if (!seen.insert(config->elements[i]).second) {
        Fail(IndexPath(path, i),
             "element " + std::to_string(config->elements[i]) + " appears twice; must be distinct");
      }
    }
    if (config->elements.size() < 2) {
      Fail(path, "must hold at least 2 elements, got " + std::to_string(config->elements.size()));
    }
  }

  const std::string path = design.PathOf("initial");
  const json& initial = design.Get("initial", "an array of integers (a permutation of elements)");
  config->initial = DesignPoint(ReadElementArray(initial, path));
  try {
    config->initial.Validate(config->elements);
  } catch (const std::invalid_argument& e) {
    Fail(path, std::string("must be a permutation of design.elements (") +
                   ElementList(config->elements) + "): " + e.what());
  }
}

std::string ParseEvaluation(const json& value, const std::filesystem::path& base_dir,
                            Config* config) {
  const Section evaluation(value, "evaluation",
                           {"kind", "table", "alternate_sides", "common_random_numbers"});
  const std::string kind_path = evaluation.PathOf("kind");
  config->evaluation_kind = ReadString(
      evaluation.Get("kind", "\"surrogate\", \"table\", \"rcss\" or \"process\""), kind_path);
  if (config->evaluation_kind != "surrogate" && config->evaluation_kind != "table" &&
      config->evaluation_kind != "rcss" && config->evaluation_kind != "process") {
    Fail(kind_path, "expected \"surrogate\", \"table\", \"rcss\" or \"process\", got \"" +
                        config->evaluation_kind + "\"");
  }
  config->alternate_sides = evaluation.BoolOr("alternate_sides", true);
  config->common_random_numbers = evaluation.BoolOr("common_random_numbers", true);

  const std::string table_path = evaluation.PathOf("table");
  const json* table = evaluation.Find("table");
  if (config->evaluation_kind != "table") {
    if (table != nullptr) {
      Fail(table_path, "only allowed when evaluation.kind is \"table\"");
    }
    return "";
  }
  if (table == nullptr) {
    Fail(table_path, "missing; expected a file name (required when evaluation.kind is \"table\")");
  }
  const std::string written = ReadString(*table, table_path);
  if (written.empty()) {
    Fail(table_path, "expected a file name, got an empty string");
  }
  const std::filesystem::path resolved =
      std::filesystem::absolute(base_dir / std::filesystem::path(written)).lexically_normal();
  std::error_code error;
  if (!std::filesystem::is_regular_file(resolved, error)) {
    Fail(table_path, "file " + resolved.string() + " does not exist or is not a regular file");
  }
  config->table_file = resolved;
  return written;
}

void ParseOpponents(const json& value, Config* config) {
  const std::string path = "opponents";
  const json& array = ArrayAt(value, path);
  if (array.empty()) {
    Fail(path, "must hold at least one opponent");
  }
  const bool needs_surrogate = config->evaluation_kind == "surrogate";
  std::set<std::string> names;
  for (size_t i = 0; i < array.size(); ++i) {
    const std::string item_path = IndexPath(path, i);
    OpponentConfig opponent = ParseOpponent(array[i], item_path, needs_surrogate);
    if (!names.insert(opponent.name).second) {
      Fail(KeyPath(item_path, "name"),
           "opponent name \"" + opponent.name + "\" appears twice; names must be unique");
    }
    config->opponents.push_back(std::move(opponent));
  }
  const bool any_positive = std::any_of(config->opponents.begin(), config->opponents.end(),
                                        [](const OpponentConfig& o) { return o.weight > 0.0; });
  if (!any_positive) {
    Fail(path, "at least one opponent needs a weight > 0 (the fitness is a weighted mean)");
  }
}

FitnessConfig ParseFitness(const json& value, const std::filesystem::path& base_dir,
                           const Config& config) {
  const Section fitness(value, "fitness", {"weights", "tournament"});
  FitnessConfig out;
  const std::string weights_path = fitness.PathOf("weights");
  if (const json* weights = fitness.Find("weights")) {
    out.weights = ReadString(*weights, weights_path);
  }
  if (out.weights != "opponents" && !out.dynamic_nash()) {
    Fail(weights_path, "expected \"opponents\" or \"dynamic-nash\", got \"" + out.weights + "\"");
  }
  const std::string tournament_path = fitness.PathOf("tournament");
  const json* tournament = fitness.Find("tournament");
  if (!out.dynamic_nash()) {
    if (tournament != nullptr) {
      Fail(tournament_path, "only allowed when fitness.weights is \"dynamic-nash\"");
    }
    return out;
  }
  if (config.evaluation_kind == "table") {
    Fail(weights_path,
         "\"dynamic-nash\" re-scores tests from their games, and evaluation.kind \"table\" has "
         "none; use \"opponents\"");
  }
  if (config.opponents.size() < 2) {
    Fail(weights_path, "\"dynamic-nash\" weighs a pool of at least 2 opponents, got " +
                           std::to_string(config.opponents.size()));
  }
  if (!config.sequential.enabled) {
    Fail(weights_path,
         "\"dynamic-nash\" needs search.sequential.enabled: a fixed-sample search answers with "
         "the highest fitness, which later weights would change after the fact, while "
         "sequential decisions mark the best they settle");
  }
  // The effective config keeps every weight at its default 1, so only another value is refused.
  for (size_t i = 0; i < config.opponents.size(); ++i) {
    if (config.opponents[i].weight != 1.0) {
      Fail(KeyPath(IndexPath("opponents", i), "weight"),
           "has no effect with fitness.weights \"dynamic-nash\", which solves the weights; "
           "leave it out");
    }
  }
  if (tournament == nullptr) {
    Fail(tournament_path,
         "missing; expected the file of the opponents' round robin (a `dca-master tournament` "
         "database, or its `table --format json`)");
  }
  // Resolved but not opened: a worker parses the master's config where the file is not, and
  // the master reads it (LoadTournamentPayoff) before a run starts.
  out.tournament_as_written = ReadString(*tournament, tournament_path);
  if (out.tournament_as_written.empty()) {
    Fail(tournament_path, "expected a file name, got an empty string");
  }
  out.tournament =
      std::filesystem::absolute(base_dir / std::filesystem::path(out.tournament_as_written))
          .lexically_normal();
  return out;
}

}  // namespace dca::config_parsing
