// Batch evaluation and tournaments (docs/evaluation.md): the evaluate and tournament sections,
// their defaults and effective JSON, and the check that a config can play a round robin.
#include <map>
#include <set>
#include <string>
#include <utility>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/config_sections.h"
#include "common/surrogate.h"

namespace dca {

namespace config_parsing {

namespace {

BatchVariant ParseVariant(const json& value, const std::string& path, const Config& config) {
  const Section variant(value, path, {"name", "design", "surrogate", "rcss"});
  BatchVariant out;
  out.name = ReadName(variant.Get("name", "a string (the variant's name)"), variant.PathOf("name"),
                      "_.+-");
  out.design = config.initial;
  if (const json* design = variant.Find("design")) {
    const std::string design_path = variant.PathOf("design");
    out.design = DesignPoint(ReadElementArray(*design, design_path));
    try {
      out.design.Validate(config.elements);
    } catch (const std::invalid_argument& e) {
      Fail(design_path, std::string("must be a permutation of design.elements (") +
                            ElementList(config.elements) + "): " + e.what());
    }
  }
  if (const json* surrogate = variant.Find("surrogate")) {
    const Section s(*surrogate, variant.PathOf("surrogate"), {"strength"});
    if (const json* strength = s.Find("strength")) {
      out.strength = ReadNumber(*strength, s.PathOf("strength"));
      if (config.evaluation_kind == "surrogate") {
        CheckStrength(*out.strength, SurrogateStrengthRange(config.surrogate),
                      s.PathOf("strength"));
      }
    }
  }
  if (const json* team = variant.Find("rcss")) {
    const std::string team_path = variant.PathOf("rcss");
    if (config.evaluation_kind != "rcss") {
      Fail(team_path, "only allowed when evaluation.kind is \"rcss\"");
    }
    RcssConfig delivery;
    out.team = ParseOptimisedTeam(*team, &delivery, team_path);
    out.design_delivery = delivery.design_delivery;
    for (const auto& [name, opponent] : config.rcss.opponents) {
      if (opponent.name == out.team->name) {
        Fail(KeyPath(team_path, "name"), "team name \"" + out.team->name +
                                             "\" is also the team name of opponent " + name +
                                             "; the two teams of a game need different names");
      }
    }
  }
  return out;
}

}  // namespace

EvaluateConfig ParseEvaluate(const json& value, const Config& config) {
  const Section evaluate(value, "evaluate", {"games", "variants"});
  EvaluateConfig out = EvaluateOrDefault(config);
  out.games = evaluate.IntOr("games", out.games, 2);
  if (const json* variants = evaluate.Find("variants")) {
    const std::string path = evaluate.PathOf("variants");
    const json& array = ArrayAt(*variants, path);
    if (array.empty()) {
      Fail(path, "must hold at least one variant");
    }
    out.variants.clear();
    std::set<std::string> names;
    for (size_t i = 0; i < array.size(); ++i) {
      BatchVariant variant = ParseVariant(array[i], IndexPath(path, i), config);
      if (!names.insert(variant.name).second) {
        Fail(KeyPath(IndexPath(path, i), "name"),
             "variant name \"" + variant.name + "\" appears twice; names must be unique");
      }
      out.variants.push_back(std::move(variant));
    }
  }
  return out;
}

TournamentConfig ParseTournament(const json& value) {
  const Section tournament(value, "tournament", {"games"});
  TournamentConfig out;
  out.games = tournament.IntOr("games", out.games, 2);
  return out;
}

}  // namespace config_parsing

using config_parsing::CommandJson;
using config_parsing::Fail;
using config_parsing::IndexPath;
using config_parsing::json;
using config_parsing::KeyPath;

EvaluateConfig EvaluateOrDefault(const Config& config) {
  if (config.evaluate) {
    return *config.evaluate;
  }
  EvaluateConfig out;
  BatchVariant initial;
  initial.name = "initial";
  initial.design = config.initial;
  out.variants.push_back(std::move(initial));
  return out;
}

nlohmann::json EvaluateJson(const EvaluateConfig& evaluate) {
  json variants = json::array();
  for (const BatchVariant& v : evaluate.variants) {
    json variant = {{"name", v.name}, {"design", v.design.order()}};
    if (v.strength) {
      variant["surrogate"] = {{"strength", *v.strength}};
    }
    if (v.team) {
      json team = CommandJson(v.team->command);
      team["name"] = v.team->name;
      team["design"] = v.design_delivery;
      variant["rcss"] = team;
    }
    variants.push_back(std::move(variant));
  }
  return {{"games", evaluate.games}, {"variants", variants}};
}

nlohmann::json TournamentJson(const TournamentConfig& tournament) {
  return {{"games", tournament.games}};
}

void CheckTournament(const Config& config) {
  if (config.evaluation_kind == "table") {
    Fail("evaluation.kind",
         "a tournament plays games: \"surrogate\", \"rcss\" or \"process\", not \"table\"");
  }
  if (config.opponents.size() < 2) {
    Fail("opponents",
         "a tournament needs at least 2 teams, got " + std::to_string(config.opponents.size()));
  }
  if (config.evaluation_kind == "surrogate") {
    for (size_t i = 0; i < config.opponents.size(); ++i) {
      if (!config.opponents[i].surrogate.strength) {
        Fail(KeyPath(KeyPath(IndexPath("opponents", i), "surrogate"), "strength"),
             "missing; a tournament on the surrogate needs every team's strength");
      }
    }
  }
  if (config.evaluation_kind == "rcss") {
    std::map<std::string, std::string> by_team_name;
    for (const auto& [name, team] : config.rcss.opponents) {
      const auto [it, inserted] = by_team_name.emplace(team.name, name);
      if (!inserted) {
        Fail(KeyPath(KeyPath("rcss.opponents", name), "name"),
             "team name \"" + team.name + "\" is also the team name of opponent " + it->second +
                 "; in a tournament they meet, and the two teams of a game need different names");
      }
    }
  }
}

}  // namespace dca
