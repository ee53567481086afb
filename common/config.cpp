#include "common/config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>

#include "common/surrogate.h"

namespace dca {

namespace {

using nlohmann::json;

constexpr int kIntMax = std::numeric_limits<int>::max();
constexpr size_t kMaxNameLength = 64;

// ---------------------------------------------------------------------------------------------
// Paths and messages

std::string KeyPath(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string IndexPath(const std::string& parent, size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

// The root has no key of its own; errors about it still need a non-empty path to read well.
std::string DisplayPath(const std::string& path) {
  return path.empty() ? "(root)" : path;
}

[[noreturn]] void Fail(const std::string& path, const std::string& message) {
  throw ConfigError(path, message);
}

// Short and always recognisably real ("1.0", not "1"), so messages about numbers that were
// written as 0.1 or 1 read naturally.
std::string FormatNumber(double x) {
  std::ostringstream out;
  out << x;
  std::string text = out.str();
  if (text.find_first_of(".en") == std::string::npos) {  // 'e' exponent, 'n' inf and nan
    text += ".0";
  }
  return text;
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) {
    out += (out.empty() ? "" : ", ") + item;
  }
  return out;
}

std::string ElementList(const std::vector<Element>& elements) {
  std::vector<std::string> items;
  for (Element e : elements) {
    items.push_back(std::to_string(e));
  }
  return Join(items);
}

[[noreturn]] void FailType(const std::string& path, std::string_view expected, const json& got) {
  Fail(path, "expected " + std::string(expected) + ", got " + got.type_name());
}

// ---------------------------------------------------------------------------------------------
// Scalars

std::string ReadString(const json& value, const std::string& path) {
  if (!value.is_string()) {
    FailType(path, "a string", value);
  }
  return value.get<std::string>();
}

bool ReadBool(const json& value, const std::string& path) {
  if (!value.is_boolean()) {
    FailType(path, "a boolean (true or false)", value);
  }
  return value.get<bool>();
}

enum class Sign { kAny, kNonNegative, kPositive };

double ReadNumber(const json& value, const std::string& path, Sign sign = Sign::kAny) {
  if (!value.is_number()) {
    FailType(path, "a number", value);
  }
  const double x = value.get<double>();
  if (!std::isfinite(x)) {
    Fail(path, "must be a finite number");
  }
  if (sign == Sign::kNonNegative && x < 0.0) {
    Fail(path, "must be >= 0, got " + FormatNumber(x));
  }
  if (sign == Sign::kPositive && x <= 0.0) {
    Fail(path, "must be > 0, got " + FormatNumber(x));
  }
  return x;
}

// A field with a lower bound only reads best as ">= min" (or "<= max" when `x` overflowed);
// the rest as "between min and max".
std::string RangeText(int64_t min, int64_t max, int64_t x) {
  if (min != std::numeric_limits<int>::min() && max == kIntMax) {
    return x < min ? "must be >= " + std::to_string(min) : "must be <= " + std::to_string(max);
  }
  return "must be between " + std::to_string(min) + " and " + std::to_string(max);
}

// JSON integers only: 2.0 or 2.5 for a count is a mistake worth reporting, not rounding.
// Values that do not fit int64 arrive as unsigned and are compared before any conversion.
int64_t ReadInteger(const json& value, const std::string& path, int64_t min, int64_t max) {
  if (value.is_number_float()) {
    Fail(path, "expected an integer, got " + FormatNumber(value.get<double>()));
  }
  if (!value.is_number_integer()) {
    FailType(path, "an integer", value);
  }
  if (value.is_number_unsigned() &&
      value.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
    Fail(path, RangeText(min, max, max) + ", got " + std::to_string(value.get<uint64_t>()));
  }
  const int64_t x = value.get<int64_t>();
  if (x < min || x > max) {
    Fail(path, RangeText(min, max, x) + ", got " + std::to_string(x));
  }
  return x;
}

int ReadInt(const json& value, const std::string& path, int min, int max = kIntMax) {
  return static_cast<int>(ReadInteger(value, path, min, max));
}

uint64_t ReadUnsigned64(const json& value, const std::string& path) {
  if (value.is_number_unsigned()) {
    return value.get<uint64_t>();
  }
  if (value.is_number_integer()) {  // signed: only from a document built in code, or < 0
    const int64_t x = value.get<int64_t>();
    if (x < 0) {
      Fail(path, "must be >= 0, got " + std::to_string(x));
    }
    return static_cast<uint64_t>(x);
  }
  if (value.is_number_float()) {
    Fail(path, "expected an unsigned integer, got " + FormatNumber(value.get<double>()));
  }
  FailType(path, "an unsigned integer", value);
}

bool IsNameCharacter(char c, std::string_view extra) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
         extra.find(c) != std::string_view::npos;
}

// Names end up in file names, database rows and log lines, hence the small alphabet.
std::string ReadName(const json& value, const std::string& path, std::string_view extra) {
  const std::string name = ReadString(value, path);
  const bool valid =
      !name.empty() && name.size() <= kMaxNameLength &&
      std::all_of(name.begin(), name.end(), [extra](char c) { return IsNameCharacter(c, extra); });
  if (!valid) {
    Fail(path, "must be 1.." + std::to_string(kMaxNameLength) + " characters of [A-Za-z0-9" +
                   std::string(extra) + "], got \"" + name + "\"");
  }
  return name;
}

// ---------------------------------------------------------------------------------------------
// Objects

// One object of the config. Checks the type and rejects every key it does not know, so a
// misspelt "initial_game" fails loudly instead of silently keeping the default.
class Section {
 public:
  Section(const json& value, std::string path, std::initializer_list<std::string_view> keys)
      : value_(value), path_(std::move(path)) {
    if (!value_.is_object()) {
      FailType(DisplayPath(path_), "an object", value_);
    }
    for (const auto& item : value_.items()) {
      if (std::find(keys.begin(), keys.end(), item.key()) == keys.end()) {
        std::vector<std::string> names(keys.begin(), keys.end());
        Fail(PathOf(item.key()), "unknown key (expected one of: " + Join(names) + ")");
      }
    }
  }

  std::string PathOf(std::string_view key) const { return KeyPath(path_, key); }

  // Null when the key is absent.
  const json* Find(std::string_view key) const {
    auto it = value_.find(std::string(key));
    return it == value_.end() ? nullptr : &*it;
  }

  // `expected` describes the value for the error when the key is missing.
  const json& Get(std::string_view key, std::string_view expected) const {
    const json* value = Find(key);
    if (value == nullptr) {
      Fail(PathOf(key), "missing; expected " + std::string(expected));
    }
    return *value;
  }

  int IntOr(std::string_view key, int fallback, int min, int max = kIntMax) const {
    const json* value = Find(key);
    return value ? ReadInt(*value, PathOf(key), min, max) : fallback;
  }

  double NumberOr(std::string_view key, double fallback, Sign sign) const {
    const json* value = Find(key);
    return value ? ReadNumber(*value, PathOf(key), sign) : fallback;
  }

  bool BoolOr(std::string_view key, bool fallback) const {
    const json* value = Find(key);
    return value ? ReadBool(*value, PathOf(key)) : fallback;
  }

 private:
  const json& value_;
  std::string path_;
};

const json& ArrayAt(const json& value, const std::string& path) {
  if (!value.is_array()) {
    FailType(path, "an array", value);
  }
  return value;
}

std::vector<Element> ReadElementArray(const json& value, const std::string& path) {
  std::vector<Element> out;
  const json& array = ArrayAt(value, path);
  for (size_t i = 0; i < array.size(); ++i) {
    out.push_back(ReadInt(array[i], IndexPath(path, i), std::numeric_limits<int>::min()));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Sections

const std::vector<Element> kPaperElements = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11};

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

// Returns the table path as the user wrote it: that, not the resolved one, goes into
// `effective`, so moving an experiment folder does not change its identity.
std::string ParseEvaluation(const json& value, const std::filesystem::path& base_dir,
                            Config* config) {
  const Section evaluation(value, "evaluation",
                           {"kind", "table", "alternate_sides", "common_random_numbers"});
  const std::string kind_path = evaluation.PathOf("kind");
  config->evaluation_kind =
      ReadString(evaluation.Get("kind", "\"surrogate\", \"table\" or \"rcss\""), kind_path);
  if (config->evaluation_kind != "surrogate" && config->evaluation_kind != "table" &&
      config->evaluation_kind != "rcss") {
    Fail(kind_path,
         "expected \"surrogate\", \"table\" or \"rcss\", got \"" + config->evaluation_kind + "\"");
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

// A team strength must lie where the goal lines are valid binomial means.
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

Phase2Config ParsePhase2(const json& value, int n) {
  const Section phase2(
      value, "search.phase2",
      {"enabled", "reevaluate_games", "games", "tests", "t_start", "t_step", "max_shift_at_start"});
  Phase2Config out;
  out.enabled = phase2.BoolOr("enabled", true);
  out.reevaluate_games = phase2.IntOr("reevaluate_games", 16000, 2);
  out.games = phase2.IntOr("games", 16000, 2);
  out.tests = phase2.IntOr("tests", 10, 0);
  out.t_start = phase2.NumberOr("t_start", 0.10, Sign::kPositive);
  out.t_step = phase2.NumberOr("t_step", 0.01, Sign::kPositive);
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

void ParseSearch(const json& value, Config* config) {
  const Section search(value, "search", {"phase1", "phase2", "sequential"});
  const json empty = json::object();
  const json* phase1 = search.Find("phase1");
  const json* phase2 = search.Find("phase2");
  const json* sequential = search.Find("sequential");
  config->phase1 = ParsePhase1(phase1 ? *phase1 : empty);
  config->phase2 = ParsePhase2(phase2 ? *phase2 : empty, static_cast<int>(config->elements.size()));
  config->sequential = ParseSequential(sequential ? *sequential : empty);
  if (config->sequential.enabled && config->evaluation_kind == "table") {
    Fail("search.sequential.enabled",
         "needs the score of every game; evaluation.kind \"table\" has only each test's summary");
  }
}

std::string OneOf(const Section& section, std::string_view key, const std::string& fallback,
                  std::initializer_list<std::string_view> allowed) {
  const json* value = section.Find(key);
  if (value == nullptr) {
    return fallback;
  }
  const std::string path = section.PathOf(key);
  const std::string text = ReadString(*value, path);
  if (std::find(allowed.begin(), allowed.end(), text) == allowed.end()) {
    std::vector<std::string> names;
    for (std::string_view a : allowed) {
      names.push_back("\"" + std::string(a) + "\"");
    }
    Fail(path, "expected one of " + Join(names) + ", got \"" + text + "\"");
  }
  return text;
}

TransportConfig ParseTransport(const json& value) {
  const Section transport(
      value, "transport",
      {"heartbeat_ms", "liveness", "max_attempts", "allow_failed_games", "quarantine_after"});
  TransportConfig out;
  out.heartbeat_ms = transport.IntOr("heartbeat_ms", 1000, 10);
  out.liveness = transport.IntOr("liveness", 5, 2);
  out.max_attempts = transport.IntOr("max_attempts", 3, 1);
  out.allow_failed_games = transport.BoolOr("allow_failed_games", false);
  out.quarantine_after = transport.IntOr("quarantine_after", 3, 0);
  return out;
}

std::string ParseLogging(const json& value) {
  const Section logging(value, "logging", {"level"});
  return OneOf(logging, "level", "info", {"trace", "debug", "info", "warn", "error"});
}

StoreConfig ParseStore(const json& value) {
  const Section store(value, "store", {"synchronous"});
  StoreConfig out;
  out.synchronous = OneOf(store, "synchronous", out.synchronous, {"normal", "full"});
  return out;
}

// ---------------------------------------------------------------------------------------------
// Real games: the rcss section

using Placeholders = std::map<std::string, std::string, std::less<>>;

constexpr size_t kMaxTeamNameLength = 15;  // rcssserver's limit

// Every placeholder a template may use, each with a stand-in value for validation.
Placeholders PlaceholderSet(std::initializer_list<std::string_view> names) {
  Placeholders out;
  for (std::string_view name : names) {
    out.emplace(std::string(name), "x");
  }
  return out;
}

// Team names travel to rcssserver in (init NAME ...) and end up in its log file names.
std::string ReadTeamName(const json& value, const std::string& path) {
  const std::string name = ReadString(value, path);
  const bool valid =
      !name.empty() && name.size() <= kMaxTeamNameLength &&
      std::all_of(name.begin(), name.end(), [](char c) { return IsNameCharacter(c, "+-_"); });
  if (!valid) {
    Fail(path, "must be 1.." + std::to_string(kMaxTeamNameLength) +
                   " characters of [A-Za-z0-9+_-] (an rcssserver team name), got \"" + name + "\"");
  }
  return name;
}

void CheckTemplate(const std::string& text, const std::string& path, const Placeholders& allowed) {
  try {
    (void)ExpandPlaceholders(text, allowed);
  } catch (const std::invalid_argument& e) {
    Fail(path, e.what());
  }
}

// An array of arguments, or a string split at whitespace (no quoting: use the array form for
// arguments with spaces). Splitting happens before substitution, so a value never becomes two
// arguments and nothing is ever interpreted by a shell.
std::vector<std::string> ReadArgv(const json& value, const std::string& path,
                                  const Placeholders& allowed) {
  std::vector<std::string> argv;
  if (value.is_string()) {
    std::istringstream words(value.get<std::string>());
    for (std::string word; words >> word;) {
      argv.push_back(word);
    }
    for (const std::string& word : argv) {
      CheckTemplate(word, path, allowed);
    }
  } else if (value.is_array()) {
    for (size_t i = 0; i < value.size(); ++i) {
      argv.push_back(ReadString(value[i], IndexPath(path, i)));
      CheckTemplate(argv.back(), IndexPath(path, i), allowed);
    }
  } else {
    FailType(path, "an array of strings (program and arguments) or a string", value);
  }
  if (argv.empty() || argv[0].empty()) {
    Fail(path, "must name a program");
  }
  return argv;
}

bool IsEnvName(const std::string& name) {
  return !name.empty() && !(name[0] >= '0' && name[0] <= '9') &&
         std::all_of(name.begin(), name.end(), [](char c) { return IsNameCharacter(c, "_"); });
}

std::map<std::string, std::string> ReadEnv(const json& value, const std::string& path,
                                           const Placeholders& allowed) {
  if (!value.is_object()) {
    FailType(path, "an object {\"NAME\": \"value\", ...}", value);
  }
  // The runner sets these itself for every game; a second value would only confuse.
  constexpr std::string_view kReserved[] = {"DCA_DESIGN", "DCA_DESIGN_FILE", "DCA_SEED",
                                            "DCA_SIDE",   "DCA_GAME",        "RCSS_CONF_DIR"};
  std::map<std::string, std::string> env;
  for (const auto& item : value.items()) {
    const std::string item_path = KeyPath(path, item.key());
    if (!IsEnvName(item.key())) {
      Fail(item_path, "not a valid environment variable name (letters, digits, _)");
    }
    if (std::find(std::begin(kReserved), std::end(kReserved), item.key()) != std::end(kReserved)) {
      Fail(item_path, "set by the rcss runner for every game; remove it");
    }
    env[item.key()] = ReadString(item.value(), item_path);
    CheckTemplate(env[item.key()], item_path, allowed);
  }
  return env;
}

RcssCommand ParseCommand(const Section& section, const Placeholders& allowed) {
  RcssCommand out;
  out.argv = ReadArgv(section.Get("command", "an array [program, arguments...]"),
                      section.PathOf("command"), allowed);
  if (const json* env = section.Find("env")) {
    out.env = ReadEnv(*env, section.PathOf("env"), allowed);
  }
  if (const json* cwd = section.Find("cwd")) {
    out.cwd = ReadString(*cwd, section.PathOf("cwd"));
    if (out.cwd.empty()) {
      Fail(section.PathOf("cwd"), "expected a directory, got an empty string");
    }
    CheckTemplate(out.cwd, section.PathOf("cwd"), allowed);
  }
  return out;
}

// The runner sets these for every game (docs/rcss.md); a config value would silently lose.
constexpr std::string_view kForcedParameters[] = {
    "server::port",           "server::coach_port",
    "server::olcoach_port",   "server::synch_mode",
    "server::auto_mode",      "server::game_log_dir",
    "server::text_log_dir",   "server::game_logging",
    "server::game_log_fixed", "server::game_log_compression",
    "player::random_seed"};

bool IsParameterName(const std::string& name) {
  const size_t colons = name.find("::");
  if (colons == std::string::npos || colons == 0 || colons + 2 >= name.size()) {
    return false;
  }
  const std::string module = name.substr(0, colons);
  const std::string key = name.substr(colons + 2);
  auto word = [](const std::string& w) {
    return std::all_of(w.begin(), w.end(), [](char c) { return IsNameCharacter(c, "_"); });
  };
  return word(module) && word(key);
}

std::map<std::string, json> ReadParameters(const json& value, const std::string& path) {
  if (!value.is_object()) {
    FailType(path, "an object {\"server::half_time\": 300, ...}", value);
  }
  std::map<std::string, json> out;
  for (const auto& item : value.items()) {
    const std::string item_path = KeyPath(path, item.key());
    if (!IsParameterName(item.key())) {
      Fail(item_path, "expected a parameter name module::name, e.g. server::half_time");
    }
    if (std::find(std::begin(kForcedParameters), std::end(kForcedParameters), item.key()) !=
        std::end(kForcedParameters)) {
      Fail(item_path,
           "set by the rcss runner for every game (ports, synch and auto mode, logs, "
           "connect_wait from rcss.timeouts, player::random_seed from the game's seed); remove "
           "it");
    }
    const json& v = item.value();
    if (v.is_number()) {
      (void)ReadNumber(v, item_path);
    } else if (v.is_string()) {
      const std::string text = v.get<std::string>();
      if (text.find_first_of("\n\r") != std::string::npos) {
        Fail(item_path, "must be on one line");
      }
    } else if (!v.is_boolean()) {
      FailType(item_path, "a number, a boolean or a string", v);
    }
    out[item.key()] = v;
  }
  return out;
}

const Placeholders& ServerPlaceholders() {
  static const Placeholders kSet =
      PlaceholderSet({"host", "port", "coach_port", "olcoach_port", "seed", "match_dir"});
  return kSet;
}

Placeholders TeamPlaceholders(bool optimised, const std::string& delivery) {
  Placeholders set = PlaceholderSet(
      {"host", "port", "coach_port", "olcoach_port", "team", "seed", "match_dir", "side"});
  if (optimised) {
    set.emplace("design", "x");
    if (delivery != "list") {
      set.emplace("design_file", "x");
    }
  }
  return set;
}

RcssTeam ParseOptimisedTeam(const json& value, RcssConfig* rcss,
                            const std::string& team_path = "rcss.team") {
  const Section team(value, team_path, {"name", "command", "env", "cwd", "design"});
  if (const json* design = team.Find("design")) {
    const std::string path = team.PathOf("design");
    rcss->design_delivery = ReadString(*design, path);
    if (rcss->design_delivery != "list" && rcss->design_delivery != "file" &&
        rcss->design_delivery != "both") {
      Fail(path, "expected \"list\", \"file\" or \"both\", got \"" + rcss->design_delivery + "\"");
    }
  }
  RcssTeam out;
  out.name = ReadTeamName(team.Get("name", "the team name its players send"), team.PathOf("name"));
  out.command = ParseCommand(team, TeamPlaceholders(true, rcss->design_delivery));
  return out;
}

std::map<std::string, RcssTeam> ParseRcssOpponents(const json& value,
                                                   const std::vector<OpponentConfig>& opponents,
                                                   const std::string& team_name) {
  const std::string path = "rcss.opponents";
  if (!value.is_object()) {
    FailType(path, "an object {\"<opponent name>\": {\"command\": [...]}, ...}", value);
  }
  std::map<std::string, RcssTeam> out;
  for (const auto& item : value.items()) {
    const std::string item_path = KeyPath(path, item.key());
    const bool known = std::any_of(opponents.begin(), opponents.end(),
                                   [&](const OpponentConfig& o) { return o.name == item.key(); });
    if (!known) {
      Fail(item_path, "no opponent of that name in opponents");
    }
    const Section entry(item.value(), item_path, {"name", "command", "env", "cwd"});
    RcssTeam team;
    const json* name = entry.Find("name");
    if (name == nullptr) {
      const json written = item.key();
      try {
        team.name = ReadTeamName(written, entry.PathOf("name"));
      } catch (const ConfigError&) {
        Fail(entry.PathOf("name"), "missing; the opponent's name \"" + item.key() +
                                       "\" is no valid rcssserver team name (1.." +
                                       std::to_string(kMaxTeamNameLength) +
                                       " characters of [A-Za-z0-9+_-]), so give one");
      }
    } else {
      team.name = ReadTeamName(*name, entry.PathOf("name"));
    }
    if (team.name == team_name) {
      Fail(entry.PathOf("name"), "team name \"" + team.name +
                                     "\" is also rcss.team.name; the two teams of a game need "
                                     "different names");
    }
    team.command = ParseCommand(entry, TeamPlaceholders(false, ""));
    out[item.key()] = std::move(team);
  }
  for (const OpponentConfig& o : opponents) {
    if (!out.contains(o.name)) {
      Fail(KeyPath(path, o.name), "missing; every opponent needs its team's command");
    }
  }
  return out;
}

double SecondsOr(const Section& section, std::string_view key, double fallback) {
  return section.NumberOr(key, fallback, Sign::kPositive);
}

std::string NonEmptyStringOr(const Section& section, std::string_view key,
                             const std::string& fallback) {
  const json* value = section.Find(key);
  if (value == nullptr) {
    return fallback;
  }
  const std::string text = ReadString(*value, section.PathOf(key));
  if (text.empty()) {
    Fail(section.PathOf(key), "expected a non-empty string");
  }
  return text;
}

RcssConfig ParseRcss(const json& value, const Config& config) {
  const Section rcss(value, "rcss",
                     {"server", "team", "opponents", "side", "cores_per_game", "host", "ports",
                      "lock_dir", "work_dir", "isolation", "timeouts", "logs"});
  RcssConfig out;
  {
    const Section server(rcss.Get("server", "an object {\"command\": [\"rcssserver\"], ...}"),
                         rcss.PathOf("server"), {"command", "parameters", "env", "cwd"});
    out.server = ParseCommand(server, ServerPlaceholders());
    if (const json* parameters = server.Find("parameters")) {
      out.parameters = ReadParameters(*parameters, server.PathOf("parameters"));
    }
  }
  out.team = ParseOptimisedTeam(rcss.Get("team", "an object {\"name\", \"command\"}"), &out);
  out.opponents =
      ParseRcssOpponents(rcss.Get("opponents", "an object with each opponent's command"),
                         config.opponents, out.team.name);

  out.side = OneOf(rcss, "side", "alternate", {"alternate", "left", "right"});
  if (out.side != "alternate" && config.alternate_sides) {
    Fail(rcss.PathOf("side"), "\"" + out.side +
                                  "\" needs evaluation.alternate_sides false (it is true, the "
                                  "default, which alternates sides by game)");
  }
  out.cores_per_game = rcss.NumberOr("cores_per_game", 1.5, Sign::kPositive);
  out.host = NonEmptyStringOr(rcss, "host", out.host);
  if (const json* ports = rcss.Find("ports")) {
    const Section range(*ports, rcss.PathOf("ports"), {"first", "last"});
    out.first_port = range.IntOr("first", out.first_port, 1024, 65535);
    out.last_port = range.IntOr("last", out.last_port, 1024, 65535);
    if (out.last_port - out.first_port + 1 < 3) {
      Fail(range.PathOf("last"), "the range " + std::to_string(out.first_port) + ".." +
                                     std::to_string(out.last_port) +
                                     " must hold at least 3 ports (one game's block)");
    }
  }
  out.lock_dir = NonEmptyStringOr(rcss, "lock_dir", out.lock_dir);
  if (const json* work_dir = rcss.Find("work_dir")) {
    out.work_dir = ReadString(*work_dir, rcss.PathOf("work_dir"));
  }
  out.isolation = OneOf(rcss, "isolation", "none", {"none", "namespaces", "auto"});
  if (const json* timeouts = rcss.Find("timeouts")) {
    const Section t(*timeouts, rcss.PathOf("timeouts"),
                    {"start_s", "connect_s", "game_s", "kill_grace_s"});
    out.start_timeout_s = SecondsOr(t, "start_s", out.start_timeout_s);
    out.connect_timeout_s = SecondsOr(t, "connect_s", out.connect_timeout_s);
    out.game_timeout_s = SecondsOr(t, "game_s", out.game_timeout_s);
    out.kill_grace_s = SecondsOr(t, "kill_grace_s", out.kill_grace_s);
  }
  if (const json* logs = rcss.Find("logs")) {
    const Section l(*logs, rcss.PathOf("logs"), {"keep", "dir", "compress"});
    out.keep_logs = OneOf(l, "keep", out.keep_logs, {"none", "failed", "all"});
    out.log_dir = NonEmptyStringOr(l, "dir", out.log_dir);
    out.compress_logs = l.BoolOr("compress", out.compress_logs);
  }
  return out;
}

json CommandJson(const RcssCommand& command) {
  return {{"command", command.argv}, {"env", command.env}, {"cwd", command.cwd}};
}

json RcssJson(const RcssConfig& rcss) {
  json server = CommandJson(rcss.server);
  server["parameters"] = rcss.parameters;
  json team = CommandJson(rcss.team.command);
  team["name"] = rcss.team.name;
  team["design"] = rcss.design_delivery;
  json opponents = json::object();
  for (const auto& [name, opponent] : rcss.opponents) {
    json entry = CommandJson(opponent.command);
    entry["name"] = opponent.name;
    opponents[name] = entry;
  }
  return {{"server", server},
          {"team", team},
          {"opponents", opponents},
          {"side", rcss.side},
          {"cores_per_game", rcss.cores_per_game},
          {"host", rcss.host},
          {"ports", {{"first", rcss.first_port}, {"last", rcss.last_port}}},
          {"lock_dir", rcss.lock_dir},
          {"work_dir", rcss.work_dir},
          {"isolation", rcss.isolation},
          {"timeouts",
           {{"start_s", rcss.start_timeout_s},
            {"connect_s", rcss.connect_timeout_s},
            {"game_s", rcss.game_timeout_s},
            {"kill_grace_s", rcss.kill_grace_s}}},
          {"logs",
           {{"keep", rcss.keep_logs}, {"dir", rcss.log_dir}, {"compress", rcss.compress_logs}}}};
}

// ---------------------------------------------------------------------------------------------
// Batch evaluation and tournaments (docs/evaluation.md)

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

// ---------------------------------------------------------------------------------------------
// The effective configuration: rebuilt from the parsed values rather than copied from the
// input, so that 1 and 1.0, or an omitted key and its default, give the same JSON (and hash).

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
                const SequentialConfig& sequential) {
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
  return out;
}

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
              {"search", SearchJson(config.phase1, config.phase2, config.sequential)},
              {"transport",
               {{"heartbeat_ms", config.transport.heartbeat_ms},
                {"liveness", config.transport.liveness},
                {"max_attempts", config.transport.max_attempts},
                {"allow_failed_games", config.transport.allow_failed_games},
                {"quarantine_after", config.transport.quarantine_after}}},
              {"store", {{"synchronous", config.store.synchronous}}},
              {"logging", {{"level", config.log_level}}}};
  // Only real-game runs have the section, so the effective config (and the hash) of every
  // other run stays what it was before rcss existed.
  if (config.evaluation_kind == "rcss") {
    out["rcss"] = RcssJson(config.rcss);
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

// ---------------------------------------------------------------------------------------------
// Duplicate keys

// nlohmann keeps the last of two equal keys without a word. A config that says "games" twice
// is almost certainly a mistake, so LoadConfig rejects it and names where it happened. The
// parser reports events in document order; the stack mirrors the nesting to build the path.
class DuplicateKeyCheck {
 public:
  void OnEvent(json::parse_event_t event, const json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start: {
        Frame frame;
        frame.path = NextValuePath();
        frame.is_array = event == json::parse_event_t::array_start;
        frames_.push_back(std::move(frame));
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames_.pop_back();
        break;
      case json::parse_event_t::key:
        OnKey(parsed.get<std::string>());
        break;
      case json::parse_event_t::value:
        NextValuePath();
        break;
    }
  }

 private:
  struct Frame {
    std::string path;
    bool is_array = false;
    size_t next_index = 0;
    std::string key;
    std::set<std::string> keys;
  };

  // The path of the value that starts now; advances the enclosing array's index.
  std::string NextValuePath() {
    if (frames_.empty()) {
      return "";
    }
    Frame& parent = frames_.back();
    return parent.is_array ? IndexPath(parent.path, parent.next_index++)
                           : KeyPath(parent.path, parent.key);
  }

  void OnKey(const std::string& key) {
    Frame& object = frames_.back();
    if (!object.keys.insert(key).second) {
      Fail(KeyPath(object.path, key), "duplicate key; each key may appear only once per object");
    }
    object.key = key;
  }

  std::vector<Frame> frames_;
};

}  // namespace

std::string ExpandPlaceholders(std::string_view text,
                               const std::map<std::string, std::string, std::less<>>& values) {
  auto known = [&values] {
    std::vector<std::string> names;
    for (const auto& [name, value] : values) {
      names.push_back("{" + name + "}");
    }
    return Join(names);
  };
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    const bool doubled = i + 1 < text.size() && text[i + 1] == c;
    if ((c == '{' || c == '}') && doubled) {
      out += c;
      ++i;
    } else if (c == '}') {
      throw std::invalid_argument("stray '}' in \"" + std::string(text) +
                                  "\" (write }} for a literal brace)");
    } else if (c == '{') {
      const size_t close = text.find('}', i);
      if (close == std::string_view::npos) {
        throw std::invalid_argument("unclosed '{' in \"" + std::string(text) +
                                    "\" (write {{ for a literal brace)");
      }
      const std::string_view name = text.substr(i + 1, close - i - 1);
      const auto it = values.find(name);
      if (it == values.end()) {
        throw std::invalid_argument("unknown placeholder {" + std::string(name) +
                                    "} (expected one of: " + known() + ")");
      }
      out += it->second;
      i = close;
    } else {
      out += c;
    }
  }
  return out;
}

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
    Fail("evaluation.kind", "a tournament plays games: \"surrogate\" or \"rcss\", not \"table\"");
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

std::vector<double> Config::OpponentWeights() const {
  std::vector<double> weights;
  for (const OpponentConfig& o : opponents) {
    weights.push_back(o.weight);
  }
  return weights;
}

Config ParseConfig(const nlohmann::json& document, const std::filesystem::path& base_dir) {
  const Section root(document, "",
                     {"run", "design", "opponents", "evaluation", "surrogate", "rcss", "search",
                      "transport", "store", "logging", "evaluate", "tournament"});
  const json empty = json::object();
  const json* surrogate = root.Find("surrogate");
  const json* search = root.Find("search");
  const json* transport = root.Find("transport");
  const json* logging = root.Find("logging");
  const json* store = root.Find("store");

  // Order matters: opponents and the surrogate depend on the kind, the surrogate and the
  // search on the elements.
  Config config;
  ParseRun(root.Get("run", "an object {\"name\": ...}"), &config);
  ParseDesign(root.Get("design", "an object {\"initial\": [...]}"), &config);
  const std::string table = ParseEvaluation(
      root.Get("evaluation", "an object {\"kind\": \"surrogate\", \"table\" or \"rcss\"}"),
      base_dir, &config);
  ParseOpponents(root.Get("opponents", "a non-empty array of opponents"), &config);
  config.surrogate = ParseSurrogate(surrogate ? *surrogate : empty, config);
  if (config.evaluation_kind == "surrogate") {
    CheckGoalLines(config);
  }
  const json* rcss = root.Find("rcss");
  if (config.evaluation_kind == "rcss") {
    if (rcss == nullptr) {
      Fail("rcss",
           "missing; expected an object {\"server\", \"team\", \"opponents\"} "
           "(required when evaluation.kind is \"rcss\")");
    }
    config.rcss = ParseRcss(*rcss, config);
  } else if (rcss != nullptr) {
    Fail("rcss", "only allowed when evaluation.kind is \"rcss\"");
  }
  ParseSearch(search ? *search : empty, &config);
  config.transport = ParseTransport(transport ? *transport : empty);
  config.store = ParseStore(store ? *store : empty);
  config.log_level = ParseLogging(logging ? *logging : empty);
  if (const json* evaluate = root.Find("evaluate")) {
    config.evaluate = ParseEvaluate(*evaluate, config);
  }
  if (const json* tournament = root.Find("tournament")) {
    config.tournament = ParseTournament(*tournament);
    CheckTournament(config);
  }
  config.effective = EffectiveJson(config, table);
  return config;
}

Config LoadConfig(const std::filesystem::path& file) {
  std::error_code error;
  if (std::filesystem::is_directory(file, error)) {
    Fail(file.string(), "cannot read the config file: it is a directory");
  }
  std::ifstream in(file, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) {
    Fail(file.string(), "cannot read the config file (missing or not readable)");
  }

  DuplicateKeyCheck duplicates;
  json document;
  try {
    document = json::parse(text, [&duplicates](int, json::parse_event_t event, json& parsed) {
      duplicates.OnEvent(event, parsed);
      return true;
    });
  } catch (const json::parse_error& e) {
    Fail("(file)", "invalid JSON in " + file.string() + " at byte " + std::to_string(e.byte) +
                       ": " + e.what());
  }
  return ParseConfig(document, file.parent_path());
}

}  // namespace dca
