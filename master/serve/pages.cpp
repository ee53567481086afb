#include "master/serve/pages.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <spdlog/fmt/fmt.h>
#include <nlohmann/json.hpp>

#include "master/query/matches.h"
#include "master/query/text.h"
#include "master/report/html.h"
#include "master/report/plot.h"
#include "master/report/sections.h"
#include "master/tournament/results.h"

namespace dca::serve {

namespace {

using nlohmann::json;

// A running run silent for longer than this is flagged: the master writes every few seconds
// while it plays, so it was probably killed (a clean stop marks the run "stopped").
constexpr double kQuietSeconds = 120;

std::string E(std::string_view text) {
  return html::Escape(text);
}

std::string UrlEncode(std::string_view text) {
  std::string out;
  for (const unsigned char c : text) {
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '-' || c == '.' || c == '_' || c == '~';
    if (plain) {
      out += static_cast<char>(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", c);
      out += hex;
    }
  }
  return out;
}

// A stored time as "12m 05s ago" that the page's script keeps counting; `now` is the
// status's time, so the first text agrees with the rest of the page.
std::string Ago(const std::string& at, const std::string& now) {
  const auto then = ParseTimestamp(at);
  const auto reference = ParseTimestamp(now);
  if (!then || !reference) {
    return E(at);
  }
  return "<time class=\"ago\" datetime=\"" + E(at) + "\" title=\"" + E(at) + "\">" +
         E(HumanDuration(*reference - *then)) + " ago</time>";
}

std::string StateBadge(const std::string& state) {
  const std::string kind =
      state == "running" || state == "stopped" || state == "finished" ? state : "other";
  return "<span class=\"state " + kind + "\">" + E(state) + "</span>";
}

std::string KindTag(const std::string& kind) {
  return "<span class=\"kind\">" + E(kind == "evaluate" ? "batch evaluation" : kind) + "</span>";
}

// Nothing written for a while by a run that says it is running.
std::string QuietWarning(const RunStatus& s) {
  if (s.state != "running" || !s.seconds_since_update || *s.seconds_since_update <= kQuietSeconds) {
    return "";
  }
  return " <span class=\"quiet\" title=\"the master writes every few seconds while it plays; "
         "it may have been killed\">nothing written for " +
         E(HumanDuration(std::chrono::duration<double>(*s.seconds_since_update))) + "</span>";
}

std::string Bar(int64_t done, int64_t failed, int64_t total) {
  if (total <= 0) {
    return "";
  }
  const double share = 100.0 * static_cast<double>(done) / static_cast<double>(total);
  const double failed_share = 100.0 * static_cast<double>(failed) / static_cast<double>(total);
  return fmt::format(
      "<div class=\"bar\" title=\"{:.1f}% done\"><span style=\"width:{:.2f}%\"></span>"
      "<span class=\"failed\" style=\"left:{:.2f}%;width:{:.2f}%\"></span></div>",
      share, share, share, failed_share);
}

std::string GamesText(const RunStatus& s) {
  std::string text = html::Grouped(s.games.done) + " of " + html::Grouped(s.games.total);
  if (s.budget) {
    text += " <span class=\"sub\">(" + html::Grouped(s.budget->used) + " of a budget of " +
            html::Grouped(s.budget->games) + ")</span>";
  }
  return text;
}

std::string EtaText(const RunStatus& s) {
  if (!s.eta) {
    return s.state == "finished" ? "done" : "";
  }
  if (s.eta->games == 0) {
    return "no games left";
  }
  if (!s.eta->seconds) {
    return "<span class=\"sub\" title=\"no game finished in the last 5 minutes\">no rate</span>";
  }
  return std::string(s.eta->at_most ? "&le; " : "&asymp; ") +
         E(HumanDuration(std::chrono::duration<double>(*s.eta->seconds))) +
         " <span class=\"sub\">(phase " + std::to_string(s.eta->phase) + ")</span>";
}

std::string BestText(const std::optional<TestRecord>& best) {
  if (!best) {
    return "";
  }
  return "<b>" + html::Signed(best->fitness.goal_diff, 5) + "</b> &plusmn; " +
         html::Fixed(best->fitness.std_error, 5) + " <span class=\"sub\">test " +
         std::to_string(best->index) + "</span>";
}

// Attempts that ended without a result, the master's cancellations aside.
int64_t FailureCount(const RunStatus& s) {
  int64_t total = 0;
  for (const auto& [result, count] : s.failures) {
    total += result == "cancelled" ? 0 : count;
  }
  return total;
}

// "lost 3, runner_error 2": the failed attempts by kind.
std::string FailureKinds(const RunStatus& s) {
  std::string kinds;
  for (const auto& [result, count] : s.failures) {
    if (result != "cancelled") {
      kinds += (kinds.empty() ? "" : ", ") + result + " " + std::to_string(count);
    }
  }
  return kinds;
}

std::string WhereText(const RunStatus& s) {
  if (!s.current) {
    return s.kind == "search" ? E(PhaseName(s.phase)) : "";
  }
  const CurrentTest& c = *s.current;
  std::string text = s.kind == "search" ? "phase " + std::to_string(c.phase) + ", " : "";
  text += (c.stored ? "last test " : "test ") + std::to_string(c.test);
  return E(text);
}

std::string Card(const std::string& label, const std::string& value, const std::string& detail,
                 const std::string& id = "") {
  return "<div class=\"card\"" + (id.empty() ? "" : " id=\"" + id + "\"") +
         "><div class=\"label\">" + label + "</div><div class=\"value\">" + value +
         "</div><div class=\"sub\">" + detail + "</div></div>\n";
}

int64_t BrokerCounter(const RunStatus& s, const char* key) {
  if (!s.broker || !s.broker->is_object() || !s.broker->contains(key) ||
      !(*s.broker)[key].is_number_integer()) {
    return 0;
  }
  return (*s.broker)[key].get<int64_t>();
}

std::string OpponentName(const RunSnapshot& run, int index) {
  return index >= 0 && static_cast<size_t>(index) < run.opponents.size() &&
                 !run.opponents[index].empty()
             ? run.opponents[index]
             : "#" + std::to_string(index);
}

std::string TestPath(const std::string& name, int64_t test) {
  return RunPath(name) + "/tests/" + std::to_string(test);
}

// --- the run page -------------------------------------------------------------------------

std::string RunHeader(const RunSnapshot& run) {
  const RunStatus& s = run.status;
  std::string out = "<header id=\"run-header\">\n<h1>" + E(s.name.empty() ? run.db : s.name) + " " +
                    StateBadge(s.state) + " " + KindTag(s.kind) +
                    "</h1>\n<p class=\"sub\">database <code>" + E(run.db) +
                    "</code> &middot; created " + Ago(s.created_at, s.now) +
                    " &middot; last write " + Ago(s.updated_at, s.now) + QuietWarning(s) + "</p>\n";
  if (s.current) {
    const CurrentTest& c = *s.current;
    const std::string what = c.stored               ? "Last test "
                             : s.state == "running" ? "Playing test "
                                                    : "Stopped in test ";
    out += "<div class=\"progress-line\" id=\"current-test\">" + what + std::to_string(c.test) +
           (s.kind == "search" ? " (phase " + std::to_string(c.phase) + ")" : "") +
           " <span class=\"design\">[" + E(c.design) + "]</span>: " + html::Grouped(c.games_done) +
           " of " + html::Grouped(c.games_asked) + " games" +
           (c.games_failed > 0
                ? ", <span class=\"error-text\">" + html::Grouped(c.games_failed) + " failed</span>"
                : "") +
           Bar(c.games_done, c.games_failed, c.games_asked) + "</div>\n";
  }
  if (s.state == "stopped") {
    out +=
        "<p class=\"note warn\">The master stopped before the end of the run; the same "
        "<code>dca-master</code> command resumes it.</p>\n";
  }
  return out + "</header>\n";
}

std::string Summary(const RunSnapshot& run) {
  const RunStatus& s = run.status;
  std::string out = "<div class=\"cards\" id=\"summary\">\n";
  out += Card("Games",
              "<span id=\"games-done\" data-value=\"" + std::to_string(s.games.done) + "\">" +
                  html::Grouped(s.games.done) + "</span>",
              "of " + html::Grouped(s.games.total) + " asked" +
                  (s.budget ? "; " + html::Grouped(s.budget->used) + " of a budget of " +
                                  html::Grouped(s.budget->games)
                            : std::string()) +
                  "; " + html::Grouped(s.games.queued()) + " queued, " +
                  html::Grouped(s.games.failed) + " failed" +
                  Bar(s.games.done, s.games.failed, s.games.total));
  if (s.state == "running") {
    out += Card("Games/s", E(FormatRate(s.games_per_s[1])),
                "last 5 min; " + E(FormatRate(s.games_per_s[0])) + " (1 min), " +
                    E(FormatRate(s.games_per_s[2])) + " (15 min)");
    out += Card("ETA", EtaText(s),
                s.eta && s.eta->games > 0 ? (s.eta->at_most ? "at most " : "about ") +
                                                html::Grouped(s.eta->games) + " games left"
                                          : std::string());
  }
  if (s.best) {
    out +=
        "<div class=\"card best\"><div class=\"label\">Best so far</div><div class=\"value\" "
        "id=\"best-design\">" +
        E(s.best->design.ToString()) + "</div><div>goal difference " + BestText(s.best) + ", " +
        html::Grouped(s.best->fitness.games) + " games</div></div>\n";
  }
  const int64_t slots = BrokerCounter(s, "slots"), busy = BrokerCounter(s, "busy");
  out += Card("Workers", std::to_string(s.workers.size()),
              "active in the last 5 min; " + std::to_string(busy) + " of " + std::to_string(slots) +
                  " slots busy" + (s.state == "running" ? "" : " when it stopped"));
  out += Card("Failures",
              FailureCount(s) > 0
                  ? "<span class=\"error-text\">" + html::Grouped(FailureCount(s)) + "</span>"
                  : std::string("0"),
              FailureCount(s) > 0 ? E(FailureKinds(s)) : "failed attempts");
  return out + "</div>\n";
}

std::string AnnealingSection(const RunSnapshot& run) {
  std::string out = "<section id=\"annealing\">\n<h2>Phase 2: temperature and acceptance</h2>\n";
  const std::string svg = report::AnnealingPlotSvg(run.tests);
  if (svg.empty()) {
    return out +
           "<p class=\"note\">Phase 2 has not played an annealing test yet.</p>\n</section>\n";
  }
  return out + "<div class=\"figure\">" + svg +
         "</div>\n<p class=\"legend\">The line is the temperature T of each annealing test, the "
         "points the probability P with which its candidate was accepted (Metropolis), "
         "coloured by the outcome.</p>\n</section>\n";
}

std::string WorkersSection(const RunSnapshot& run) {
  std::string out = "<section id=\"workers\">\n<h2>Workers</h2>\n";
  if (run.workers.empty()) {
    return out + "<p class=\"note\">No worker has taken a game yet.</p>\n</section>\n";
  }
  const auto now = ParseTimestamp(run.status.now);
  out +=
      "<table class=\"data\" id=\"workers-table\">\n<thead><tr><th>Worker</th><th>Host</th>"
      "<th class=\"num\">Slots</th><th class=\"num\">Leases</th><th class=\"num\">Games</th>"
      "<th class=\"num\">Failures</th><th>First lease</th><th>Last seen</th><th>State</th>"
      "</tr></thead>\n<tbody>\n";
  for (const WorkerLine& line : run.workers) {
    const WorkerTotals& w = line.totals;
    const auto seen = ParseTimestamp(line.last_seen());
    const bool active = now && seen && *now - *seen < std::chrono::minutes(kActiveWorkerWindowMin);
    std::string state;
    if (line.identity && line.identity->quarantined()) {
      state = "<span class=\"error-text\">quarantined " +
              Ago(line.identity->quarantined_at, run.status.now) +
              "</span>: " + E(line.identity->quarantine_reason);
    } else if (line.identity) {
      state = line.identity->authenticated ? "named by its key" : "named by its hello";
    }
    out += "<tr" + std::string(active ? "" : " class=\"added-no\"") + "><td>" + E(w.worker) +
           "</td><td>" + (line.identity ? E(line.identity->host) : "") + "</td><td class=\"num\">" +
           (w.slots ? std::to_string(*w.slots) : "") + "</td><td class=\"num\">" +
           html::Grouped(w.leases) + "</td><td class=\"num\">" + html::Grouped(w.games) +
           "</td><td class=\"num\">" +
           (w.failures > 0 ? "<span class=\"error-text\">" + html::Grouped(w.failures) + "</span>"
                           : "0") +
           "</td><td>" + E(ToTheSecond(w.first_leased_at)) + "</td><td>" +
           Ago(line.last_seen(), run.status.now) + "</td><td>" + state + "</td></tr>\n";
  }
  return out +
         "</tbody></table>\n<p class=\"legend\">Greyed: not heard of in the last 5 minutes. "
         "Slots are what the worker offered last; failures are its leases that ended without a "
         "result. State: whether the worker is named by a key of its own in authorized_workers "
         "or by what its hello said, and whether it is in quarantine; <code>dca-master "
         "release</code> takes it "
         "out. <code>dca-master workers</code> prints the same.</p>\n</section>\n";
}

std::string FailuresSection(const std::string& name, const RunSnapshot& run) {
  std::string out = "<section id=\"failures\">\n<h2>Latest failures</h2>\n";
  if (run.failures.empty()) {
    return out + "<p class=\"note\">No game has failed.</p>\n</section>\n";
  }
  out +=
      "<table class=\"data\" id=\"failures-table\">\n<thead><tr><th>When</th><th>Worker</th>"
      "<th class=\"num\">Test</th><th>Opponent</th><th class=\"num\">Game</th>"
      "<th class=\"num\">Attempt</th><th>Failure</th></tr></thead>\n<tbody>\n";
  for (const FailedAttempt& f : run.failures) {
    out += "<tr><td>" + Ago(f.ended_at, run.status.now) + "</td><td>" + E(f.attempt.worker) +
           "</td><td class=\"num\">" +
           (f.test >= 0
                ? "<a href=\"" + E(TestPath(name, f.test)) + "\">" + std::to_string(f.test) + "</a>"
                : std::to_string(f.test)) +
           "</td><td>" + E(OpponentName(run, f.opponent)) + "</td><td class=\"num\">" +
           std::to_string(f.game) + "</td><td class=\"num\">" + std::to_string(f.attempt.attempt) +
           "</td><td class=\"detail\">" + E(FailureReason(f.attempt)) + "</td></tr>\n";
  }
  return out + "</tbody></table>\n<p class=\"legend\">The " + std::to_string(kLatestFailures) +
         " latest attempts that ended without a result; <code>dca-master matches --status "
         "failed</code> lists the games that failed for good.</p>\n</section>\n";
}

std::string TournamentSection(const RunSnapshot& run) {
  std::string out = "<section id=\"tournament\">\n<h2>Round robin</h2>\n";
  if (!run.config) {
    return out + "<p class=\"note\">No config stored yet.</p>\n</section>\n";
  }
  const TournamentResults results = TournamentFromTotals(*run.config, run.outcomes);
  TournamentSummary summary;
  try {
    summary = Summarise(results);
  } catch (const std::invalid_argument&) {
    return out + "<p class=\"note\">No game has finished yet.</p>\n</section>\n";
  }
  const size_t n = results.teams.size();
  out += "<table class=\"data\" id=\"payoff-table\">\n<thead><tr><th>Row vs column</th>";
  for (const std::string& team : results.teams) {
    out += "<th class=\"num\">" + E(team) + "</th>";
  }
  out += "</tr></thead>\n<tbody>\n";
  for (size_t i = 0; i < n; ++i) {
    out += "<tr><th>" + E(results.teams[i]) + "</th>";
    for (size_t j = 0; j < n; ++j) {
      const int64_t games = results.pairs[i][j].games();
      out += i == j || games == 0
                 ? std::string("<td></td>")
                 : "<td class=\"num\" title=\"" + std::to_string(games) + " games\">" +
                       html::Signed(summary.payoff[i][j], 3) + " <span class=\"sub\">&plusmn; " +
                       html::Fixed(summary.std_error[i][j], 3) + "</span></td>";
    }
    out += "</tr>\n";
  }
  out +=
      "</tbody></table>\n<p class=\"legend\">Mean goal difference of the row team against the "
      "column team, &plusmn;1 standard error.</p>\n";
  out +=
      "<table class=\"data\" id=\"standings-table\">\n<thead><tr><th>Team</th>"
      "<th class=\"num\">Games</th><th class=\"num\">W / D / L</th><th class=\"num\">Points</th>"
      "<th class=\"num\">Goal diff.</th><th class=\"num\">Weight by points</th>"
      "<th class=\"num\">Nash weight</th></tr></thead>\n<tbody>\n";
  for (size_t i = 0; i < n; ++i) {
    const TeamRecord& r = summary.records[i];
    out += fmt::format(
        "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{} / {} / {}</td>"
        "<td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>"
        "<td class=\"num\">{}</td></tr>\n",
        E(results.teams[i]), html::Grouped(r.games), r.wins, r.draws, r.losses,
        html::Grouped(r.points), html::Signed(r.goal_diff, 3),
        html::Fixed(summary.points_weights[i], 4),
        i < summary.nash.weights.size() ? html::Fixed(summary.nash.weights[i], 4) : "");
  }
  return out + "</tbody></table>\n" +
         (summary.complete ? ""
                           : "<p class=\"note\">Not every pair has its games yet: the weights "
                             "will change.</p>\n") +
         "</section>\n";
}

report::RunView ViewOf(const RunSnapshot& run) {
  report::RunView view;
  view.db = run.db;
  view.state = run.status.state;
  view.config = run.config;
  view.progress = run.progress;
  view.broker = run.status.broker;
  view.tests = run.tests;
  view.constraints = run.constraints;
  view.weights = run.status.weights;
  view.jobs_done = run.status.games.done;
  view.jobs_failed = run.status.games.failed;
  view.jobs_queued = run.status.games.queued();
  view.breakdowns = BreakdownFromTotals(run.tests, run.outcomes, run.opponents.size());
  view.model = run.model;
  view.no_model = run.no_model;
  return view;
}

std::string Navigation(const std::vector<std::string>& crumbs) {
  std::string out = "<nav class=\"top\"><div class=\"inner\"><a class=\"brand\" href=\"/\">dca</a>";
  for (const std::string& crumb : crumbs) {
    out += "<span class=\"crumbs\">/ " + crumb + "</span>";
  }
  return out +
         "<span class=\"spacer\"></span><span class=\"live\" id=\"live\"></span></div></nav>\n";
}

std::string RunLink(const std::string& name) {
  return "<a href=\"" + E(RunPath(name)) + "\">" + E(name) + "</a>";
}

}  // namespace

std::string RunPath(const std::string& name) {
  return "/runs/" + UrlEncode(name);
}

Page RunsPage(const std::vector<RunLine>& runs, const std::string& source) {
  Page page;
  page.title = "dca runs";
  std::string out =
      "<section id=\"runs\">\n<h1>Runs</h1>\n<p class=\"sub\">" + E(source) + "</p>\n";
  if (runs.empty()) {
    page.sections.emplace_back(
        "runs", out +
                    "<p class=\"note\">No run database yet; runs appear here as they start."
                    "</p>\n</section>\n");
    return page;
  }
  out +=
      "<table class=\"data runs\" id=\"runs-table\">\n<thead><tr><th>Run</th><th>State</th>"
      "<th>Phase / test</th><th class=\"num\">Games done</th><th class=\"num\">Games/s</th>"
      "<th>ETA</th><th>Best so far</th><th class=\"num\">Failures</th><th>Last update</th>"
      "</tr></thead>\n<tbody>\n";
  for (const RunLine& line : runs) {
    out += "<tr data-run=\"" + E(line.run.name) + "\"><td class=\"name\">" + RunLink(line.run.name);
    if (!line.status) {
      out += "</td><td colspan=\"8\" class=\"error-text\">" + E(line.error) + "</td></tr>\n";
      continue;
    }
    const RunStatus& s = *line.status;
    out += "<br>" + KindTag(s.kind) +
           (s.name.empty() || s.name == line.run.name
                ? ""
                : " <span class=\"sub\">" + E(s.name) + "</span>") +
           "</td>";
    out += "<td>" + StateBadge(s.state) + "</td>";
    out += "<td>" + WhereText(s) + "</td>";
    out += "<td class=\"num\">" + GamesText(s) + Bar(s.games.done, s.games.failed, s.games.total) +
           "</td>";
    const bool running = s.state == "running";
    out += "<td class=\"num\">" + (running ? E(FormatRate(s.games_per_s[1])) : "") + "</td>";
    out += "<td>" + (running || s.state == "finished" ? EtaText(s) : "") + "</td>";
    out += "<td>" + BestText(s.best) + "</td>";
    out += "<td class=\"num\">" +
           (FailureCount(s) > 0 ? "<span class=\"error-text\" title=\"" + E(FailureKinds(s)) +
                                      "\">" + html::Grouped(FailureCount(s)) + "</span>"
                                : std::string("0")) +
           "</td>";
    out += "<td>" + Ago(s.updated_at, s.now) + QuietWarning(s) + "</td></tr>\n";
  }
  out +=
      "</tbody></table>\n<p class=\"legend\">Games done of those asked so far (a search asks "
      "for a test's games when it starts the test); games/s over the last 5 minutes; the ETA "
      "is that of the current phase, an upper bound in phase 1.</p>\n</section>\n";
  page.sections.emplace_back("runs", out);
  return page;
}

Page RunPage(const std::string& name, const RunSnapshot& run, const GraphLayout& layout) {
  Page page;
  const RunStatus& s = run.status;
  page.title = (s.name.empty() ? name : s.name) + " (" + s.state + ") - dca";
  page.crumbs = {RunLink(name)};
  const report::RunView view = ViewOf(run);
  const report::TestLink link = [&name](int test) { return TestPath(name, test); };
  page.sections.emplace_back("run-header", RunHeader(run));
  page.sections.emplace_back("summary", Summary(run));
  if (s.kind == "search") {
    page.sections.emplace_back("plot", report::PlotSection(view));
    if (std::any_of(run.tests.begin(), run.tests.end(),
                    [](const TestRecord& t) { return t.phase == 2; })) {
      page.sections.emplace_back("annealing", AnnealingSection(run));
    }
  }
  page.sections.emplace_back("tests", report::TestsSection(view, link));
  if (s.kind == "tournament") {
    page.sections.emplace_back("tournament", TournamentSection(run));
  } else {
    page.sections.emplace_back("per-opponent", report::OpponentsSection(view));
  }
  if (s.kind == "search") {
    const std::string dot = report::ConstraintDot(view);
    page.sections.emplace_back("constraints", report::ConstraintsSection(view, layout(dot)));
    page.sections.emplace_back("model", report::ModelSection(view));
  }
  page.sections.emplace_back("workers", WorkersSection(run));
  page.sections.emplace_back("failures", FailuresSection(name, run));
  page.sections.emplace_back("config", report::ConfigSection(view));
  return page;
}

Page TestPage(const GamesView& v) {
  const RunSnapshot& run = *v.run;
  Page page;
  page.title = "test " + std::to_string(v.test) + " of " + v.name + " - dca";
  page.crumbs = {RunLink(v.name), "test " + std::to_string(v.test)};
  const auto test = std::find_if(run.tests.begin(), run.tests.end(),
                                 [&](const TestRecord& t) { return t.index == v.test; });
  std::string header = "<header id=\"test-header\">\n<h1>Test " + std::to_string(v.test) +
                       " <span class=\"sub\">of " + RunLink(v.name) + "</span></h1>\n";
  if (test != run.tests.end()) {
    header += "<p>Design point <span class=\"design\">" + E(test->design.ToString()) +
              "</span>: goal difference <b>" + html::Signed(test->fitness.goal_diff, 5) +
              "</b> &plusmn; " + html::Fixed(test->fitness.std_error, 5) + " over " +
              html::Grouped(test->fitness.games) + " games" +
              (test->mark.empty() ? "" : ", mark " + E(test->mark)) +
              (test->note.empty() ? "" : " <span class=\"sub\">(" + E(test->note) + ")</span>") +
              "</p>\n";
  } else {
    header += "<p class=\"note\">The test is not finished: its games so far.</p>\n";
  }
  page.sections.emplace_back("test-header", header + "</header>\n");

  // Filters and pages as links with the query string of this page.
  const int64_t page_size = v.filter.limit.value_or(100);
  auto query = [&](int64_t offset) {
    std::string q = "?offset=" + std::to_string(offset);
    if (v.filter.opponent) {
      q += "&opponent=" + std::to_string(*v.filter.opponent);
    }
    if (v.filter.state) {
      q += "&status=" + UrlEncode(*v.filter.state);
    }
    return E(TestPath(v.name, v.test) + q);
  };
  std::string out = "<section id=\"games\">\n<h2>Games</h2>\n";
  out += "<form class=\"filters\" method=\"get\" action=\"" + E(TestPath(v.name, v.test)) +
         "\"><label>Opponent <select name=\"opponent\"><option value=\"\">all</option>";
  for (size_t o = 0; o < run.opponents.size(); ++o) {
    out += "<option value=\"" + std::to_string(o) + "\"" +
           (v.filter.opponent && *v.filter.opponent == static_cast<int>(o) ? " selected" : "") +
           ">" + E(OpponentName(run, static_cast<int>(o))) + "</option>";
  }
  out += "</select></label><label>Status <select name=\"status\"><option value=\"\">all</option>";
  for (const char* state : {"queued", "done", "failed"}) {
    out += std::string("<option") + (v.filter.state == state ? " selected" : "") + ">" + state +
           "</option>";
  }
  out += "</select></label><button type=\"submit\">Show</button></form>\n";
  const int64_t first = v.filter.offset;
  std::string pager = "<div class=\"pager\">";
  pager += fmt::format("<span class=\"sub\">games {} to {} of {}</span>",
                       v.matching == 0 ? 0 : first + 1, first + static_cast<int64_t>(v.jobs.size()),
                       html::Grouped(v.matching));
  if (first > 0) {
    pager +=
        "<a href=\"" + query(std::max<int64_t>(0, first - page_size)) + "\">&larr; previous</a>";
  }
  if (first + page_size < v.matching) {
    pager += "<a href=\"" + query(first + page_size) + "\">next &rarr;</a>";
  }
  pager += "</div>\n";
  out += pager;
  if (v.jobs.empty()) {
    out += "<p class=\"empty\">No game matches.</p>\n";
  } else {
    out += "<table class=\"data\" id=\"games-table\">\n<thead><tr>";
    for (const Column& column : MatchColumns()) {
      out += std::string("<th") + (column.right_aligned ? " class=\"num\"" : "") + ">" +
             E(column.header) + "</th>";
    }
    out += "</tr></thead>\n<tbody>\n";
    const std::vector<Column>& columns = MatchColumns();
    for (const JobRecord& job : v.jobs) {
      out +=
          "<tr class=\"status-" + E(job.state) + "\" data-job=\"" + std::to_string(job.id) + "\">";
      const std::vector<std::string> cells = MatchCells(job, run.opponents);
      for (size_t i = 0; i < cells.size(); ++i) {
        out += std::string("<td") + (columns[i].right_aligned ? " class=\"num\"" : "") + ">" +
               E(cells[i]) + "</td>";
      }
      out += "</tr>\n";
    }
    out += "</tbody></table>\n" + pager;
  }
  page.sections.emplace_back("games", out + "</section>\n");
  return page;
}

Page ErrorPage(int status, const std::string& message) {
  Page page;
  page.title = std::to_string(status) + " - dca";
  page.sections.emplace_back("error", "<section id=\"error\">\n<h1>" + std::to_string(status) +
                                          "</h1>\n<p class=\"note warn\">" + E(message) +
                                          "</p>\n<p><a href=\"/\">All runs</a></p>\n</section>\n");
  return page;
}

std::string Document(const Page& page, const std::string& live_url) {
  std::string out =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<meta name=\"generator\" content=\"dca-master serve\">\n<title>" +
      E(page.title) +
      "</title>\n<link rel=\"stylesheet\" href=\"/assets/dca.css\">\n"
      "<script src=\"/assets/dca.js\" defer></script>\n</head>\n<body" +
      (live_url.empty() ? "" : " data-live=\"" + E(live_url) + "\" data-interval=\"2000\"") +
      ">\n" + Navigation(page.crumbs) + "<main>\n";
  for (const auto& [id, html] : page.sections) {
    out += html;
  }
  return out +
         "<footer>dca-master serve: read-only; the same data for scripts under <a "
         "href=\"/api/runs\">/api/runs</a> and <a href=\"/metrics\">/metrics</a>.</footer>\n"
         "</main>\n</body>\n</html>\n";
}

std::string LiveJson(const Page& page) {
  json sections = json::object();
  for (const auto& [id, html] : page.sections) {
    sections[id] = html;
  }
  return json{{"title", page.title}, {"sections", sections}}.dump(-1, ' ', false,
                                                                  json::error_handler_t::replace);
}

}  // namespace dca::serve
