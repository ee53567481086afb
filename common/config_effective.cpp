// The effective configuration: rebuilt from the parsed values rather than copied from the
// input, so that 1 and 1.0, or an omitted key and its default, give the same JSON (and hash).
#include <string>
#include <vector>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca::config_parsing {

namespace {

json GoalLineJson(const GoalLine& line) {
  return json::array({line.at_weakest, line.at_strongest});
}

json OpponentsJson(const std::vector<OpponentConfig>& opponents) {
  json out = json::array();
  for (const OpponentConfig& o : opponents) {
    json surrogate = {{"goals_for", GoalLineJson(o.surrogate.goals_for)},
                      {"goals_against", GoalLineJson(o.surrogate.goals_against)}};
    if (o.surrogate.strength) {  // only when given: older effective configs stay as they were
      surrogate["strength"] = *o.surrogate.strength;
    }
    out.push_back({{"name", o.name}, {"weight", o.weight}, {"surrogate", surrogate}});
  }
  return out;
}

json SurrogateJson(const SurrogateConfig& surrogate) {
  json weights = json::object();
  for (const auto& [element, weight] : surrogate.role_weights) {
    weights[std::to_string(element)] = weight;
  }
  json interactions = json::array();
  for (const Interaction& i : surrogate.interactions) {
    interactions.push_back({{"a", i.a}, {"b", i.b}, {"weight", i.weight}});
  }
  return {{"player_types", surrogate.player_types},
          {"chances", surrogate.chances},
          {"role_weights", weights},
          {"interactions", interactions},
          {"game_seconds", surrogate.game_seconds}};
}

json SearchJson(const Phase1Config& phase1, const Phase2Config& phase2,
                const SequentialConfig& sequential, const BudgetConfig& budget,
                const ModelConfig& model) {
  json out = {{"phase1",
               {{"initial_games", phase1.initial_games},
                {"games", phase1.games},
                {"threshold_se", phase1.threshold_se}}},
              {"phase2",
               {{"enabled", phase2.enabled},
                {"reevaluate_games", phase2.reevaluate_games},
                {"games", phase2.games},
                {"tests", phase2.tests},
                {"t_start", phase2.t_start},
                {"t_step", phase2.t_step},
                {"max_shift_at_start", phase2.max_shift_at_start}}}};
  // Only sequential runs have the section, so paper-faithful runs keep the hash they had.
  if (sequential.enabled) {
    out["sequential"] = {{"enabled", true},
                         {"first_stage", sequential.first_stage},
                         {"stage", sequential.stage},
                         {"alpha", sequential.test.alpha},
                         {"beta", sequential.test.beta},
                         {"indifference", sequential.test.indifference}};
  }
  if (budget.games > 0) {  // likewise: only budgeted runs have it
    out["budget"] = {{"games", budget.games}};
  }
  if (model.enabled) {  // likewise
    out["model"] = {{"enabled", true}};
  }
  return out;
}

}  // namespace

json EffectiveJson(const Config& config, const std::string& table_as_written) {
  json evaluation = {{"kind", config.evaluation_kind}, {"alternate_sides", config.alternate_sides}};
  if (config.evaluation_kind == "table") {
    evaluation["table"] = table_as_written;
  }
  if (!config.common_random_numbers) {  // likewise: only the non-default is written
    evaluation["common_random_numbers"] = false;
  }
  json out = {{"run", {{"name", config.name}, {"seed", config.seed}}},
              {"design", {{"elements", config.elements}, {"initial", config.initial.order()}}},
              {"opponents", OpponentsJson(config.opponents)},
              {"evaluation", evaluation},
              {"surrogate", SurrogateJson(config.surrogate)},
              {"search", SearchJson(config.phase1, config.phase2, config.sequential, config.budget,
                                    config.model)},
              {"transport",
               {{"heartbeat_ms", config.transport.heartbeat_ms},
                {"liveness", config.transport.liveness},
                {"max_attempts", config.transport.max_attempts},
                {"allow_failed_games", config.transport.allow_failed_games},
                {"quarantine_after", config.transport.quarantine_after}}},
              {"store", {{"synchronous", config.store.synchronous}}},
              {"logging", {{"level", config.log_level}}}};
  // Likewise: runs weighed by the opponents' own weights have none.
  if (config.fitness.dynamic_nash()) {
    out["fitness"] = {{"weights", config.fitness.weights},
                      {"tournament", config.fitness.tournament_as_written}};
  }
  // Only real-game runs have the section, so the effective config (and the hash) of every
  // other run stays what it was before rcss existed.
  if (config.evaluation_kind == "rcss") {
    out["rcss"] = RcssJson(config.rcss);
  }
  if (config.evaluation_kind == "process") {
    out["process"] = ProcessJson(config.process);
  }
  // Likewise the batch sections, present only when the config has them.
  if (config.evaluate) {
    out["evaluate"] = EvaluateJson(*config.evaluate);
  }
  if (config.tournament) {
    out["tournament"] = TournamentJson(*config.tournament);
  }
  return out;
}

}  // namespace dca::config_parsing
