// The parts of `dca-master report`: escaping, number formats, axis ticks, running a filter
// program, Graphviz, the atomic write, and the page rendered from a hand-made run database.
#include <sys/stat.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "master/report/graphviz.h"
#include "master/report/html.h"
#include "master/report/opponents.h"
#include "master/report/plot.h"
#include "master/report/report.h"
#include "master/store/run_store.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

size_t Count(const std::string& text, const std::string& what) {
  size_t count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
    ++count;
  }
  return count;
}

TestRecord MakeTest(int index, int phase, std::vector<Element> order, double goal_diff,
                    double std_error, std::string mark = "") {
  TestRecord test;
  test.index = index;
  test.phase = phase;
  test.design = DesignPoint(std::move(order));
  test.fitness.goal_diff = goal_diff;
  test.fitness.std_error = std_error;
  test.fitness.games = 100;
  test.mark = std::move(mark);
  return test;
}

TEST(HtmlTest, EscapesEveryCharacterThatCouldEndTextOrAnAttribute) {
  EXPECT_EQ(html::Escape(R"(<b class="x">Tom & Jerry's</b>)"),
            "&lt;b class=&quot;x&quot;&gt;Tom &amp; Jerry&#39;s&lt;/b&gt;");
  EXPECT_EQ(html::Escape("plain 2 3 5"), "plain 2 3 5");
  EXPECT_EQ(html::Escape(""), "");
}

TEST(HtmlTest, FormatsNumbersAsTheTablesDo) {
  EXPECT_EQ(html::Fixed(-4.171444, 5), "-4.17144");
  EXPECT_EQ(html::Fixed(-0.000001, 5), "0.00000");  // no sign without a digit to carry it
  EXPECT_EQ(html::Signed(0.12, 5), "+0.12000");
  EXPECT_EQ(html::Signed(-0.12, 2), "-0.12");
  EXPECT_EQ(html::Signed(0.0, 2), "0.00");
  EXPECT_EQ(html::FixedOrBlank(std::nullopt, 2), "");
  EXPECT_EQ(html::FixedOrBlank(0.1, 2), "0.10");
  EXPECT_EQ(html::Grouped(2000), "2000");
  EXPECT_EQ(html::Grouped(16000), "16\u202f000");
  EXPECT_EQ(html::Grouped(1234567), "1\u202f234\u202f567");
  EXPECT_EQ(html::Grouped(-16000), "-16\u202f000");
}

TEST(PlotTest, TicksAreRoundAndCoverTheRange) {
  const report::Ticks ticks = report::NiceTicks(-4.3, -3.1, 9, false);
  EXPECT_DOUBLE_EQ(ticks.step, 0.2);
  EXPECT_LE(ticks.lo, -4.3);
  EXPECT_GE(ticks.hi, -3.1);
  EXPECT_LE(ticks.values.size(), 9u);
  EXPECT_EQ(ticks.decimals, 1);
  EXPECT_NEAR(ticks.values.front(), -4.4, 1e-9);
  EXPECT_NEAR(ticks.values.back(), -3.0, 1e-9);

  const report::Ticks quarter = report::NiceTicks(0, 20, 9, false);
  EXPECT_DOUBLE_EQ(quarter.step, 2.5);
  EXPECT_EQ(quarter.decimals, 1);

  const report::Ticks tests = report::NiceTicks(0, 45, 24, true);
  EXPECT_DOUBLE_EQ(tests.step, 2.0);
  const report::Ticks few = report::NiceTicks(0, 1, 24, true);
  EXPECT_DOUBLE_EQ(few.step, 1.0);  // never half a test

  const report::Ticks flat = report::NiceTicks(1.5, 1.5, 5, false);
  EXPECT_LT(flat.lo, 1.5);
  EXPECT_GT(flat.hi, 1.5);
}

TEST(PlotTest, BestSoFarRestartsWithPhaseTwo) {
  const std::vector<TestRecord> tests = {
      MakeTest(0, 1, {2, 3}, -1.0, 0.1, "*"),  MakeTest(1, 1, {3, 2}, -0.5, 0.1, "*"),
      MakeTest(2, 1, {2, 3}, -0.7, 0.1),       MakeTest(3, 2, {3, 2}, -0.9, 0.02, "*"),
      MakeTest(4, 2, {2, 3}, -0.8, 0.02, "*"), MakeTest(5, 2, {3, 2}, -0.85, 0.02, "r")};
  EXPECT_EQ(report::BestSoFar(tests), (std::vector<size_t>{0, 1, 1, 3, 4, 4}));
}

TEST(PlotTest, DrawsOneErrorBarAndOneTooltipPerTest) {
  std::vector<TestRecord> tests = {
      MakeTest(0, 1, {2, 3}, -1.0, 0.1, "*"), MakeTest(1, 1, {3, 2}, -0.5, 0.1, "*"),
      MakeTest(2, 2, {3, 2}, -0.6, 0.0, "*"), MakeTest(3, 2, {2, 3}, -0.8, 0.02, "r")};
  tests[1].note = "insert 3 at rank 1 <&>";
  const std::string svg = report::GoalDiffPlotSvg(tests);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(Count(svg, "class=\"errorbar\""), 4u);
  EXPECT_EQ(Count(svg, "<g class=\"test phase1\""), 2u);
  EXPECT_EQ(Count(svg, "<g class=\"test phase2\""), 2u);
  EXPECT_EQ(Count(svg, "class=\"mark\""), 4u);
  EXPECT_EQ(Count(svg, "class=\"phase2-band\""), 1u);
  EXPECT_NE(svg.find("insert 3 at rank 1 &lt;&amp;&gt;"), std::string::npos);
  EXPECT_EQ(svg.find("<&>"), std::string::npos);
  EXPECT_NE(svg.find(">Test</text>"), std::string::npos);
  EXPECT_NE(svg.find("Goal difference"), std::string::npos);
}

TEST(GraphvizTest, FindsProgramsOnThePathOnly) {
  EXPECT_TRUE(report::FindProgram("sh"));
  EXPECT_TRUE(report::FindProgram("/bin/sh"));
  EXPECT_FALSE(report::FindProgram("dca-no-such-program-anywhere"));
  EXPECT_FALSE(report::FindProgram("/nonexistent/dot"));
  EXPECT_FALSE(report::FindProgram(""));
}

TEST(GraphvizTest, RunFilterPassesInputAndOutputThroughInFull) {
  // More than a pipe buffer each way, so reading and writing must interleave.
  std::string input;
  for (int i = 0; input.size() < 1'000'000; ++i) {
    input += std::to_string(i) + "\n";
  }
  const report::FilterResult cat =
      report::RunFilter("/bin/cat", {}, input, std::chrono::seconds(20));
  ASSERT_TRUE(cat.started) << cat.error;
  EXPECT_FALSE(cat.timed_out);
  EXPECT_EQ(cat.exit_code, 0);
  EXPECT_EQ(cat.out, input);

  const report::FilterResult fails =
      report::RunFilter("/bin/sh", {"-c", "echo oops >&2; exit 3"}, "", std::chrono::seconds(20));
  EXPECT_EQ(fails.exit_code, 3);
  EXPECT_EQ(fails.err, "oops\n");
}

TEST(GraphvizTest, RunFilterSurvivesAProgramThatReadsNothing) {
  // Writing to a child that exited must neither raise SIGPIPE nor hang.
  const report::FilterResult run = report::RunFilter(
      "/bin/sh", {"-c", "exit 0"}, std::string(4'000'000, 'x'), std::chrono::seconds(20));
  EXPECT_TRUE(run.started);
  EXPECT_FALSE(run.timed_out);
  EXPECT_EQ(run.exit_code, 0);
}

TEST(GraphvizTest, RunFilterKillsAProgramThatOverstaysItsTimeout) {
  const auto start = std::chrono::steady_clock::now();
  const report::FilterResult run =
      report::RunFilter("/bin/sh", {"-c", "exec sleep 30"}, "", std::chrono::milliseconds(300));
  EXPECT_TRUE(run.timed_out);
  EXPECT_EQ(run.exit_code, 128 + SIGKILL);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
}

TEST(GraphvizTest, StripsTheXmlPrologueBeforeTheRootElement) {
  const std::string file =
      "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n"
      "<!DOCTYPE svg PUBLIC \"-//W3C//DTD SVG 1.1//EN\"\n"
      " \"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd\">\n"
      "<!-- Generated by graphviz; not an <svg element -->\n"
      "<svg width=\"62pt\" height=\"116pt\">\n<g/>\n</svg>\n";
  EXPECT_EQ(report::StripXmlProlog(file), "<svg width=\"62pt\" height=\"116pt\">\n<g/>\n</svg>\n");
}

TEST(GraphvizTest, ReportsAMissingDotAsAProblemNotAnError) {
  const report::GraphvizSvg graph =
      report::RenderDot("digraph { 2 -> 3; }", "/nonexistent/dot", {}, std::chrono::seconds(5));
  EXPECT_FALSE(graph.svg);
  EXPECT_NE(graph.problem.find("not found"), std::string::npos) << graph.problem;
}

TEST(GraphvizTest, DrawsTheGraphWhenDotIsInstalled) {
  if (!report::FindProgram("dot")) {
    GTEST_SKIP() << "Graphviz dot is not on PATH (Debian package graphviz)";
  }
  const report::GraphvizSvg graph =
      report::RenderDot("digraph c { 2 -> 3; 3 -> 11; }", "dot", {}, std::chrono::seconds(30));
  ASSERT_TRUE(graph.svg) << graph.problem;
  EXPECT_EQ(graph.svg->rfind("<svg", 0), 0u);
  EXPECT_EQ(graph.svg->find("<?xml"), std::string::npos);
  EXPECT_EQ(graph.svg->find("<!DOCTYPE"), std::string::npos);
  for (const char* node : {"<title>2</title>", "<title>3</title>", "<title>11</title>"}) {
    EXPECT_NE(graph.svg->find(node), std::string::npos) << node;
  }
}

TEST(AtomicWriteTest, ReplacesTheFileAndLeavesNothingBehind) {
  TempDir dir;
  const std::string path = dir.File("report.html");
  WriteFile(path, "old");
  WriteFileAtomically(path, "new page");
  EXPECT_EQ(ReadFile(path), "new page");
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1u);
  struct stat info {};
  ASSERT_EQ(::stat(path.c_str(), &info), 0);
  EXPECT_NE(info.st_mode & S_IRUSR, 0u);
}

TEST(AtomicWriteTest, FailsNamingTheFileAndKeepsTheOldOne) {
  TempDir dir;
  EXPECT_THROW(WriteFileAtomically(dir.File("missing/report.html"), "x"), std::runtime_error);
  try {
    WriteFileAtomically(dir.File("missing/report.html"), "x");
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing/report.html"), std::string::npos) << e.what();
  }
}

// A small run written through the store's own API, with names that need escaping.
class ReportPageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    RunStore store = RunStore::Open(db_, RunStore::Mode::kReadWrite);
    store.SaveConfig(
        nlohmann::json{{"run", {{"name", "edge <cases> & \"quotes\""}, {"seed", 7}}},
                       {"design", {{"elements", {2, 3, 4}}, {"initial", {2, 3, 4}}}},
                       {"opponents",
                        {{{"name", "<script>alert(1)</script>"}, {"weight", 1.0}},
                         {{"name", "B&B"}, {"weight", 0.5}}}},
                       {"evaluation", {{"kind", "surrogate"}, {"alternate_sides", true}}},
                       {"search",
                        {{"phase1", {{"initial_games", 4}, {"games", 2}, {"threshold_se", 1.0}}},
                         {"phase2",
                          {{"enabled", true},
                           {"reevaluate_games", 4},
                           {"games", 4},
                           {"tests", 1},
                           {"t_start", 0.1},
                           {"t_step", 0.01},
                           {"max_shift_at_start", 0}}}}}});
    store.SaveTest(MakeTest(0, 1, {2, 3, 4}, -1.0, 0.1, "*"));
    TestRecord second = MakeTest(1, 1, {3, 2, 4}, -0.5, 0.1, "*");
    second.note = "insert 3 at rank 1";
    store.SaveTest(second);
    TestRecord third = MakeTest(2, 2, {3, 2, 4}, -0.6, 0.05, "*");
    store.SaveTest(third);
    TestRecord fourth = MakeTest(3, 2, {3, 4, 2}, -0.9, 0.05, "r");
    fourth.temperature = 0.1;
    fourth.acceptance = 0.04979;
    store.SaveTest(fourth);
    InducedConstraint c;
    c.constraint = {3, 2};
    c.test_better = 1;
    c.test_worse = 0;
    c.difference = 0.5;
    c.threshold = 0.1;
    store.SaveConstraint(c);

    // Games for test 1 only: two against each opponent, one of them failed.
    std::vector<MatchJob> jobs;
    for (int opponent = 0; opponent < 2; ++opponent) {
      for (int g = 0; g < 2; ++g) {
        MatchJob job;
        job.test = 1;
        job.opponent = opponent;
        job.game_index = g;
        job.seed = 100 + static_cast<uint64_t>(g);
        job.design = second.design;
        jobs.push_back(job);
      }
    }
    const std::vector<JobRecord> stored = store.EnsureJobs(jobs);
    JobWrites writes;
    writes.done.push_back({stored[0].id, 1, "w1", {2, 1, 1.0}});
    writes.done.push_back({stored[1].id, 1, "w1", {0, 0, 1.0}});
    writes.done.push_back({stored[2].id, 1, "w1", {0, 3, 1.0}});
    writes.failed.push_back(stored[3].id);
    store.Commit(writes);
  }

  std::string Render() {
    const RunStore store = RunStore::Open(db_, RunStore::Mode::kReadOnly);
    ReportOptions options;
    options.generated_at = "2019-07-02 08:15:30 UTC";
    options.dot_program = "/nonexistent/dot";  // the page must do without Graphviz
    return RenderReport(store, options);
  }

  TempDir dir_;
  std::string db_ = dir_.File("run.db");
};

TEST_F(ReportPageTest, EscapesEverythingTheRunNames) {
  const std::string page = Render();
  EXPECT_EQ(page.find("<script"), std::string::npos);
  EXPECT_NE(page.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(page.find("B&amp;B"), std::string::npos);
  EXPECT_NE(page.find("<title>dca run edge &lt;cases&gt; &amp; &quot;quotes&quot;</title>"),
            std::string::npos);
}

TEST_F(ReportPageTest, IsSelfContained) {
  const std::string page = Render();
  EXPECT_EQ(page.rfind("<!DOCTYPE html>", 0), 0u);
  for (const char* external : {"<script", "<link", "src=", "@import", "url("}) {
    EXPECT_EQ(page.find(external), std::string::npos) << external;
  }
  // SVG's namespace is an identifier, not something a browser fetches.
  EXPECT_EQ(Count(page, "http"), Count(page, "http://www.w3.org/2000/svg"));
}

TEST_F(ReportPageTest, ShowsEveryTestAndTheBreakdownOfStoredGames) {
  const std::string page = Render();
  EXPECT_EQ(Count(page, "<tr data-test="), 4u + 4u);  // tests table and per-opponent table
  EXPECT_EQ(Count(page, "class=\"errorbar\""), 4u);
  // The best is the best of phase 2, which re-evaluated the phase-1 best: test 2.
  EXPECT_NE(page.find("<tr data-test=\"2\" class=\"best phase-start\">"), std::string::npos);
  // Test 1 against opponent 0: +1 and 0, so mean 0.5; one win, one draw. Opponent 1: one loss
  // of 0:3, and one failed game.
  EXPECT_NE(page.find("0.50000"), std::string::npos);
  EXPECT_NE(page.find("1 / 1 / 0"), std::string::npos);
  EXPECT_NE(page.find("0 / 0 / 1"), std::string::npos);
  EXPECT_NE(page.find("1 failed"), std::string::npos);
  EXPECT_NE(page.find("&rho;(3) &lt; &rho;(2)"), std::string::npos);
}

// Speculative games beyond a staged test's last stage are in the database but not the test's.
TEST(OpponentBreakdownTest, AStagedTestCountsOnlyTheGamesBelowItsLastStage) {
  TempDir dir;
  RunStore store = RunStore::Open(dir.File("run.db"), RunStore::Mode::kReadWrite);
  std::vector<MatchJob> jobs;
  for (int opponent : {0, 1}) {
    for (int game = 0; game < 3; ++game) {
      MatchJob job;
      job.test = 0;
      job.opponent = opponent;
      job.game_index = game;
      job.design = DesignPoint({1, 2, 3});
      jobs.push_back(job);
    }
  }
  const std::vector<JobRecord> stored = store.EnsureJobs(jobs);
  JobWrites writes;
  for (int i : {0, 1, 2, 3, 4}) {  // games 0 and 1 of both opponents, and game 2 of opponent 0
    writes.done.push_back({stored[i].id, 1, "w1", {1, 0, 1.0}});
  }
  store.Commit(writes);
  TestRecord test = MakeTest(0, 1, {1, 2, 3}, 1.0, 0.0);
  test.fitness.games = 4;
  for (const std::string stopped : {"beats 3 (sprt)", ""}) {
    SCOPED_TRACE(stopped.empty() ? "fixed sample" : "staged");
    test.stopped = stopped;
    const std::vector<report::TestBreakdown> breakdown =
        report::BreakdownByOpponent(store, {test}, 2);
    ASSERT_EQ(breakdown.size(), 1u);
    // A fixed-sample test owns all its jobs: a stopped run's unfinished one is pending.
    EXPECT_EQ(breakdown[0].done, stopped.empty() ? 5 : 4);
    EXPECT_EQ(breakdown[0].pending, stopped.empty() ? 1 : 0);
    EXPECT_EQ(breakdown[0].opponents[0].games(), stopped.empty() ? 3 : 2);
    EXPECT_EQ(breakdown[0].opponents[1].games(), 2);
  }
}

TEST_F(ReportPageTest, ShowsTheDotTextWhenGraphvizIsMissing) {
  const std::string page = Render();
  EXPECT_NE(page.find("id=\"graphviz-missing\""), std::string::npos);
  EXPECT_NE(page.find("<pre id=\"constraint-dot\">digraph constraints {"), std::string::npos);
  EXPECT_NE(page.find("3 -&gt; 2"), std::string::npos);
}

}  // namespace
}  // namespace dca
