// The surrogate section, and the checks that keep the opponents' goal lines and the teams'
// strengths valid for the model it describes.
#include <algorithm>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "common/config_fields.h"
#include "common/config_sections.h"
#include "common/surrogate.h"

namespace dca::config_parsing {

namespace {

// Keys of role_weights are element numbers spelt exactly as std::to_string prints them, so
// that "02" or " 2" cannot sneak in as a second weight for element 2.
std::map<Element, double> ParseRoleWeights(const json& value, const std::string& path,
                                           const std::vector<Element>& elements) {
  if (!value.is_object()) {
    FailType(path, "an object {\"<element>\": weight, ...}", value);
  }
  std::map<std::string, Element> by_key;
  for (Element e : elements) {
    by_key[std::to_string(e)] = e;
  }
  std::map<Element, double> weights;
  for (const auto& item : value.items()) {
    auto it = by_key.find(item.key());
    if (it == by_key.end()) {
      Fail(KeyPath(path, item.key()),
           "unknown key (expected one of the design elements: " + ElementList(elements) + ")");
    }
    weights[it->second] = ReadNumber(item.value(), KeyPath(path, item.key()), Sign::kNonNegative);
  }
  for (Element e : elements) {
    if (!weights.contains(e)) {
      Fail(path, "missing a weight for element " + std::to_string(e) +
                     " (every element of design.elements needs exactly one)");
    }
  }
  return weights;
}

bool IsPaperElements(const std::vector<Element>& elements) {
  std::vector<Element> sorted = elements;
  std::sort(sorted.begin(), sorted.end());
  return sorted == kPaperElements;
}

std::map<Element, double> DefaultWeightsFor(const std::vector<Element>& elements,
                                            const std::string& kind, const std::string& path) {
  if (IsPaperElements(elements)) {
    return DefaultRoleWeights();
  }
  if (kind == "surrogate") {
    Fail(path, "missing; expected one weight >= 0 per element (" + ElementList(elements) +
                   "); required when design.elements are not 2..11 and evaluation.kind is "
                   "\"surrogate\"");
  }
  // A table evaluation never plays the model, so any well-formed landscape will do.
  std::map<Element, double> weights;
  for (Element e : elements) {
    weights[e] = 1.0;
  }
  return weights;
}

Element ReadMember(const json& value, const std::string& path,
                   const std::vector<Element>& elements) {
  const Element e = ReadInt(value, path, std::numeric_limits<int>::min());
  if (std::find(elements.begin(), elements.end(), e) == elements.end()) {
    Fail(path, "must be one of design.elements (" + ElementList(elements) + "), got " +
                   std::to_string(e));
  }
  return e;
}

std::vector<Interaction> ParseInteractions(const json& value, const std::string& path,
                                           const std::vector<Element>& elements) {
  const json& array = ArrayAt(value, path);
  std::vector<Interaction> out;
  std::map<std::pair<Element, Element>, size_t> seen;
  for (size_t i = 0; i < array.size(); ++i) {
    const std::string item_path = IndexPath(path, i);
    const Section item(array[i], item_path, {"a", "b", "weight"});
    Interaction interaction;
    interaction.a = ReadMember(item.Get("a", "a design element"), item.PathOf("a"), elements);
    interaction.b = ReadMember(item.Get("b", "a design element"), item.PathOf("b"), elements);
    if (interaction.a == interaction.b) {
      Fail(item.PathOf("b"), "must differ from a (" + std::to_string(interaction.a) + ")");
    }
    interaction.weight = ReadNumber(item.Get("weight", "a number"), item.PathOf("weight"));
    // The model would add up repeated pairs; one weight per pair keeps the landscape readable
    // and gives each landscape a single spelling.
    const auto key = std::minmax(interaction.a, interaction.b);
    const auto [it, inserted] = seen.emplace(key, i);
    if (!inserted) {
      Fail(item_path, "pair (" + std::to_string(interaction.a) + ", " +
                          std::to_string(interaction.b) + ") is already given at " +
                          IndexPath(path, it->second) + "; give each pair once");
    }
    out.push_back(interaction);
  }
  return out;
}

// Goals are Binomial(chances, p) with mean on the goal line, so the line must stay a valid mean
// over every strength the model can produce. Lines are linear: the two ends suffice.
void CheckGoalLine(const GoalLine& line, const StrengthRange& range, int chances,
                   const std::string& path) {
  const double slack = 1e-9 * std::max(1, chances);  // the ends are computed, not written
  for (double strength : {range.lo, range.hi}) {
    const double goals = line.At(strength);
    if (goals < -slack || goals > chances + slack) {
      Fail(path, "gives " + FormatNumber(goals) + " expected goals at strength " +
                     FormatNumber(strength) + "; must stay within [0, " + std::to_string(chances) +
                     "] (chances)");
    }
  }
}

}  // namespace

SurrogateConfig ParseSurrogate(const json& value, const Config& config) {
  const Section surrogate(
      value, "surrogate",
      {"player_types", "chances", "role_weights", "interactions", "game_seconds"});
  const auto n = static_cast<int>(config.elements.size());
  SurrogateConfig out;
  out.player_types = surrogate.IntOr("player_types", 18, n);
  out.chances = surrogate.IntOr("chances", 16, 1);
  out.game_seconds = surrogate.NumberOr("game_seconds", 0.0, Sign::kNonNegative);

  const std::string weights_path = surrogate.PathOf("role_weights");
  const json* weights = surrogate.Find("role_weights");
  out.role_weights = weights
                         ? ParseRoleWeights(*weights, weights_path, config.elements)
                         : DefaultWeightsFor(config.elements, config.evaluation_kind, weights_path);
  if (const json* interactions = surrogate.Find("interactions")) {
    out.interactions =
        ParseInteractions(*interactions, surrogate.PathOf("interactions"), config.elements);
  }
  return out;
}

void CheckStrength(double strength, const StrengthRange& range, const std::string& path) {
  if (strength < range.lo || strength > range.hi) {
    Fail(path, "must lie within the model's strength range [" + FormatNumber(range.lo) + ", " +
                   FormatNumber(range.hi) + "], got " + FormatNumber(strength));
  }
}

void CheckGoalLines(const Config& config) {
  const StrengthRange range = SurrogateStrengthRange(config.surrogate);
  for (size_t i = 0; i < config.opponents.size(); ++i) {
    const std::string path = KeyPath(IndexPath("opponents", i), "surrogate");
    const SurrogateOpponent& lines = config.opponents[i].surrogate;
    CheckGoalLine(lines.goals_for, range, config.surrogate.chances, KeyPath(path, "goals_for"));
    CheckGoalLine(lines.goals_against, range, config.surrogate.chances,
                  KeyPath(path, "goals_against"));
    if (lines.strength) {
      CheckStrength(*lines.strength, range, KeyPath(path, "strength"));
    }
  }
}

}  // namespace dca::config_parsing
