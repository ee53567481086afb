// `dca-master report` end to end: real run databases made by the real binary (the paper
// replay, and a small surrogate run with a local worker so that games are stored), the page
// written by the real binary, then loaded in headless Chromium. The assertions are on the DOM
// Chromium built from the page and on its screenshot, which stays in the build tree as an
// artefact to look at.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "master/report/graphviz.h"
#include "master/store/run_store.h"
#include "tests/support/devtools.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using testing::CommandResult;
using testing::FindChromium;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;
using testing::WriteFile;

const std::string kMaster = DCA_MASTER_BINARY;
const std::string kWorker = DCA_WORKER_BINARY;
const std::string kSource = DCA_SOURCE_DIR;
const std::string kArtifacts = DCA_ARTIFACT_DIR;

std::string Quote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) {
    quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  }
  return quoted + "'";
}

CommandResult Master(const std::string& args) {
  return RunCommand("DCA_WORKER_BINARY=" + Quote(kWorker) + " " + Quote(kMaster) + " " + args);
}

size_t Count(const std::string& text, const std::string& what) {
  size_t count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
    ++count;
  }
  return count;
}

// The text from `start` up to the first `end` after it; empty if `start` is missing.
std::string Between(const std::string& text, const std::string& start, const std::string& end) {
  const size_t from = text.find(start);
  if (from == std::string::npos) {
    return "";
  }
  const size_t to = text.find(end, from);
  return text.substr(from, to == std::string::npos ? std::string::npos : to - from);
}

// Runs Chromium on a local page without touching the network or the user's profile.
class Browser {
 public:
  explicit Browser(std::string binary) : binary_(std::move(binary)) {}

  CommandResult Run(const std::string& page, const std::string& extra) {
    TempDir profile;  // fresh per run: no state carried over between loads
    const std::string command =
        "timeout 120 " + Quote(binary_) +
        " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
        " --disable-background-networking --disable-component-update --disable-sync"
        " --disable-dev-shm-usage --hide-scrollbars --force-device-scale-factor=1"
        " --user-data-dir=" +
        Quote(profile.path()) + " " + extra + " " +
        Quote("file://" + std::filesystem::absolute(page).string());
    return RunCommand(command);
  }

  // The DOM after the page loaded, serialized.
  std::string Dom(const std::string& page) {
    const CommandResult run = Run(page, "--dump-dom");
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return run.out;
  }

  void Screenshot(const std::string& page, const std::string& png) {
    std::filesystem::remove(png);
    const CommandResult run = Run(page, "--screenshot=" + Quote(png) + " --window-size=1280,2000");
    EXPECT_EQ(run.exit_code, 0) << run.err;
  }

 private:
  std::string binary_;
};

// A PNG signature and an IHDR chunk of the asked size, and more than a blank page's bytes.
void ExpectScreenshot(const std::string& png, uint32_t width, uint32_t height) {
  ASSERT_TRUE(std::filesystem::exists(png)) << png;
  const std::string bytes = ReadFile(png);
  ASSERT_GT(bytes.size(), 24u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  auto be32 = [&](size_t at) {
    uint32_t value = 0;
    for (size_t i = 0; i < 4; ++i) {
      value = (value << 8) | static_cast<unsigned char>(bytes[at + i]);
    }
    return value;
  };
  EXPECT_EQ(be32(16), width);
  EXPECT_EQ(be32(20), height);
  // A white page of this size compresses to a few kilobytes; tables, plot and graph do not.
  EXPECT_GT(bytes.size(), 60'000u) << png;
  std::cout << "screenshot: " << png << "\n";
  ::testing::Test::RecordProperty("screenshot", png);
}

std::string Artifact(const std::string& name) {
  std::filesystem::create_directories(kArtifacts);
  return kArtifacts + "/" + name;
}

class ReportInBrowserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string looked_for;
    const std::optional<std::string> chromium = FindChromium(looked_for);
    if (!chromium) {
      GTEST_SKIP() << "SKIPPED: Chromium not found (" << looked_for
                   << "); install the Debian package chromium to render and check the page";
    }
    browser_.emplace(*chromium);
  }

  std::optional<Browser> browser_;
  TempDir dir_;
};

TEST_F(ReportInBrowserTest, PaperReplayRendersItsTablePlotAndConstraintGraph) {
  const std::string db = dir_.File("paper.db");
  const CommandResult run = Master("run --in-process --config " +
                                   Quote(kSource + "/configs/paper-replay.json") + " --db " + db);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string page = Artifact("report-paper.html");
  const CommandResult report = Master("report --db " + db + " --out " + Quote(page));
  ASSERT_EQ(report.exit_code, 0) << report.err;
  EXPECT_NE(report.out.find(page), std::string::npos) << report.out;

  std::ifstream in(kSource + "/configs/paper_tables.json");
  const nlohmann::json paper = nlohmann::json::parse(in);
  const size_t tests = paper["phase1"]["tests"].size();

  const std::string dom = browser_->Dom(page);
  ASSERT_NE(dom.find("</html>"), std::string::npos) << dom.substr(0, 2000);
  EXPECT_NE(dom.find("paper-replay"), std::string::npos);
  EXPECT_NE(dom.find(">finished<"), std::string::npos);
  EXPECT_NE(dom.find("HELIOS2018"), std::string::npos);

  const std::string table = Between(dom, "id=\"tests-table\"", "</table>");
  EXPECT_EQ(Count(table, "<tr data-test="), tests);
  const std::string best = "2 3 5 4 8 10 11 9 6 7";
  EXPECT_NE(Between(dom, "id=\"best-design\"", "</div>").find(best), std::string::npos);
  EXPECT_NE(Between(table, "class=\"best", "</tr>").find(best), std::string::npos);

  const std::string plot = Between(dom, "<svg class=\"plot\"", "</svg>");
  EXPECT_EQ(Count(plot, "class=\"errorbar\""), tests);
  EXPECT_EQ(Count(plot, "<g class=\"test phase1\""), tests);

  // Played from the paper's tables, so no game was stored: the page says so.
  EXPECT_NE(dom.find("id=\"no-jobs\""), std::string::npos);
  EXPECT_EQ(dom.find("id=\"opponents-table\""), std::string::npos);
  EXPECT_NE(Between(dom, "<section id=\"model\">", "</section>").find("No model of this run"),
            std::string::npos);

  std::set<int> nodes;
  for (const auto& pair : paper["phase1"]["induced_constraints"]) {
    nodes.insert(pair[0].get<int>());
    nodes.insert(pair[1].get<int>());
  }
  if (report::FindProgram("dot")) {
    const std::string graph = Between(dom, "id=\"constraint-graph\"", "</svg>");
    ASSERT_NE(graph.find("<svg"), std::string::npos) << "no drawn graph";
    for (int node : nodes) {
      EXPECT_NE(graph.find("<title>" + std::to_string(node) + "</title>"), std::string::npos)
          << "node " << node;
    }
    EXPECT_GE(Count(graph, "class=\"edge\""), nodes.size() - 1);  // connected, reduced
  } else {
    std::cout << "Graphviz dot is not installed: checking the DOT fallback only\n";
    EXPECT_NE(dom.find("id=\"graphviz-missing\""), std::string::npos);
    EXPECT_NE(dom.find("id=\"constraint-dot\""), std::string::npos);
  }
  EXPECT_EQ(Count(Between(dom, "id=\"constraints-table\"", "</table>"), "<tr>"),
            1 + paper["phase1"]["induced_constraints"].size());

  const std::string png = Artifact("report-paper.png");
  browser_->Screenshot(page, png);
  ExpectScreenshot(png, 1280, 2000);
}

TEST_F(ReportInBrowserTest, SurrogateRunWithWorkersBreaksResultsDownByOpponent) {
  std::ifstream in(kSource + "/configs/demo.json");
  nlohmann::json config = nlohmann::json::parse(in);
  config["run"]["name"] = "report-demo";
  config["search"]["phase1"]["initial_games"] = 40;
  config["search"]["phase1"]["games"] = 20;
  config["search"]["phase2"]["tests"] = 3;
  config["search"]["phase2"]["games"] = 40;
  config["search"]["phase2"]["reevaluate_games"] = 40;
  config["search"]["phase2"]["t_step"] = 0.03;
  const std::string config_file = dir_.File("demo.json");
  WriteFile(config_file, config.dump(2));
  const std::string db = dir_.File("demo.db");
  const CommandResult run =
      Master("run --config " + config_file + " --db " + db + " --local-workers 1");
  ASSERT_EQ(run.exit_code, 0) << run.err;

  const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
  const std::vector<TestRecord> tests = store.LoadTests();
  size_t phase2 = 0;
  for (const TestRecord& test : tests) {
    phase2 += test.phase == 2 ? 1 : 0;
  }
  ASSERT_EQ(phase2, 4u);  // the re-evaluation and three annealing tests
  // The expected results of test 0 against HELIOS2018, straight from the stored games.
  JobFilter filter;
  filter.test = 0;
  filter.opponent = 0;
  filter.state = "done";
  int wins = 0, draws = 0, losses = 0;
  for (const JobRecord& job : store.LoadJobs(filter)) {
    const int diff = job.outcome->goals_for - job.outcome->goals_against;
    (diff > 0 ? wins : diff == 0 ? draws : losses) += 1;
  }
  ASSERT_GT(wins + draws + losses, 0);

  const std::string page = Artifact("report-surrogate.html");
  const CommandResult report = Master("report --db " + db + " --out " + Quote(page));
  ASSERT_EQ(report.exit_code, 0) << report.err;

  const std::string dom = browser_->Dom(page);
  ASSERT_NE(dom.find("</html>"), std::string::npos) << dom.substr(0, 2000);
  EXPECT_NE(dom.find("report-demo"), std::string::npos);
  EXPECT_EQ(Count(Between(dom, "id=\"tests-table\"", "</table>"), "<tr data-test="), tests.size());
  const std::string plot = Between(dom, "<svg class=\"plot\"", "</svg>");
  EXPECT_EQ(Count(plot, "class=\"errorbar\""), tests.size());
  EXPECT_EQ(Count(plot, "<g class=\"test phase2\""), phase2);
  EXPECT_EQ(Count(plot, "class=\"phase2-band\""), 1u);

  const std::string breakdown = Between(dom, "id=\"opponents-table\"", "</table>");
  ASSERT_FALSE(breakdown.empty()) << "no per-opponent table";
  EXPECT_EQ(dom.find("id=\"no-jobs\""), std::string::npos);
  for (const char* name : {"HELIOS2018", "MT2018", "Gliders2013"}) {
    EXPECT_NE(breakdown.find(name), std::string::npos) << name;
  }
  EXPECT_EQ(Count(breakdown, "<tr data-test="), tests.size());
  const std::string row0 = Between(breakdown, "<tr data-test=\"0\">", "</tr>");
  const std::string wdl =
      std::to_string(wins) + " / " + std::to_string(draws) + " / " + std::to_string(losses);
  EXPECT_NE(row0.find(wdl), std::string::npos) << row0;

  // The model of the stored games: a heat map of 10 elements x 10 ranks, and every test's
  // measured mean beside its prediction.
  const std::string heat = Between(dom, "id=\"model-effects\"", "</table>");
  ASSERT_FALSE(heat.empty()) << Between(dom, "<section id=\"model\">", "</section>");
  EXPECT_EQ(Count(heat, "style=\"background: rgba("), 100u);
  EXPECT_EQ(Count(Between(dom, "id=\"model-tests\"", "</table>"), "<tr><td"), tests.size());

  const std::string png = Artifact("report-surrogate.png");
  browser_->Screenshot(page, png);
  ExpectScreenshot(png, 1280, 2000);
}

// No browser needed: the page itself says Graphviz is missing and carries the DOT text.
TEST(ReportCommandTest, WithoutGraphvizThePageShowsTheDotText) {
  TempDir dir;
  const std::string db = dir.File("paper.db");
  ASSERT_EQ(Master("run --in-process --config " + Quote(kSource + "/configs/paper-replay.json") +
                   " --db " + db)
                .exit_code,
            0);
  const std::string page = dir.File("report.html");
  const std::string empty_path = dir.File("no-programs-here");
  std::filesystem::create_directory(empty_path);
  const CommandResult report = RunCommand("PATH=" + Quote(empty_path) + " " + Quote(kMaster) +
                                          " report --db " + db + " --out " + page);
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const std::string html = ReadFile(page);
  EXPECT_NE(html.find("id=\"graphviz-missing\""), std::string::npos);
  EXPECT_NE(html.find("was not found"), std::string::npos);
  EXPECT_NE(html.find("<pre id=\"constraint-dot\">digraph constraints {"), std::string::npos);
  EXPECT_NE(html.find("2 -&gt; 3"), std::string::npos);
}

TEST(ReportCommandTest, UsageErrorsExitWith2AndRuntimeErrorsWith1) {
  TempDir dir;
  const std::string db = dir.File("paper.db");
  ASSERT_EQ(Master("run --in-process --config " + Quote(kSource + "/configs/paper-replay.json") +
                   " --db " + db)
                .exit_code,
            0);
  const std::string before = ReadFile(db);

  EXPECT_EQ(Master("report --db " + db).exit_code, 2);  // no --out
  const CommandResult into_dir = Master("report --db " + db + " --out " + dir.path());
  EXPECT_EQ(into_dir.exit_code, 2);
  EXPECT_NE(into_dir.err.find("is a directory"), std::string::npos) << into_dir.err;
  const CommandResult over_db = Master("report --db " + db + " --out " + db);
  EXPECT_EQ(over_db.exit_code, 2);
  EXPECT_NE(over_db.err.find("run database"), std::string::npos) << over_db.err;
  const CommandResult no_dir = Master("report --db " + db + " --out " + dir.File("no/r.html"));
  EXPECT_EQ(no_dir.exit_code, 2);
  EXPECT_NE(no_dir.err.find("does not exist"), std::string::npos) << no_dir.err;
  EXPECT_EQ(ReadFile(db), before);  // the database is never touched

  const std::string page = dir.File("missing.html");
  const CommandResult missing = Master("report --db " + dir.File("none.db") + " --out " + page);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("error:"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(page));
  EXPECT_FALSE(std::filesystem::exists(dir.File("none.db")));
}

}  // namespace
}  // namespace dca
