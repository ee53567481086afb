#include "master/report/sections.h"

#include <algorithm>

#include <spdlog/fmt/fmt.h>

#include "master/query/formats.h"
#include "master/report/html.h"
#include "master/report/plot.h"

namespace dca::report {

using nlohmann::json;

namespace {

// The page's style sheet. Numbers use tabular figures so columns of them line up; design
// points use a monospace font so equal ranks sit under each other from row to row.
constexpr std::string_view kStyle = R"css(
:root { --ink: #1d2733; --muted: #5b6673; --rule: #d9dee4; --head: #f2f4f7; --zebra: #fafbfc;
        --phase1: #1f5fa8; --phase2: #c45a00; --better: #1a7f37; --accepted: #8a6100;
        --rejected: #c62828; --best: #e9f6ec; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--ink); background: #ffffff; line-height: 1.45;
       font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
main { max-width: 1240px; margin: 0 auto; padding: 24px 28px 48px; }
h1 { font-size: 26px; margin: 0 0 4px; }
h2 { font-size: 19px; margin: 36px 0 10px; padding-bottom: 4px; border-bottom: 2px solid var(--rule); }
h3 { font-size: 15px; margin: 0 0 6px; }
p { margin: 6px 0; }
code, .design, pre { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; }
.design { white-space: nowrap; font-size: 13px; }
.sub { color: var(--muted); }
.state { display: inline-block; font-size: 13px; font-weight: 600; padding: 2px 10px;
         border-radius: 10px; vertical-align: middle; margin-left: 8px; }
.state.finished { background: #e3f3e6; color: #145c2b; }
.state.running { background: #fff3d6; color: #7a5200; }
.state.stopped { background: #fde8e8; color: #8a1c1c; }
.state.other { background: #eceff3; color: var(--muted); }
.cards { display: flex; flex-wrap: wrap; gap: 12px; margin: 18px 0 0; }
.card { border: 1px solid var(--rule); border-radius: 6px; padding: 10px 14px; min-width: 150px; }
.card .label { color: var(--muted); font-size: 12px; text-transform: uppercase; letter-spacing: .04em; }
.card .value { font-size: 20px; font-weight: 600; font-variant-numeric: tabular-nums; }
.card.best { flex: 1 1 420px; border-color: #9fd3ad; background: var(--best); }
.card.best .value { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 19px; }
.note { background: #f6f8fa; border-left: 4px solid #9aa7b4; padding: 8px 12px; margin: 8px 0;
        color: #33404d; }
.note.warn { border-left-color: #d4a017; background: #fffaeb; }
.columns { display: flex; flex-wrap: wrap; gap: 28px; align-items: flex-start; }
table { border-collapse: collapse; font-variant-numeric: tabular-nums; }
th, td { padding: 3px 9px; border-bottom: 1px solid var(--rule); text-align: left; vertical-align: baseline; }
thead th { background: var(--head); border-bottom: 2px solid #c3cad2; font-weight: 600; white-space: nowrap; }
tbody tr:nth-child(even) td { background: var(--zebra); }
td.num, th.num { text-align: right; white-space: nowrap; }
td.center, th.center { text-align: center; }
table.kv th { background: none; border-bottom: 1px solid var(--rule); font-weight: 600;
              color: var(--muted); white-space: nowrap; }
table.kv tbody tr:nth-child(even) td { background: none; }
table.kv thead th { background: var(--head); color: var(--ink); border-bottom: 2px solid #c3cad2; }
table.data { width: 100%; }
tr.best td { background: var(--best) !important; font-weight: 600; }
tr.phase-start td { border-top: 2px solid var(--phase2); }
.phase { display: inline-block; min-width: 18px; text-align: center; border-radius: 3px; color: #fff;
         font-size: 12px; font-weight: 600; padding: 0 5px; }
.phase.p1 { background: var(--phase1); }
.phase.p2 { background: var(--phase2); }
.mark { font-weight: 700; font-size: 15px; }
.mark.m-better { color: var(--better); }
.mark.m-accepted { color: var(--accepted); }
.mark.m-rejected { color: var(--rejected); }
td.note-cell { color: var(--muted); font-size: 13px; }
.legend { color: var(--muted); font-size: 13px; margin: 6px 0 0; }
.figure { border: 1px solid var(--rule); border-radius: 6px; padding: 8px; background: #fff; }
svg.plot { display: block; width: 100%; height: auto; }
.graph { display: flex; justify-content: center; }
.graph svg { max-width: 100%; height: auto; }
tr.added-no td { color: var(--muted); }
th.group { text-align: center; border-left: 2px solid #c3cad2; }
td.group-start, th.group-start { border-left: 2px solid #c3cad2; }
pre { background: #f6f8fa; border: 1px solid var(--rule); padding: 10px; overflow-x: auto; font-size: 13px; }
footer { margin-top: 40px; color: var(--muted); font-size: 12px; border-top: 1px solid var(--rule); padding-top: 8px; }
@media print { main { max-width: none; } h2 { break-after: avoid; } tr { break-inside: avoid; } }
)css";

std::vector<std::string> OpponentNames(const RunView& run) {
  std::vector<std::string> names;
  if (const json* opponents = Find(run.config, {"opponents"}); opponents && opponents->is_array()) {
    for (const json& o : *opponents) {
      names.push_back(o.contains("name") && o["name"].is_string()
                          ? o["name"].get<std::string>()
                          : "opponent " + std::to_string(names.size()));
    }
  }
  return names;
}

std::string MarkHtml(const std::string& mark) {
  if (mark.empty()) {
    return "";
  }
  const char* kind = mark == "*" ? "m-better" : mark == "a" ? "m-accepted" : "m-rejected";
  return fmt::format(R"(<span class="mark {}">{}</span>)", kind, html::Escape(mark));
}

std::string PhaseHtml(int phase) {
  return fmt::format(R"(<span class="phase p{}" title="phase {}">{}</span>)", phase == 2 ? 2 : 1,
                     phase, phase);
}

// A table row of (class, already escaped HTML) cells.
std::string Row(std::initializer_list<std::pair<std::string, std::string>> cells) {
  std::string row = "<tr>";
  for (const auto& [cls, content] : cells) {
    row += cls.empty() ? "<td>" : "<td class=\"" + cls + "\">";
    row += content + "</td>";
  }
  return row + "</tr>\n";
}

std::string KeyValue(const std::string& key, const std::string& value_html) {
  return "<tr><th>" + html::Escape(key) + "</th><td>" + value_html + "</td></tr>\n";
}

}  // namespace

std::string_view StyleSheet() {
  return kStyle;
}

// The value at a path of object keys, or nullptr if any step is missing: a stored config
// comes from some dca version and the page must show what is there.
const json* Find(const std::optional<json>& root, std::initializer_list<const char*> path) {
  if (!root) {
    return nullptr;
  }
  const json* node = &*root;
  for (const char* key : path) {
    if (!node->is_object() || !node->contains(key)) {
      return nullptr;
    }
    node = &(*node)[key];
  }
  return node;
}

// A config value as the page prints it: text as is, numbers as JSON writes them, arrays
// space-separated (design points), booleans as yes/no. Not escaped.
std::string Plain(const json* value) {
  if (value == nullptr || value->is_null()) {
    return "";
  }
  if (value->is_string()) {
    return value->get<std::string>();
  }
  if (value->is_boolean()) {
    return value->get<bool>() ? "yes" : "no";
  }
  if (value->is_array()) {
    std::string text;
    for (const json& item : *value) {
      text += (text.empty() ? "" : " ") + Plain(&item);
    }
    return text;
  }
  return value->dump();
}

// Plain, with game counts grouped as the tables print them ("16 000"); seeds and other
// identifiers stay as they were written.
std::string Count(const json* value) {
  if (value != nullptr && value->is_number_integer()) {
    return html::Grouped(value->get<long long>());
  }
  return Plain(value);
}

std::string ConfigSection(const RunView& run) {
  std::string out = "<section id=\"config\">\n<h2>Configuration</h2>\n";
  if (!run.config) {
    return out + "<p class=\"note\">The database holds no config yet.</p>\n</section>\n";
  }
  out += "<div class=\"columns\">\n";

  out += "<div><h3>Run</h3><table class=\"kv\">\n";
  out += KeyValue("Name", html::Escape(Plain(Find(run.config, {"run", "name"}))));
  out += KeyValue("Seed", html::Escape(Plain(Find(run.config, {"run", "seed"}))));
  std::string evaluation = Plain(Find(run.config, {"evaluation", "kind"}));
  if (const json* table = Find(run.config, {"evaluation", "table"})) {
    evaluation += " (" + Plain(table) + ")";
  }
  out += KeyValue("Evaluation", html::Escape(evaluation));
  out += KeyValue("Alternate sides",
                  html::Escape(Plain(Find(run.config, {"evaluation", "alternate_sides"}))));
  out += KeyValue("Elements", "<span class=\"design\">" +
                                  html::Escape(Plain(Find(run.config, {"design", "elements"}))) +
                                  "</span>");
  out += KeyValue("Initial design point",
                  "<span class=\"design\">" +
                      html::Escape(Plain(Find(run.config, {"design", "initial"}))) + "</span>");
  out += "</table></div>\n";

  // Opponents with their weights and the share of the fitness each weight amounts to.
  out +=
      "<div><h3>Opponents</h3><table class=\"data-small\" id=\"opponents-config\">\n"
      "<thead><tr><th class=\"num\">#</th><th>Name</th><th class=\"num\">Weight</th>"
      "<th class=\"num\">Share of fitness</th></tr></thead><tbody>\n";
  if (const json* opponents = Find(run.config, {"opponents"}); opponents && opponents->is_array()) {
    double total = 0;
    for (const json& o : *opponents) {
      total += o.value("weight", 1.0);
    }
    int index = 0;
    for (const json& o : *opponents) {
      const double weight = o.value("weight", 1.0);
      out += Row({{"num", std::to_string(index++)},
                  {"", html::Escape(o.value("name", std::string()))},
                  {"num", html::Escape(Plain(o.contains("weight") ? &o["weight"] : nullptr))},
                  {"num", total > 0 ? html::Fixed(100 * weight / total, 1) + "&thinsp;%" : ""}});
    }
  }
  out += "</tbody></table></div>\n";

  // Budgets of both phases side by side, as the search spends them. Game counts are per
  // opponent of the pool (docs/configuration.md).
  auto value = [&](std::initializer_list<const char*> path) {
    return html::Escape(Count(Find(run.config, path)));
  };
  const json* enabled = Find(run.config, {"search", "phase2", "enabled"});
  const bool phase2 = !(enabled && enabled->is_boolean() && !enabled->get<bool>());
  std::string temperature;
  const json* t_start = Find(run.config, {"search", "phase2", "t_start"});
  const json* t_step = Find(run.config, {"search", "phase2", "t_step"});
  const json* tests = Find(run.config, {"search", "phase2", "tests"});
  if (t_start && t_step && tests && t_start->is_number() && t_step->is_number() &&
      tests->is_number_integer()) {
    const double first = t_start->get<double>();
    const double last = first - (tests->get<int>() - 1) * t_step->get<double>();
    temperature = html::Escape(fmt::format("{} to {}, step {}", html::Fixed(first, 2),
                                           html::Fixed(last, 2), Plain(t_step)));
  }
  // Without phase 2 the table has one column and no annealing rows.
  auto budget = [&](const std::string& key, const std::string& first, const std::string& second) {
    out += "<tr><th>" + key + "</th><td class=\"num\">" + first + "</td>" +
           (phase2 ? "<td class=\"num\">" + second + "</td>" : "") + "</tr>\n";
  };
  out +=
      "<div><h3>Search budget</h3><table class=\"kv\" id=\"budget\">\n<thead><tr><th></th>"
      "<th class=\"num\">Phase 1</th>" +
      std::string(phase2 ? "<th class=\"num\">Phase 2</th>" : "") + "</tr></thead>\n<tbody>\n";
  budget("Games of the first test, per opponent",
         value({"search", "phase1", "initial_games"}) + " <span class=\"sub\">(initial)</span>",
         value({"search", "phase2", "reevaluate_games"}) +
             " <span class=\"sub\">(re-evaluation)</span>");
  budget("Games of every other test, per opponent", value({"search", "phase1", "games"}),
         value({"search", "phase2", "games"}));
  budget("Tests", "<span class=\"sub\">as the scans need</span>",
         value({"search", "phase2", "tests"}));
  budget("Constraint threshold k (std. errors)", value({"search", "phase1", "threshold_se"}), "");
  if (phase2) {
    budget("Temperature T", "", temperature);
    budget("Largest insertion shift at the start", "",
           value({"search", "phase2", "max_shift_at_start"}));
  }
  out += "</tbody></table>";
  if (!phase2) {
    out += "<p class=\"sub\">Phase 2 (annealing) is disabled in this config.</p>";
  }
  out += "</div>\n";
  return out + "</div>\n</section>\n";
}

std::string PlotSection(const RunView& run) {
  std::string out = "<section id=\"plot\">\n<h2>Goal difference per test</h2>\n";
  if (run.tests.empty()) {
    return out + "<p class=\"note\">No test has finished yet.</p>\n</section>\n";
  }
  out += "<div class=\"figure\">" + GoalDiffPlotSvg(run.tests) + "</div>\n";
  out +=
      "<p class=\"legend\">Each point is one test: its mean goal difference with a bar of "
      "&plusmn;1 standard error. Hover over a point for its design point. The dashed line is "
      "the search's best so far; it starts again with phase 2, which re-evaluates the "
      "phase-1 best with more games.</p>\n";
  if (!run.weights.empty()) {
    out += "<h3 id=\"weights\">Dynamic Nash weights</h3>\n<div class=\"figure\">" +
           WeightsPlotSvg(run.weights, OpponentNames(run), static_cast<int>(run.tests.size())) +
           "</div>\n";
    out += fmt::format(
        "<p class=\"legend\">The opponents' weights of the Nash equilibrium of their round robin "
        "and the search's best design point, re-solved each time the best moved ({} times). "
        "Every test's goal difference above is under the latest weights; the tests table "
        "names the weights each test was decided under. Hover over a dashed line for the "
        "weights from that test on.</p>\n",
        run.weights.size() - 1);
  }
  return out + "</section>\n";
}

std::string ModelSection(const RunView& run) {
  std::string out = "<section id=\"model\">\n<h2>Fitness model</h2>\n";
  if (!run.model || !run.model->model.identified()) {
    const std::string why =
        run.model ? "too few shared game indices identify it yet" : run.no_model;
    return out + "<p class=\"note\">No model of this run: " + html::Escape(why) +
           ".</p>\n</section>\n";
  }
  const FitnessModel& model = run.model->model;
  const std::vector<Element>& elements = model.elements();
  const int ranks = static_cast<int>(elements.size());
  double largest = 0.0;
  for (Element e : elements) {
    for (int r = 1; r <= ranks; ++r) {
      largest = std::max(largest, std::abs(model.Effect(e, r).mean));
    }
  }
  out += fmt::format(
      "<p>f(d) = sum over ranks r of v<sub>r</sub> u<sub>d[r]</sub>, fitted to {} game indices of "
      "{} tests with each game index as a block; residual sd {} goals per game; {}% of the tests "
      "within two standard errors of the fit (<code>dca-master model</code>).</p>\n",
      html::Grouped(model.games()), run.model->tests.size(), html::Fixed(model.residual_sd(), 3),
      html::Fixed(100.0 * model.ShareWithinTwoErrors(), 0));
  out += "<table class=\"data heat\" id=\"model-effects\">\n<thead><tr><th>Element</th>";
  for (int r = 1; r <= ranks; ++r) {
    out += fmt::format("<th class=\"num\">rank {}</th>", r);
  }
  out += "</tr></thead>\n<tbody>\n";
  for (Element e : elements) {
    out += fmt::format("<tr><th>{}</th>", e);
    for (int r = 1; r <= ranks; ++r) {
      const Estimate effect = model.Effect(e, r);
      // Blue for a gain, red for a loss, as strong as the effect against the largest.
      const double strength = largest > 0.0 ? std::abs(effect.mean) / largest : 0.0;
      out += fmt::format(
          "<td class=\"num\" style=\"background: rgba({}, {:.2f})\" title=\"element {} at rank "
          "{}: {} (se {})\">{}</td>",
          effect.mean >= 0.0 ? "33, 102, 172" : "178, 24, 43", 0.7 * strength, e, r,
          html::Signed(effect.mean, 3), html::Fixed(effect.std_error, 3),
          html::Signed(effect.mean, 3));
    }
    out += "</tr>\n";
  }
  out += "</tbody></table>\n";
  const RunModel& m = *run.model;
  out += "<p>The model's best design point: <span class=\"design\">" +
         html::Escape(model.Best().ToString()) + "</span>, predicted " +
         html::Signed(m.best_over_initial.mean, 4) + " (se " +
         html::Fixed(m.best_over_initial.std_error, 4) + ") over test 0 and " +
         html::Signed(m.best_over_answer.mean, 4) + " (se " +
         html::Fixed(m.best_over_answer.std_error, 4) + ") over test " + std::to_string(m.answer) +
         ", the run's answer.</p>\n";
  out +=
      "<details><summary>Each test's mean, measured and predicted</summary>\n"
      "<table class=\"data\" id=\"model-tests\">\n<thead><tr><th class=\"num\">Test</th>"
      "<th>Assignment</th><th class=\"num\">Measured</th><th class=\"num\">Predicted</th>"
      "<th class=\"num\">Std. error</th><th class=\"center\">Within 2 se</th></tr></thead>\n"
      "<tbody>\n";
  const std::vector<FitnessModel::TestFit>& fits = model.test_fits();
  for (size_t t = 0; t < fits.size() && t < m.tests.size(); ++t) {
    if (fits[t].std_error <= 0.0) {
      continue;  // no games stored
    }
    out += fmt::format(
        "<tr><td class=\"num\">{}</td><td class=\"design\">{}</td><td class=\"num\">{}</td>"
        "<td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"center\">{}</td></tr>\n",
        m.tests[t].index, html::Escape(m.tests[t].design.ToString()),
        html::Fixed(fits[t].measured, 4), html::Fixed(fits[t].predicted, 4),
        html::Fixed(fits[t].std_error, 4), fits[t].within_two_errors() ? "yes" : "no");
  }
  return out + "</tbody></table>\n</details>\n</section>\n";
}

std::string TestsSection(const RunView& run, const TestLink& link) {
  std::string out = "<section id=\"tests\">\n<h2>Tests</h2>\n";
  if (run.tests.empty()) {
    return out + "<p class=\"note\">No test has finished yet.</p>\n</section>\n";
  }
  const TestRecord* best = BestOfLatestPhase(run.tests);
  out +=
      "<table class=\"data\" id=\"tests-table\">\n<thead><tr><th class=\"num\">Test</th>"
      "<th class=\"center\">Phase</th><th>Assignment</th><th class=\"num\">Games</th>"
      "<th class=\"num\">Goal diff.</th><th class=\"num\">Std. error</th>"
      "<th class=\"num\">T</th><th class=\"num\">P</th><th class=\"center\">Mark</th>"
      "<th>Note</th>" +
      std::string(run.weights.empty() ? "" : "<th class=\"num\">Weights</th>") +
      "</tr></thead>\n<tbody>\n";
  for (size_t i = 0; i < run.tests.size(); ++i) {
    const TestRecord& test = run.tests[i];
    std::string classes;
    if (&test == best) {
      classes += " best";
    }
    if (i > 0 && test.phase != run.tests[i - 1].phase) {
      classes += " phase-start";
    }
    out += fmt::format("<tr data-test=\"{}\"{}>", test.index,
                       classes.empty() ? "" : " class=\"" + classes.substr(1) + "\"");
    const std::string href = link ? link(test.index) : "";
    out += href.empty() ? fmt::format("<td class=\"num\">{}</td>", test.index)
                        : fmt::format("<td class=\"num\"><a href=\"{}\">{}</a></td>",
                                      html::Escape(href), test.index);
    out += "<td class=\"center\">" + PhaseHtml(test.phase) + "</td>";
    out += "<td class=\"design\">" + html::Escape(test.design.ToString()) + "</td>";
    out += "<td class=\"num\">" + html::Grouped(test.fitness.games) + "</td>";
    out += "<td class=\"num\">" + html::Fixed(test.fitness.goal_diff, 5) + "</td>";
    out += "<td class=\"num\">" + html::Fixed(test.fitness.std_error, 5) + "</td>";
    out += "<td class=\"num\">" + html::FixedOrBlank(test.temperature, 2) + "</td>";
    out += "<td class=\"num\">" + html::FixedOrBlank(test.acceptance, 5) + "</td>";
    out += "<td class=\"center\">" + MarkHtml(test.mark) + "</td>";
    out += "<td class=\"note-cell\">" + html::Escape(test.note) + "</td>";
    if (!run.weights.empty()) {
      out += fmt::format("<td class=\"num\">{}</td>", WeightsOfTest(run.weights, test.index));
    }
    out += "</tr>\n";
  }
  out += "</tbody></table>\n";
  out += fmt::format(
      "<p class=\"legend\">Marks: {} better (phase 1: a new best; phase 2: accepted and better "
      "than the current point), {} accepted though worse, {} rejected. T is the annealing "
      "temperature and P the probability of accepting the candidate. The highlighted row is "
      "the best design point (test {}).</p>\n",
      MarkHtml("*"), MarkHtml("a"), MarkHtml("r"), best->index);
  if (!run.weights.empty()) {
    out += fmt::format(
        "<p class=\"legend\">Goal differences are under the dynamic Nash weights {}, the "
        "latest; Weights names those each test was decided under.</p>\n",
        run.weights.back().number);
  }
  return out + "</section>\n";
}

std::string OpponentsSection(const RunView& run) {
  std::string out = "<section id=\"per-opponent\">\n<h2>Results per opponent</h2>\n";
  if (run.tests.empty()) {
    return out + "<p class=\"note\">No test has finished yet.</p>\n</section>\n";
  }
  if (run.jobs_done + run.jobs_queued + run.jobs_failed == 0) {
    const std::string kind = Plain(Find(run.config, {"evaluation", "kind"}));
    const std::string why =
        kind == "table"
            ? "This run replayed recorded results (evaluation kind <code>table</code>), which "
              "give each test's pooled fitness only"
            : "This run played its games inside the master (<code>--in-process</code>) and "
              "stored each test's pooled fitness only";
    return out + "<p class=\"note\" id=\"no-jobs\">" + why +
           ", so the database holds no individual games to break down by opponent. Runs with "
           "workers (<code>--local-workers</code> or <code>--bind</code>) store every game.</p>\n"
           "</section>\n";
  }
  std::vector<std::string> names = OpponentNames(run);
  const std::vector<TestBreakdown>& breakdowns = run.breakdowns;
  size_t columns = names.size();
  bool any_unfinished = false;
  for (const TestBreakdown& b : breakdowns) {
    columns = std::max(columns, b.opponents.size());
    any_unfinished = any_unfinished || b.failed > 0 || b.pending > 0;
  }
  while (names.size() < columns) {
    names.push_back("opponent " + std::to_string(names.size()));
  }
  std::vector<std::string> weights(columns);
  if (const json* opponents = Find(run.config, {"opponents"}); opponents && opponents->is_array()) {
    for (size_t o = 0; o < opponents->size() && o < columns; ++o) {
      weights[o] = Plain((*opponents)[o].contains("weight") ? &(*opponents)[o]["weight"] : nullptr);
    }
  }

  out +=
      "<p>Computed from the games stored for each test: mean goal difference of the "
      "optimised team, its standard error, games and wins / draws / losses against each "
      "opponent. The pooled goal difference weights the opponents as the config does.</p>\n";
  out +=
      "<table class=\"data\" id=\"opponents-table\">\n<thead>\n<tr><th rowspan=\"2\" "
      "class=\"num\">Test</th><th rowspan=\"2\" class=\"num\">Pooled</th>";
  for (size_t o = 0; o < columns; ++o) {
    out += "<th colspan=\"4\" class=\"group\">" + html::Escape(names[o]) +
           (weights[o].empty()
                ? ""
                : " <span class=\"sub\">(weight " + html::Escape(weights[o]) + ")</span>") +
           "</th>";
  }
  if (any_unfinished) {
    out += "<th rowspan=\"2\" class=\"num group\">Not played</th>";
  }
  out += "</tr>\n<tr>";
  for (size_t o = 0; o < columns; ++o) {
    out +=
        "<th class=\"num group-start\">Goal diff.</th><th class=\"num\">Std. error</th>"
        "<th class=\"num\">Games</th><th class=\"num\">W / D / L</th>";
  }
  out += "</tr>\n</thead>\n<tbody>\n";
  for (size_t i = 0; i < breakdowns.size(); ++i) {
    const TestBreakdown& b = breakdowns[i];
    out += fmt::format("<tr data-test=\"{}\"><td class=\"num\">{}</td><td class=\"num\">{}</td>",
                       b.test, b.test, html::Fixed(run.tests[i].fitness.goal_diff, 5));
    for (size_t o = 0; o < columns; ++o) {
      if (o >= b.opponents.size() || b.opponents[o].games() == 0) {
        out += "<td class=\"num group-start\"></td><td></td><td class=\"num\">0</td><td></td>";
        continue;
      }
      const OpponentResult& r = b.opponents[o];
      out += "<td class=\"num group-start\">" + html::Fixed(r.goal_diff.mean(), 5) + "</td>";
      out += "<td class=\"num\">" + html::Fixed(r.goal_diff.std_error(), 5) + "</td>";
      out += "<td class=\"num\">" + html::Grouped(r.games()) + "</td>";
      out += fmt::format("<td class=\"num\">{} / {} / {}</td>", r.wins, r.draws, r.losses);
    }
    if (any_unfinished) {
      std::string missing;
      if (b.pending > 0) {
        missing += std::to_string(b.pending) + " queued";
      }
      if (b.failed > 0) {
        missing += (missing.empty() ? "" : ", ") + std::to_string(b.failed) + " failed";
      }
      out += "<td class=\"num group-start\">" + missing + "</td>";
    }
    out += "</tr>\n";
  }
  out += "</tbody></table>\n";
  return out + "</section>\n";
}

std::string ConstraintDot(const RunView& run) {
  return FormatConstraints(run.constraints, Format::kDot);
}

GraphvizSvg LayOutConstraints(std::string_view dot, std::string_view dot_program,
                              std::chrono::milliseconds timeout) {
  // Default looks for what the DOT text leaves open; its own attributes (red edges) win.
  static const std::vector<std::string> kStyle = {
      "-Gbgcolor=transparent", "-Gnodesep=0.4",    "-Granksep=0.45",      "-Nfontname=DejaVu Sans",
      "-Nfontsize=13",         "-Nstyle=filled",   "-Nfillcolor=#e8f0fb", "-Ncolor=#1f5fa8",
      "-Nwidth=0.42",          "-Nfixedsize=true", "-Ecolor=#4a5562",     "-Earrowsize=0.7"};
  return RenderDot(dot, dot_program, kStyle, timeout);
}

std::string ConstraintsSection(const RunView& run, const GraphvizSvg& graph) {
  std::string out = "<section id=\"constraints\">\n<h2>Constraint graph</h2>\n";
  std::vector<const InducedConstraint*> added;
  for (const InducedConstraint& c : run.constraints) {
    if (c.added) {
      added.push_back(&c);
    }
  }
  if (added.empty()) {
    return out + "<p class=\"note\">No constraint has been induced.</p>\n</section>\n";
  }
  out +=
      "<p>The partial order of the induced constraints: an arrow <i>i</i> &rarr; <i>j</i> "
      "means &rho;(<i>i</i>) &lt; &rho;(<i>j</i>), element <i>i</i> gets the better player "
      "type. Arrows implied by others are left out (transitive reduction); red arrows lie "
      "on a cycle of contradicting constraints.</p>\n";
  const std::string dot = ConstraintDot(run);
  if (dot.find("[color=red]") != std::string::npos) {
    out +=
        "<p class=\"note warn\" id=\"contradictions\">The constraints contradict each other "
        "(the red cycle): no design point satisfies all of them, and phase 2 can only keep "
        "the number it violates from rising.</p>\n";
  }
  if (graph.svg) {
    out += "<div class=\"figure graph\" id=\"constraint-graph\">" + *graph.svg + "</div>\n";
  } else {
    out += "<p class=\"note warn\" id=\"graphviz-missing\">" + html::Escape(graph.problem) +
           "</p>\n<pre id=\"constraint-dot\">" + html::Escape(dot) + "</pre>\n";
  }

  out += "<h3 style=\"margin-top:16px\">Induced constraints, in the order of inducing</h3>\n";
  out +=
      "<table id=\"constraints-table\">\n<thead><tr><th class=\"num\">#</th>"
      "<th>Constraint</th><th class=\"num\">Better test</th><th class=\"num\">Worse test</th>"
      "<th class=\"num\">Difference</th><th class=\"num\">Threshold</th><th>In the set</th>"
      "</tr></thead>\n<tbody>\n";
  // A record that did not enter the set repeats an earlier one or contradicts it (the set
  // refuses a reverse constraint); the table says which, by the earlier one's number.
  auto why_not = [&](size_t i) -> std::string {
    const Constraint& c = run.constraints[i].constraint;
    for (size_t j = 0; j < i; ++j) {
      const InducedConstraint& earlier = run.constraints[j];
      if (!earlier.added) {
        continue;
      }
      if (earlier.constraint == c) {
        return fmt::format("no, the same as #{}", j + 1);
      }
      if (earlier.constraint.before == c.after && earlier.constraint.after == c.before) {
        return fmt::format("no, contradicts #{}", j + 1);
      }
    }
    return "no";
  };
  for (size_t i = 0; i < run.constraints.size(); ++i) {
    const InducedConstraint& c = run.constraints[i];
    out += fmt::format(
        "<tr{}><td class=\"num\">{}</td><td>&rho;({}) &lt; &rho;({})</td><td class=\"num\">{}</td>"
        "<td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td>"
        "</tr>\n",
        c.added ? "" : " class=\"added-no\"", i + 1, c.constraint.before, c.constraint.after,
        c.test_better, c.test_worse, html::Fixed(c.difference, 5), html::Fixed(c.threshold, 5),
        c.added ? std::string("yes") : why_not(i));
  }
  out += "</tbody></table>\n";
  return out + "</section>\n";
}
}  // namespace dca::report
