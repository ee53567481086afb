#include "bench/landscape.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "common/process/program_runner.h"
#include "common/random.h"
#include "common/surrogate.h"

namespace dca::bench {

namespace {

using nlohmann::json;

double Uniform(Rng& rng, double lo, double hi) {
  return lo + (hi - lo) * rng.NextDouble();
}

std::vector<Element> Shuffled(std::vector<Element> order, Rng& rng) {
  for (size_t i = order.size(); i > 1; --i) {
    std::swap(order[i - 1], order[rng.NextBelow(i)]);
  }
  return order;
}

// Role weights u^k: k near 0.5 spreads them evenly, near 3 lets a few roles dominate.
json DrawRoleWeights(const std::vector<Element>& elements, Rng& rng) {
  const double exponent = Uniform(rng, 0.5, 3.0);
  json weights = json::object();
  for (Element e : elements) {
    weights[std::to_string(e)] = std::pow(rng.NextDouble(), exponent);
  }
  return weights;
}

// Pairwise couplings of either sign. The scale, relative to the mean role weight, is one of
// none (additive), weak, comparable or dominant, and one coupling in five is three times
// larger: some landscapes are nearly additive, others far from any sort by role weight.
json DrawInteractions(const std::vector<Element>& elements, double mean_weight, Rng& rng) {
  static constexpr double kScales[] = {0.0, 0.25, 1.0, 4.0};
  const double scale = kScales[rng.NextBelow(4)] * mean_weight;
  json interactions = json::array();
  if (scale == 0.0) {
    return interactions;
  }
  std::vector<std::pair<Element, Element>> pairs;
  for (size_t a = 0; a < elements.size(); ++a) {
    for (size_t b = a + 1; b < elements.size(); ++b) {
      pairs.emplace_back(elements[a], elements[b]);
    }
  }
  const size_t count = 1 + rng.NextBelow(pairs.size());
  for (size_t i = 0; i < count; ++i) {  // a partial Fisher-Yates: `count` distinct pairs
    std::swap(pairs[i], pairs[i + rng.NextBelow(pairs.size() - i)]);
    const double large = rng.NextDouble() < 0.2 ? 3.0 : 1.0;
    const double weight = scale * large * Uniform(rng, -1.0, 1.0);
    interactions.push_back({{"a", pairs[i].first}, {"b", pairs[i].second}, {"weight", weight}});
  }
  return interactions;
}

// The line through (lo, at_lo) and (hi, at_hi) as the config spells it: goals at strength 0
// and at strength 1. Drawing the goals at the ends of the model's strength range keeps them
// within [0, chances] by construction; ParseConfig checks it all the same.
json Line(double lo, double at_lo, double hi, double at_hi) {
  const double slope = (at_hi - at_lo) / (hi - lo);
  const double at_zero = at_lo - slope * lo;
  return json::array({at_zero, at_zero + slope});
}

// How many opponents a family's landscapes have, and how much they score.
struct OpponentPlan {
  int fewest = 1;
  int most = 3;
  bool low_scoring = false;
};

OpponentPlan OpponentPlanOf(Family family) {
  switch (family) {
    case Family::kGroups:
      return {2, 3, false};
    case Family::kOneOpponent:
      return {1, 1, false};
    case Family::kManyOpponents:
      return {5, 8, false};
    case Family::kLowScoring:
      return {1, 3, true};
    default:
      return {1, 3, false};
  }
}

// Opponents from much weaker to much stronger than the optimised team; how steeply their goals
// change with its strength (the landscape's signal against the game's noise) varies as widely.
// Low-scoring opponents score and concede about as often as teams do in short real games: under
// two goals a game, so most games end 0-0, 1-0 or 0-1 and the goal difference is a coarse,
// draw-heavy integer.
json DrawOpponents(const StrengthRange& range, int chances, const OpponentPlan& plan, Rng& rng) {
  json opponents = json::array();
  const int count = plan.fewest + static_cast<int>(rng.NextBelow(plan.most - plan.fewest + 1));
  for (int o = 0; o < count; ++o) {
    const double strength = rng.NextDouble();  // 0: a weak opponent, 1: a strong one
    const double steep = Uniform(rng, 0.1, 1.0);
    double for_best = 0, for_worst = 0, against_best = 0, against_worst = 0;
    if (plan.low_scoring) {
      for_best = Uniform(rng, 0.3, 1.5) * (1.0 - 0.5 * strength);
      for_worst = for_best * (1.0 - steep);
      against_best = Uniform(rng, 0.05, 0.5) * (0.5 + strength);
      against_worst = against_best + Uniform(rng, 0.3, 1.5) * steep;
    } else {
      for_best = chances * (0.05 + 0.45 * (1.0 - strength)) * Uniform(rng, 0.5, 1.0);
      for_worst = for_best * (1.0 - steep);
      against_best = chances * 0.3 * strength * Uniform(rng, 0.0, 1.0);
      against_worst = against_best + (chances - against_best) * steep;
    }
    opponents.push_back(
        {{"name", "opponent" + std::to_string(o)},
         {"weight", Uniform(rng, 0.2, 1.0)},
         {"surrogate",
          {{"goals_for", Line(range.lo, for_worst, range.hi, for_best)},
           {"goals_against", Line(range.lo, against_worst, range.hi, against_best)}}}});
  }
  return opponents;
}

json Coupling(Element a, Element b, double weight) {
  return {{"a", a}, {"b", b}, {"weight", weight}};
}

// A formation of lines (defence, midfield, attack: 4-3-3 for ten roles), each line's roles
// ordered across the pitch; neighbours are the roles next to each other in a line and, between
// two lines, each role and the role of the next line nearest across the pitch. Every
// neighbouring pair is strongly coupled, most of them positively (two good players side by side
// combine), some negatively (they get in each other's way).
json DrawNeighbourCouplings(const std::vector<Element>& elements, double mean_weight, Rng& rng) {
  const int n = static_cast<int>(elements.size());
  const int defence = std::max(1, static_cast<int>(std::lround(0.4 * n)));
  const int midfield = std::max(0, std::min(n - defence, static_cast<int>(std::lround(0.3 * n))));
  std::vector<std::vector<Element>> lines(3);
  for (int i = 0; i < n; ++i) {
    lines[i < defence ? 0 : i < defence + midfield ? 1 : 2].push_back(elements[i]);
  }
  std::erase_if(lines, [](const std::vector<Element>& line) { return line.empty(); });
  auto across = [](size_t i, size_t size) {  // 0 (one touchline) .. 1 (the other)
    return size == 1 ? 0.5 : static_cast<double>(i) / static_cast<double>(size - 1);
  };
  std::vector<std::pair<Element, Element>> pairs;
  for (size_t l = 0; l < lines.size(); ++l) {
    for (size_t i = 0; i + 1 < lines[l].size(); ++i) {
      pairs.emplace_back(lines[l][i], lines[l][i + 1]);
    }
    if (l + 1 == lines.size()) {
      continue;
    }
    const std::vector<Element>& next = lines[l + 1];
    for (size_t i = 0; i < lines[l].size(); ++i) {
      size_t nearest = 0;
      for (size_t j = 1; j < next.size(); ++j) {
        const double x = across(i, lines[l].size());
        if (std::abs(across(j, next.size()) - x) < std::abs(across(nearest, next.size()) - x)) {
          nearest = j;
        }
      }
      pairs.emplace_back(lines[l][i], next[nearest]);
    }
  }
  json couplings = json::array();
  for (const auto& [a, b] : pairs) {
    const double sign = rng.NextDouble() < 0.75 ? 1.0 : -1.0;
    couplings.push_back(Coupling(a, b, sign * Uniform(rng, 1.0, 3.0) * mean_weight));
  }
  return couplings;
}

// The roles in random groups of 3 or 4; every pair inside a group is coupled with the group's
// sign (a unit that works together, or one whose members compete for the same ball).
json DrawGroupCouplings(const std::vector<Element>& elements, double mean_weight, Rng& rng) {
  const std::vector<Element> order = Shuffled(elements, rng);
  json couplings = json::array();
  for (size_t start = 0; start < order.size();) {
    const size_t left = order.size() - start;
    size_t size = 3 + rng.NextBelow(2);
    if (left < size + 3) {
      size = left;  // no group of fewer than three at the end
    }
    const double sign = rng.NextDouble() < 0.5 ? 1.0 : -1.0;
    const double scale = Uniform(rng, 0.5, 2.0) * mean_weight;
    for (size_t a = start; a < start + size; ++a) {
      for (size_t b = a + 1; b < start + size; ++b) {
        couplings.push_back(Coupling(order[a], order[b], sign * scale * Uniform(rng, 0.5, 1.0)));
      }
    }
    start += size;
  }
  return couplings;
}

// The strongest roles crowd each other out (negative couplings among the 3-4 of highest weight)
// and each of them lifts a weak role (a positive coupling), so the order by role weight, which
// gives the best types to all the strong roles together, is far from the best.
json DrawDeceptiveCouplings(const std::vector<Element>& elements, const json& role_weights,
                            double mean_weight, Rng& rng) {
  std::vector<Element> by_weight = elements;
  std::stable_sort(by_weight.begin(), by_weight.end(), [&](Element a, Element b) {
    return role_weights[std::to_string(a)].get<double>() >
           role_weights[std::to_string(b)].get<double>();
  });
  const size_t strong = std::min(by_weight.size() - 1, size_t{3} + rng.NextBelow(2));
  json couplings = json::array();
  for (size_t a = 0; a < strong; ++a) {
    for (size_t b = a + 1; b < strong; ++b) {
      const double scale = (role_weights[std::to_string(by_weight[a])].get<double>() +
                            role_weights[std::to_string(by_weight[b])].get<double>()) /
                           2.0;
      couplings.push_back(Coupling(by_weight[a], by_weight[b], -Uniform(rng, 0.6, 1.2) * scale));
    }
    const Element weak = by_weight[strong + rng.NextBelow(by_weight.size() - strong)];
    couplings.push_back(Coupling(by_weight[a], weak, Uniform(rng, 0.5, 1.5) * mean_weight));
  }
  return couplings;
}

json DrawCouplings(Family family, const std::vector<Element>& elements, const json& role_weights,
                   double mean_weight, Rng& rng) {
  switch (family) {
    case Family::kNeighbours:
      return DrawNeighbourCouplings(elements, mean_weight, rng);
    case Family::kGroups:
      return DrawGroupCouplings(elements, mean_weight, rng);
    case Family::kDeceptive:
      return DrawDeceptiveCouplings(elements, role_weights, mean_weight, rng);
    default:
      return DrawInteractions(elements, mean_weight, rng);
  }
}

// The generator of landscape `index` of a family: kMixed keeps the stream it had before
// there were families, so its landscapes (and every table made of them) stay what they were.
Rng LandscapeRng(uint64_t seed, int index, Family family) {
  const uint64_t base =
      family == Family::kMixed
          ? Mix64(seed)
          : Mix64(seed ^ Mix64(0x66616d696c79ULL + static_cast<uint64_t>(family)));
  return Rng(Mix64(base + static_cast<uint64_t>(index)));
}

// The model's strength range of a surrogate section, as ParseConfig will read it.
StrengthRange RangeOf(const json& surrogate) {
  SurrogateConfig config;
  for (const auto& [key, weight] : surrogate["role_weights"].items()) {
    config.role_weights[std::stoi(key)] = weight.get<double>();
  }
  for (const json& i : surrogate["interactions"]) {
    config.interactions.push_back(
        {i["a"].get<Element>(), i["b"].get<Element>(), i["weight"].get<double>()});
  }
  return SurrogateStrengthRange(config);
}

DesignPoint ByRoleWeight(const SurrogateConfig& surrogate) {
  std::vector<Element> order;
  for (const auto& [element, weight] : surrogate.role_weights) {
    order.push_back(element);
  }
  std::stable_sort(order.begin(), order.end(), [&](Element a, Element b) {
    return surrogate.role_weights.at(a) > surrogate.role_weights.at(b);
  });
  return DesignPoint(order);
}

}  // namespace

const std::vector<FamilyInfo>& Families() {
  static const std::vector<FamilyInfo> families = {
      {Family::kMixed, "mixed", "couplings of either sign at one of four scales, 1-3 opponents"},
      {Family::kNeighbours, "neighbours",
       "strong couplings between neighbouring roles of a 4-3-3 formation, 1-3 opponents"},
      {Family::kGroups, "groups",
       "couplings of one sign inside groups of 3-4 roles, 2-3 opponents"},
      {Family::kDeceptive, "deceptive",
       "the strongest roles crowd each other out: sorting by role weight is wrong, 1-3 opponents"},
      {Family::kOneOpponent, "one-opponent", "the mixed couplings, one opponent"},
      {Family::kManyOpponents, "many-opponents", "the mixed couplings, 5-8 opponents"},
      {Family::kLowScoring, "low-scoring",
       "the mixed couplings, 1-3 opponents scoring under two goals a game"},
      {Family::kTriples, "triples",
       "2-4 couplings of three roles that pay only when all three are strong, 1-3 opponents", true},
      {Family::kSaturating, "saturating",
       "goals logistic in an attacking and a defending strength: diminishing returns, 1-3 "
       "opponents",
       true},
      {Family::kWeakestLine, "weakest-line",
       "the team as strong as its weakest line of a 4-3-3, 1-3 opponents", true},
      {Family::kIntransitive, "intransitive",
       "3-4 opponents beating each other in a cycle, each beaten by another line of the team",
       true},
  };
  return families;
}

Family FamilyOf(const std::string& key) {
  std::string known;
  for (const FamilyInfo& info : Families()) {
    if (key == info.key) {
      return info.family;
    }
    known += std::string(known.empty() ? "" : ", ") + info.key;
  }
  throw std::invalid_argument("unknown landscape family \"" + key + "\" (" + known + ")");
}

const char* KeyOf(Family family) {
  for (const FamilyInfo& info : Families()) {
    if (info.family == family) {
      return info.key;
    }
  }
  throw std::logic_error("a family without a name");
}

bool FromProgram(Family family) {
  for (const FamilyInfo& info : Families()) {
    if (info.family == family) {
      return info.from_program;
    }
  }
  return false;
}

json PaperSearch() {
  return {{"phase1", {{"initial_games", 2000}, {"games", 1000}, {"threshold_se", 1.0}}},
          {"phase2",
           {{"reevaluate_games", 16000},
            {"games", 16000},
            {"tests", 10},
            {"t_start", 0.1},
            {"t_step", 0.01}}}};
}

double Landscape::ShareOf(const DesignPoint& design) const {
  return (Truth(design) - truth_initial) / (truth_optimum - truth_initial);
}

Config Variant(const Landscape& landscape, const json& search) {
  json document = landscape.document;
  document["search"].merge_patch(search);
  return ParseConfig(document, ".");
}

namespace {

// The surrogate families' games and truth: the model in process.
class SurrogateGames : public LandscapeGames {
 public:
  explicit SurrogateGames(const Config& config)
      : model_(config.surrogate, config.opponents), runner_(model_) {}
  MatchRunner& runner() override { return runner_; }
  double Truth(const DesignPoint& design) override { return model_.TrueFitness(design); }
  std::vector<double> TruthByOpponent(const DesignPoint&) override {
    throw std::logic_error("the surrogate's landscapes give no truth by opponent");
  }
  json Ask(const json& request) override {
    throw std::logic_error("a surrogate landscape has no program to ask " + request.dump());
  }
  const SurrogateModel& model() const { return model_; }

 private:
  SurrogateModel model_;
  SurrogateRunner runner_;
};

// A program family's games and truth: one dca-bench-landscape-game for the landscape, kept for
// all its games (the process kind's ProgramRunner) and asked its truth through the same
// protocol (docs/evaluation.md "Landscapes for the search benchmark").
class ProgramLandscapeGames : public LandscapeGames {
 public:
  explicit ProgramLandscapeGames(const Config& config)
      : runner_(std::make_shared<const ProgramGames>(MakeProgramGames(config, BatchGames::kSearch)),
                0) {}
  MatchRunner& runner() override { return runner_; }
  double Truth(const DesignPoint& design) override {
    const json answer = AskTruth(design);
    const auto it = answer.find("goal_difference");
    if (it == answer.end() || !it->is_number()) {
      throw std::runtime_error("the landscape program answered " + answer.dump() +
                               " to a truth request: no number \"goal_difference\"");
    }
    return it->get<double>();
  }
  std::vector<double> TruthByOpponent(const DesignPoint& design) override {
    const json answer = AskTruth(design);
    const auto it = answer.find("by_opponent");
    if (it == answer.end() || !it->is_array()) {
      throw std::runtime_error("the landscape program answered " + answer.dump() +
                               " to a truth request: no array \"by_opponent\"");
    }
    return it->get<std::vector<double>>();
  }
  json Ask(const json& request) override { return runner_.Ask(request); }

 private:
  json AskTruth(const DesignPoint& design) {
    return Ask({{"id", "truth"}, {"truth", true}, {"design", design.order()}});
  }

  ProgramRunner runner_;
};

// A document of the run's sections: the design, the opponents, how games are played.
json Document(const std::string& name, uint64_t run_seed, const json& design, const json& opponents,
              const json& evaluation, const json& search) {
  json document = {{"run", {{"name", name}, {"seed", run_seed}}},
                   {"design", design},
                   {"opponents", opponents},
                   {"search", search}};
  document.update(evaluation);
  return document;
}

// A program family's landscape: the program draws it from (seed, index) and describes it (its
// elements, start, opponents and optimum); its truth comes from the program too.
Landscape DrawProgramLandscape(uint64_t seed, int index, const LandscapeOptions& options) {
  if (options.program.empty()) {
    throw std::invalid_argument(std::string("family ") + KeyOf(options.family) +
                                " needs the landscape program (dca-bench-landscape-game)");
  }
  if (options.elements > 11) {  // the program's exhaustive searches: 40 million orders at 11
    throw std::invalid_argument(std::string("--elements: family ") + KeyOf(options.family) +
                                " takes at most 11, got " + std::to_string(options.elements));
  }
  // The run seed (the games' common seeds) from the bench's own stream of this family.
  const uint64_t run_seed = LandscapeRng(seed, index, options.family).NextU64() >> 1;
  const json command = {options.program,
                        "--family",
                        KeyOf(options.family),
                        "--seed",
                        std::to_string(seed),
                        "--index",
                        std::to_string(index),
                        "--elements",
                        std::to_string(options.elements)};
  // The first answer waits for the program's exhaustive searches (about a second at 10
  // elements on an idle core): a generous limit for a shared machine.
  const json evaluation = {{"evaluation", {{"kind", "process"}}},
                           {"process", {{"command", command}, {"timeout_s", 600}}}};
  // Described by a program of its own before the run's config exists; the run's program is
  // the one the landscape keeps.
  ProgramLandscapeGames describer(
      ParseConfig(Document("describe", run_seed,
                           {{"elements", json::array({2, 3})}, {"initial", json::array({2, 3})}},
                           json::array({{{"name", "describe"}}}), evaluation, options.search),
                  "."));
  const json description = describer.Ask({{"id", "describe"}, {"describe", true}});
  json opponents = json::array();
  for (const json& o : description.at("opponents")) {
    opponents.push_back({{"name", o.at("name")}, {"weight", o.at("weight")}});
  }
  const json document =
      Document(std::string(KeyOf(options.family)) + std::to_string(index), run_seed,
               {{"elements", description.at("elements")}, {"initial", description.at("initial")}},
               opponents, evaluation, options.search);
  Landscape landscape;
  landscape.index = index;
  landscape.document = document;
  landscape.config = ParseConfig(document, ".");
  landscape.games = std::make_shared<ProgramLandscapeGames>(landscape.config);
  landscape.description = description;
  landscape.optimum = DesignPoint(description.at("optimum").get<std::vector<Element>>());
  landscape.optimum.Validate(landscape.config.elements);
  landscape.truth_initial = landscape.Truth(landscape.config.initial);
  landscape.truth_optimum = landscape.Truth(landscape.optimum);
  if (!(landscape.truth_optimum > landscape.truth_initial)) {
    throw std::runtime_error("landscape " + std::to_string(index) + " of " + KeyOf(options.family) +
                             " has no improvement");
  }
  return landscape;
}

}  // namespace

Landscape DrawLandscape(uint64_t seed, int index, const LandscapeOptions& options) {
  if (FromProgram(options.family)) {
    return DrawProgramLandscape(seed, index, options);
  }
  Rng rng = LandscapeRng(seed, index, options.family);
  std::vector<Element> elements;
  for (int e = 2; e < 2 + options.elements; ++e) {
    elements.push_back(e);
  }
  const int chances = 16;
  json surrogate = {{"player_types", 18}, {"chances", chances}};
  surrogate["role_weights"] = DrawRoleWeights(elements, rng);
  double mean_weight = 0.0;
  for (const auto& item : surrogate["role_weights"].items()) {
    mean_weight += item.value().get<double>() / static_cast<double>(elements.size());
  }
  surrogate["interactions"] =
      DrawCouplings(options.family, elements, surrogate["role_weights"], mean_weight, rng);
  const json opponents =
      DrawOpponents(RangeOf(surrogate), chances, OpponentPlanOf(options.family), rng);
  const uint64_t run_seed = rng.NextU64() >> 1;

  // A random start; one that is already optimal leaves no improvement to share, so draw again.
  for (int attempt = 0;; ++attempt) {
    const json document = {
        {"run",
         {{"name", (options.family == Family::kMixed ? std::string("landscape")
                                                     : std::string(KeyOf(options.family))) +
                       std::to_string(index)},
          {"seed", run_seed}}},
        {"design", {{"elements", elements}, {"initial", Shuffled(elements, rng)}}},
        {"opponents", opponents},
        {"evaluation", {{"kind", "surrogate"}}},
        {"surrogate", surrogate},
        {"search", options.search}};
    Config config = ParseConfig(document, ".");
    auto games = std::make_shared<SurrogateGames>(config);
    const DesignPoint optimum = games->model().Optimum();
    const double truth_initial = games->Truth(config.initial);
    const double truth_optimum = games->Truth(optimum);
    if (!(truth_optimum > truth_initial)) {
      if (attempt > 100) {
        throw std::logic_error("landscape " + std::to_string(index) + " has no improvement");
      }
      continue;
    }
    double max_coupling = 0.0;
    for (const Interaction& i : config.surrogate.interactions) {
      max_coupling = std::max(max_coupling, std::abs(i.weight));
    }
    Landscape landscape{.index = index,
                        .document = document,
                        .config = config,
                        .games = games,
                        .optimum = optimum,
                        .truth_initial = truth_initial,
                        .truth_optimum = truth_optimum,
                        .additive_share = 0.0,
                        .max_coupling_ratio = max_coupling / mean_weight,
                        .interactions = static_cast<int>(config.surrogate.interactions.size()),
                        .description = nullptr};
    landscape.additive_share = landscape.ShareOf(ByRoleWeight(config.surrogate));
    return landscape;
  }
}

}  // namespace dca::bench
