#include "master/query/status.h"

#include <algorithm>
#include <cstdio>
#include <initializer_list>
#include <sstream>
#include <stdexcept>

#include "master/query/formats.h"
#include "master/query/matches.h"
#include "master/query/text.h"

namespace dca {
namespace {

using Json = nlohmann::ordered_json;
using std::chrono::system_clock;

// config at the path of keys, if it is an integer there.
std::optional<int64_t> ConfigInt(const nlohmann::json& config,
                                 std::initializer_list<const char*> path) {
  const nlohmann::json* node = &config;
  for (const char* key : path) {
    if (!node->is_object() || !node->contains(key)) {
      return std::nullopt;
    }
    node = &(*node)[key];
  }
  return node->is_number_integer() ? std::optional<int64_t>(node->get<int64_t>()) : std::nullopt;
}

std::optional<CurrentTest> ParseProgress(const std::optional<nlohmann::json>& progress) {
  if (!progress || !progress->is_object()) {
    return std::nullopt;
  }
  const nlohmann::json& p = *progress;
  for (const char* key : {"test", "phase", "games_done", "games_asked"}) {
    if (!p.contains(key) || !p[key].is_number_integer()) {
      return std::nullopt;
    }
  }
  CurrentTest current;
  current.test = p["test"].get<int64_t>();
  current.phase = p["phase"].get<int>();
  current.games_done = p["games_done"].get<int64_t>();
  current.games_asked = p["games_asked"].get<int64_t>();
  if (p.contains("design") && p["design"].is_string()) {
    current.design = p["design"].get<std::string>();
  }
  return current;
}

// The games of the current test still to play; failed ones never will be.
int64_t Remainder(const CurrentTest& current) {
  return std::max<int64_t>(0, current.games_asked - current.games_done - current.games_failed);
}

// The element and rank of a phase-1 note "insert 11 at rank 4".
std::optional<std::pair<int, int>> ParseInsertNote(const std::string& note) {
  int element = 0, rank = 0, consumed = 0;
  if (std::sscanf(note.c_str(), "insert %d at rank %d%n", &element, &rank, &consumed) == 2 &&
      static_cast<size_t>(consumed) == note.size()) {
    return std::make_pair(element, rank);
  }
  return std::nullopt;
}

std::optional<PhaseEstimate> EstimatePhase1(const nlohmann::json& config,
                                            const std::vector<TestRecord>& tests,
                                            const std::optional<CurrentTest>& current,
                                            int64_t opponents) {
  const std::optional<int64_t> initial_games =
      ConfigInt(config, {"search", "phase1", "initial_games"});
  const std::optional<int64_t> games = ConfigInt(config, {"search", "phase1", "games"});
  if (!initial_games || !games || !config.contains("design") ||
      !config["design"].contains("initial") || !config["design"]["initial"].is_array()) {
    return std::nullopt;
  }
  const std::vector<int> initial = config["design"]["initial"].get<std::vector<int>>();
  const auto n = static_cast<int64_t>(initial.size());
  const bool current_open = current && !current->stored;
  const int64_t remainder = current_open ? Remainder(*current) : 0;

  PhaseEstimate estimate;
  estimate.phase = 1;
  estimate.at_most = true;
  int64_t stored = 0;
  std::optional<std::pair<int, int>> last_insert;
  for (const TestRecord& test : tests) {
    if (test.phase == 1) {
      ++stored;
      if (auto insert = ParseInsertNote(test.note)) {
        last_insert = insert;
      }
    }
  }
  if (stored == 0) {
    // The initial test, then n scans of at most n - 1 new design points each.
    estimate.tests = 1 + n * (n - 1);
    estimate.games =
        (current_open ? remainder : *initial_games * opponents) + n * (n - 1) * *games * opponents;
    return estimate;
  }
  // Every scan tries the ranks 1..n of its element, one of which is where it already stands,
  // so it asks for at most n - 1 tests; the scan under way has at most its ranks after the
  // last one stored left.
  int64_t left = n * (n - 1);
  if (last_insert) {
    const auto it = std::find(initial.begin(), initial.end(), last_insert->first);
    if (it != initial.end()) {
      const int64_t scans_after = n - 1 - (it - initial.begin());
      left = std::max<int64_t>(0, n - last_insert->second) + scans_after * (n - 1);
    }
  }
  left = std::min(left, std::max<int64_t>(0, 1 + n * (n - 1) - stored));
  if (current_open) {
    estimate.tests = std::max<int64_t>(left, 1);
    estimate.games = remainder + (estimate.tests - 1) * *games * opponents;
  } else {
    estimate.tests = left;
    estimate.games = left * *games * opponents;
  }
  return estimate;
}

std::optional<PhaseEstimate> EstimatePhase2(const nlohmann::json& config,
                                            const std::vector<TestRecord>& tests,
                                            const std::optional<CurrentTest>& current,
                                            int64_t opponents) {
  const std::optional<int64_t> planned = ConfigInt(config, {"search", "phase2", "tests"});
  const std::optional<int64_t> games = ConfigInt(config, {"search", "phase2", "games"});
  const std::optional<int64_t> reevaluate =
      ConfigInt(config, {"search", "phase2", "reevaluate_games"});
  if (!planned || !games || !reevaluate) {
    return std::nullopt;
  }
  bool reevaluated = false;
  int64_t annealed = 0;
  for (const TestRecord& test : tests) {
    if (test.phase == 2) {
      if (test.temperature) {
        ++annealed;
      } else {
        reevaluated = true;
      }
    }
  }
  const bool current_open = current && !current->stored && current->phase == 2;
  const int64_t remainder = current_open ? Remainder(*current) : 0;

  PhaseEstimate estimate;
  estimate.phase = 2;
  // First the re-evaluation of the phase-1 best, then the annealing tests.
  bool remainder_used = false;
  if (!reevaluated) {
    estimate.tests += 1;
    estimate.games += current_open ? remainder : *reevaluate * opponents;
    remainder_used = current_open;
  }
  const int64_t annealing_left = std::max<int64_t>(0, *planned - annealed);
  estimate.tests += annealing_left;
  if (current_open && !remainder_used && annealing_left > 0) {
    estimate.games += remainder + (annealing_left - 1) * *games * opponents;
  } else {
    estimate.games += annealing_left * *games * opponents;
  }
  return estimate;
}

std::string SignedFixed(double value, int decimals) {
  return (value >= 0 ? "+" : "") + Fixed(value, decimals);
}

// Three significant digits or so, without an exponent: 1234, 56.7, 8.90, 0.017.
// Busy slot-seconds over available slot-seconds of info "broker"; nullopt before any slot
// was available (or from a master older than the counters).
std::optional<double> SlotUtilisation(const nlohmann::json& broker) {
  if (!broker.contains("slot_seconds") || !broker["slot_seconds"].is_number() ||
      !broker.contains("busy_slot_seconds") || !broker["busy_slot_seconds"].is_number()) {
    return std::nullopt;
  }
  const double available = broker["slot_seconds"].get<double>();
  if (!(available > 0.0)) {
    return std::nullopt;
  }
  return broker["busy_slot_seconds"].get<double>() / available;
}

// Who can join the run, from the link the broker reported (Broker::Bind).
std::string LinkText(const std::string& link, const std::string& endpoint) {
  if (link == "curve") {
    return endpoint + " (CURVE: only workers with an authorized key can join)";
  }
  if (link == "private") {
    return endpoint + " (only this user can connect)";
  }
  if (link == "insecure") {
    return endpoint + " INSECURE (no keys): anyone who can reach it can join and send results";
  }
  return endpoint + " (" + link + ")";
}

// A stored integer counter of info "broker", or 0.
int64_t Counter(const nlohmann::json& broker, const char* key) {
  return broker.contains(key) && broker[key].is_number_integer() ? broker[key].get<int64_t>() : 0;
}

Json Assignment(const std::string& text) {
  Json elements = Json::array();
  std::istringstream in(text);
  int element = 0;
  while (in >> element) {
    elements.push_back(element);
  }
  return in.eof() ? elements : Json(text);
}

std::string StatusTable(const RunStatus& s) {
  std::vector<std::pair<std::string, std::string>> lines;
  auto line = [&lines](std::string label, std::string text) {
    lines.emplace_back(std::move(label), std::move(text));
  };
  const std::string kind = s.kind == "search"     ? ""
                           : s.kind == "evaluate" ? " (batch evaluation)"
                                                  : " (" + s.kind + ")";
  line("run", (s.name.empty() ? "(no config stored yet)" : s.name) + kind + ": " + s.state);
  line("phase", PhaseName(s.phase));
  line("tests", std::to_string(s.tests) + " stored (" + std::to_string(s.phase1_tests) +
                    " in phase 1, " + std::to_string(s.phase2_tests) + " in phase 2)");
  for (const std::string& phase : WeightsByPhase(s.weights, s.opponents)) {
    line("weights", phase);
  }
  if (s.current) {
    const CurrentTest& c = *s.current;
    line(c.stored ? "last test" : "test",
         std::to_string(c.test) + " [" + c.design + "]: " + std::to_string(c.games_done) + " of " +
             std::to_string(c.games_asked) + " games done" +
             (c.games_failed > 0 ? ", " + std::to_string(c.games_failed) + " failed" : "") +
             (c.stored ? "; stored" : ""));
  }
  line("games", s.games.total == 0
                    ? "none stored"
                    : std::to_string(s.games.done) + " of " + std::to_string(s.games.total) +
                          " done, " + std::to_string(s.games.failed) + " failed, " +
                          std::to_string(s.games.queued()) + " queued");
  std::string failures;
  int64_t cancelled = 0;
  for (const auto& [result, count] : s.failures) {
    if (result == "cancelled") {
      cancelled = count;  // the master's own choice, not a failure
      continue;
    }
    failures += (failures.empty() ? "" : ", ") + result + " " + std::to_string(count);
  }
  line("failures", (failures.empty() ? "none" : failures + " (failed attempts)") +
                       (cancelled > 0 ? "; " + std::to_string(cancelled) +
                                            " speculative games cancelled (their jobs stay "
                                            "queued until a test asks for them)"
                                      : ""));
  std::string rates;
  for (size_t i = 0; i < kRateWindowsMin.size(); ++i) {
    // A window longer than the run so far is the run so far.
    const bool full = s.window_s[i] >= kRateWindowsMin[i] * 60.0;
    rates += (i == 0 ? "" : ", ") + FormatRate(s.games_per_s[i]) + " (" +
             (full ? std::to_string(kRateWindowsMin[i]) + " min"
                   : HumanDuration(std::chrono::duration<double>(s.window_s[i]))) +
             ")";
  }
  if (s.state != "finished") {
    line("games/s", rates);
  }
  if (s.eta) {
    const PhaseEstimate& e = *s.eta;
    const std::string phase = "phase " + std::to_string(e.phase);
    const std::string work = std::string(e.at_most ? "at most " : "") + std::to_string(e.tests) +
                             (e.tests == 1 ? " test, " : " tests, ") + std::to_string(e.games) +
                             " games";
    if (e.games == 0) {
      line("eta", phase + ": no games left to play");
    } else if (e.seconds) {
      line("eta", phase + " ends in " + (e.at_most ? "at most " : "about ") +
                      HumanDuration(std::chrono::duration<double>(*e.seconds)) + " (" + work +
                      " at " + FormatRate(s.games_per_s[1]) + " games/s)");
    } else {
      line("eta", phase + ": " + work + " left; no game finished in the last " +
                      std::to_string(kRateWindowsMin[1]) + " min to time them by");
    }
  }
  if (s.budget) {
    const BudgetUse& b = *s.budget;
    std::string text =
        std::to_string(b.used) + " of " + std::to_string(b.games) + " games (" +
        Fixed(100.0 * static_cast<double>(b.used) / static_cast<double>(b.games), 1) + "%)";
    if (b.seconds_left) {
      text += "; the rest in about " +
              HumanDuration(std::chrono::duration<double>(*b.seconds_left)) + " at " +
              FormatRate(s.games_per_s[1]) + " games/s";
    }
    line("budget", text);
  }
  if (s.broker && s.broker->is_object()) {
    const nlohmann::json& b = *s.broker;
    const int64_t slots = Counter(b, "slots"), busy = Counter(b, "busy");
    // The counters of a finished run are those the master wrote last, before it stopped.
    line("broker", std::string(s.state == "finished" ? "when it stopped: " : "") +
                       std::to_string(Counter(b, "workers")) + " workers, " + std::to_string(busy) +
                       " of " + std::to_string(slots) + " slots busy (" +
                       std::to_string(std::max<int64_t>(0, slots - busy)) + " free); results " +
                       std::to_string(Counter(b, "results")) + ", duplicates " +
                       std::to_string(Counter(b, "duplicates")) + ", malformed " +
                       std::to_string(Counter(b, "malformed")) + ", lost leases " +
                       std::to_string(Counter(b, "lost_leases")) + ", failures " +
                       std::to_string(Counter(b, "failures")) +
                       (Counter(b, "speculative") > 0
                            ? ", speculative " + std::to_string(Counter(b, "speculative")) +
                                  " (cancelled " + std::to_string(Counter(b, "cancelled")) + ")"
                            : ""));
    if (b.contains("link") && b["link"].is_string() && b.contains("endpoint") &&
        b["endpoint"].is_string()) {
      line("link", LinkText(b["link"].get<std::string>(), b["endpoint"].get<std::string>()));
    }
    if (const std::optional<double> utilisation = SlotUtilisation(b)) {
      line("slots", Fixed(100.0 * *utilisation, 1) + "% busy since the master started (" +
                        Fixed(b["busy_slot_seconds"].get<double>(), 0) + " of " +
                        Fixed(b["slot_seconds"].get<double>(), 0) + " slot-seconds)");
    }
  }
  if (s.best) {
    const TestRecord& b = *s.best;
    line("best", "test " + std::to_string(b.index) + " [" + b.design.ToString() + "]: " +
                     SignedFixed(b.fitness.goal_diff, 5) + " ± " + Fixed(b.fitness.std_error, 5) +
                     " over " + std::to_string(b.fitness.games) + " games");
  }
  if (s.seconds_since_update) {
    std::string text = HumanDuration(std::chrono::duration<double>(*s.seconds_since_update)) +
                       " ago (" + s.updated_at + ")";
    if (s.state == "running" && *s.seconds_since_update > 300) {
      text += "; nothing written for 5 min: is the master still running?";
    }
    line("updated", text);
  }
  line("workers", std::to_string(s.workers.size()) + " active in the last " +
                      std::to_string(kActiveWorkerWindowMin) + " min");
  for (const WorkerRecord& w : s.quarantined) {
    line("quarantined", OneLine(w.worker) + " since " + w.quarantined_at + ": " +
                            OneLine(w.quarantine_reason) + " (dca-master release --worker " +
                            OneLine(w.worker) + ")");
  }
  for (const WorkerOutlier& o : s.outliers) {
    if (o.flagged()) {
      line("out of line", OneLine(o.worker) + ": z " + SignedFixed(*o.z, 1) + ", mean paired " +
                              "goal difference " + SignedFixed(o.mean_residual, 3) + " over " +
                              std::to_string(o.games) + " games (flagged past |z| " +
                              Fixed(kOutlierZ, 0) + ")");
    }
  }

  size_t width = 0;
  for (const auto& [label, text] : lines) {
    width = std::max(width, label.size());
  }
  std::string out;
  for (const auto& [label, text] : lines) {
    out += label + std::string(width - label.size() + 2, ' ') + text + "\n";
  }
  if (!s.workers.empty()) {
    AlignedColumns table({{"  worker", false},
                          {"leases", true},
                          {"games", true},
                          {"games_total", true},
                          {"z", true},
                          {"last_lease", false}});
    std::vector<std::vector<std::string>> rows;
    for (const WorkerActivity& w : s.workers) {
      const auto o = std::find_if(s.outliers.begin(), s.outliers.end(),
                                  [&](const WorkerOutlier& x) { return x.worker == w.worker; });
      const std::string z = o != s.outliers.end() && o->z ? SignedFixed(*o->z, 1) : "-";
      rows.push_back({"  " + OneLine(w.worker), std::to_string(w.leases), std::to_string(w.games),
                      std::to_string(w.games_total), z, w.last_leased_at});
      table.Measure(rows.back());
    }
    out += table.Header();
    for (const auto& row : rows) {
      out += table.Line(row);
    }
  }
  return out;
}

Json OptionalNumber(const std::optional<double>& value) {
  return value ? Json(*value) : Json(nullptr);
}

}  // namespace

nlohmann::ordered_json StatusToJson(const RunStatus& s) {
  Json o;
  o["now"] = s.now;
  o["run"] = s.name;
  o["kind"] = s.kind;
  o["state"] = s.state;
  o["created_at"] = s.created_at;
  o["updated_at"] = s.updated_at;
  o["seconds_since_update"] = OptionalNumber(s.seconds_since_update);
  o["phase"] = s.phase;
  o["tests"] = {{"stored", s.tests}, {"phase1", s.phase1_tests}, {"phase2", s.phase2_tests}};
  if (s.current) {
    const CurrentTest& c = *s.current;
    o["current_test"] = {{"test", c.test},
                         {"phase", c.phase},
                         {"assignment", Assignment(c.design)},
                         {"games_done", c.games_done},
                         {"games_asked", c.games_asked},
                         {"games_failed", c.games_failed},
                         {"stored", c.stored}};
  } else {
    o["current_test"] = nullptr;
  }
  o["games"] = {{"asked", s.games.total},
                {"done", s.games.done},
                {"failed", s.games.failed},
                {"queued", s.games.queued()},
                {"budget", s.budget ? Json(s.budget->games) : Json(nullptr)}};
  o["failures"] = Json::object();
  for (const auto& [result, count] : s.failures) {
    o["failures"][result] = count;
  }
  o["workers"] = Json::array();
  for (const WorkerActivity& w : s.workers) {
    o["workers"].push_back({{"worker", w.worker},
                            {"leases", w.leases},
                            {"games", w.games},
                            {"games_total", w.games_total},
                            {"last_leased_at", w.last_leased_at}});
  }
  o["quarantined"] = Json::array();
  for (const WorkerRecord& w : s.quarantined) {
    o["quarantined"].push_back(
        {{"worker", w.worker}, {"since", w.quarantined_at}, {"reason", w.quarantine_reason}});
  }
  o["outliers"] = Json::array();
  for (const WorkerOutlier& w : s.outliers) {
    o["outliers"].push_back({{"worker", w.worker},
                             {"games", w.games},
                             {"seeds", w.seeds},
                             {"mean_residual", w.mean_residual},
                             {"z", OptionalNumber(w.z)},
                             {"flagged", w.flagged()}});
  }
  o["games_per_s"] = Json::object();
  o["games_in_window"] = Json::object();
  o["window_s"] = Json::object();
  for (size_t i = 0; i < kRateWindowsMin.size(); ++i) {
    const std::string key = std::to_string(kRateWindowsMin[i]) + "m";
    o["games_per_s"][key] = s.games_per_s[i];
    o["games_in_window"][key] = s.games_in_window[i];
    o["window_s"][key] = s.window_s[i];
  }
  if (s.eta) {
    o["eta"] = {{"phase", s.eta->phase},
                {"at_most", s.eta->at_most},
                {"tests", s.eta->tests},
                {"games", s.eta->games},
                {"seconds", OptionalNumber(s.eta->seconds)}};
  } else {
    o["eta"] = nullptr;
  }
  if (s.budget) {
    o["budget"] = {{"games", s.budget->games},
                   {"used", s.budget->used},
                   {"seconds_left", OptionalNumber(s.budget->seconds_left)}};
  } else {
    o["budget"] = nullptr;
  }
  if (s.broker) {
    o["broker"] = Json::parse(s.broker->dump());
    if (s.broker->is_object()) {
      o["broker"]["free"] =
          std::max<int64_t>(0, Counter(*s.broker, "slots") - Counter(*s.broker, "busy"));
      const std::optional<double> utilisation = SlotUtilisation(*s.broker);
      o["broker"]["slot_utilisation"] = utilisation ? Json(*utilisation) : Json(nullptr);
    }
  } else {
    o["broker"] = nullptr;
  }
  if (s.best) {
    const TestRecord& b = *s.best;
    o["best"] = {{"test", b.index},
                 {"phase", b.phase},
                 {"assignment", b.design.order()},
                 {"games", b.fitness.games},
                 {"goal_diff", b.fitness.goal_diff},
                 {"std_error", b.fitness.std_error},
                 {"points", b.fitness.points}};
  } else {
    o["best"] = nullptr;
  }
  // null for a run weighed by the opponents' own weights, as `budget` for a run without one.
  o["weights"] = s.weights.empty() ? Json(nullptr) : Json::array();
  for (const WeightsRecord& w : s.weights) {
    o["weights"].push_back({{"number", w.number},
                            {"best", w.best < 0 ? Json(nullptr) : Json(w.best)},
                            {"phase", w.phase},
                            {"from_test", w.from_test},
                            {"weights", w.weights},
                            {"team_share", w.team_share},
                            {"team_dominates", w.team_dominates}});
  }
  return o;
}

namespace {

std::string StatusJson(const RunStatus& s) {
  return StatusToJson(s).dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

}  // namespace

std::string PhaseName(int phase) {
  switch (phase) {
    case 1:
      return "1 (hill climbing)";
    case 2:
      return "2 (annealing)";
    case kConfirmationPhase:
      return "3 (confirmation)";
    default:
      return "not started";
  }
}

std::string FormatRate(double games_per_s) {
  const int decimals = games_per_s >= 100 ? 0 : games_per_s >= 10 ? 1 : games_per_s >= 1 ? 2 : 3;
  return Fixed(games_per_s, decimals);
}

std::vector<Format> StatusFormats() {
  return {Format::kTable, Format::kJson};
}

std::optional<PhaseEstimate> EstimatePhase(const nlohmann::json& config,
                                           const std::vector<TestRecord>& tests,
                                           const std::optional<CurrentTest>& current, int phase) {
  const int64_t opponents = config.contains("opponents") && config["opponents"].is_array()
                                ? static_cast<int64_t>(config["opponents"].size())
                                : 0;
  if (opponents == 0) {
    return std::nullopt;
  }
  std::optional<PhaseEstimate> estimate;
  if (phase == 1 || phase == 0) {
    estimate = EstimatePhase1(config, tests, current, opponents);
  } else if (phase == 2) {
    estimate = EstimatePhase2(config, tests, current, opponents);
  }
  return estimate;
}

namespace {

// The games the tests played (the current one's too, before it is stored) against the budget.
std::optional<BudgetUse> ReadBudgetUse(const nlohmann::json& config,
                                       const std::vector<TestRecord>& tests, const RunStatus& s) {
  const nlohmann::json* games = nullptr;
  if (config.contains("search") && config["search"].contains("budget")) {
    games = &config["search"]["budget"]["games"];
  }
  if (!games || !games->is_number_integer()) {
    return std::nullopt;
  }
  BudgetUse use;
  use.games = games->get<int64_t>();
  for (const TestRecord& test : tests) {
    use.used += test.fitness.games;
  }
  if (s.current && !s.current->stored) {
    use.used += s.current->games_done;
  }
  if (s.state != "finished" && s.games_in_window[1] > 0) {
    use.seconds_left = static_cast<double>(std::max<int64_t>(use.games - use.used, 0)) *
                       s.window_s[1] / static_cast<double>(s.games_in_window[1]);
  }
  return use;
}

}  // namespace

RunStatus ReadStatus(const RunStore& store, system_clock::time_point now) {
  RunStatus s;
  s.now = FormatTimestamp(now);
  store.ReadConsistently([&] {
    const nlohmann::json config = store.StoredConfig().value_or(nlohmann::json::object());
    if (config.contains("run") && config["run"].contains("name") &&
        config["run"]["name"].is_string()) {
      s.name = config["run"]["name"].get<std::string>();
    }
    s.state = store.State();
    if (const std::optional<nlohmann::json> kind = store.Info("kind"); kind && kind->is_string()) {
      s.kind = kind->get<std::string>();
    }
    s.created_at = store.CreatedAt();
    s.updated_at = store.UpdatedAt();
    if (const auto updated = ParseTimestamp(s.updated_at)) {
      s.seconds_since_update = std::chrono::duration<double>(now - *updated).count();
    }

    const std::vector<TestRecord> tests = store.LoadTests();
    s.tests = static_cast<int>(tests.size());
    for (const TestRecord& test : tests) {
      s.phase1_tests += test.phase == 1;
      s.phase2_tests += test.phase == 2;
    }
    if (const TestRecord* best = BestOfLatestPhase(tests)) {
      s.best = *best;
    }

    if (s.state != "finished") {
      s.current = ParseProgress(store.Info("progress"));
    }
    if (s.current) {
      s.current->stored = std::any_of(tests.begin(), tests.end(), [&](const TestRecord& t) {
        return t.index == s.current->test;
      });
      const JobCounts of_test = store.CountJobsByState(s.current->test);
      if (of_test.total > 0) {
        s.current->games_done = of_test.done;
        s.current->games_asked = of_test.total;
        s.current->games_failed = of_test.failed;
      }
    }
    s.phase = s.current ? s.current->phase : tests.empty() ? 0 : tests.back().phase;

    s.games = store.CountJobsByState();
    s.failures = store.CountFailedAttempts();
    // Windows start on a whole second, which the store counts recent games by.
    auto window_start = [now](int minutes) {
      return std::chrono::floor<std::chrono::seconds>(now - std::chrono::minutes(minutes));
    };
    s.workers = store.WorkersActiveSince(FormatTimestamp(window_start(kActiveWorkerWindowMin)));
    for (WorkerRecord& w : store.LoadWorkers()) {
      if (w.quarantined()) {
        s.quarantined.push_back(std::move(w));
      }
    }
    // The master's latest check; a file of a master that never made one is checked here.
    if (std::optional<nlohmann::json> outliers = store.Info("outliers")) {
      s.outliers = OutliersFromJson(*outliers);
    } else {
      s.outliers = FindOutliers(store.LoadWorkerGames());
    }
    std::vector<std::string> since;
    for (int minutes : kRateWindowsMin) {
      since.push_back(FormatTimestamp(window_start(minutes)));
    }
    const std::vector<int64_t> counts = store.CountGamesFinishedSince(since);
    const std::optional<system_clock::time_point> created = ParseTimestamp(s.created_at);
    for (size_t i = 0; i < kRateWindowsMin.size(); ++i) {
      system_clock::time_point start = window_start(kRateWindowsMin[i]);
      if (created && *created > start) {
        start = *created;
      }
      // At least a second, so a run created a moment ago gives no absurd rate.
      s.window_s[i] = std::max(1.0, std::chrono::duration<double>(now - start).count());
      s.games_in_window[i] = counts[i];
      s.games_per_s[i] = static_cast<double>(counts[i]) / s.window_s[i];
    }
    // A batch evaluation or tournament has no search phases to estimate.
    if (s.state != "finished" && s.kind == "search") {
      s.eta = EstimatePhase(config, tests, s.current, s.phase);
      // games / (count / window) as games * window / count: exact when it can be.
      if (s.eta && s.games_in_window[1] > 0) {
        s.eta->seconds = static_cast<double>(s.eta->games) * s.window_s[1] /
                         static_cast<double>(s.games_in_window[1]);
      }
    }
    s.budget = ReadBudgetUse(config, tests, s);
    s.weights = store.LoadWeights();
    s.opponents = OpponentNames(config);
    // Info gives a discarded value for text that is not JSON; a half-written key is no status.
    if (std::optional<nlohmann::json> broker = store.Info("broker");
        broker && !broker->is_discarded()) {
      s.broker = std::move(*broker);
    }
  });
  return s;
}

std::string FormatStatus(const RunStatus& status, Format format) {
  switch (format) {
    case Format::kTable:
      return StatusTable(status);
    case Format::kJson:
      return StatusJson(status);
    default:
      break;
  }
  throw std::invalid_argument("status cannot be written as " + std::string(FormatName(format)));
}

}  // namespace dca
