// `dca-master serve` beside a real search: the real master plays a surrogate search whose games
// take wall time (surrogate.game_seconds) on a local worker, the real `serve` shows it, and
// headless Chromium keeps the run page open: without a reload its games done grow and new test
// rows appear, the plot and the constraint graph are in the DOM, and a stop shows as "stopped".
// Screenshots of every page stay in build/artifacts to look at.
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "master/report/graphviz.h"
#include "master/store/run_store.h"
#include "tests/support/devtools.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using testing::ChildProcess;
using testing::DevToolsBrowser;

const std::string kMaster = DCA_MASTER_BINARY;
const std::string kWorker = DCA_WORKER_BINARY;
const std::string kSource = DCA_SOURCE_DIR;
const std::string kArtifacts = DCA_ARTIFACT_DIR;

std::string Artifact(const std::string& name) {
  std::filesystem::create_directories(kArtifacts);
  return kArtifacts + "/" + name;
}

// Tests stored so far, 0 while the file is not there yet.
size_t StoredTests(const std::string& db) {
  try {
    return RunStore::Open(db, RunStore::Mode::kReadOnly).LoadTests().size();
  } catch (const StoreError&) {
    return 0;
  }
}

void ExpectPng(const std::string& png) {
  ASSERT_TRUE(std::filesystem::exists(png)) << png;
  const std::string bytes = testing::ReadFile(png);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << png;
  EXPECT_GT(bytes.size(), 20'000u) << png;  // a blank page compresses to far less
  std::cout << "screenshot: " << png << "\n";
  ::testing::Test::RecordProperty("screenshot", png);
}

TEST(ServeLiveTest, ARunningSearchUpdatesItsPageWithoutAReload) {
  std::string looked_for;
  const std::optional<std::string> chromium = testing::FindChromium(looked_for);
  if (!chromium) {
    GTEST_SKIP() << "SKIPPED: Chromium not found (" << looked_for
                 << "); install the Debian package chromium to test the pages in a browser";
  }
  testing::TempDir dir;
  std::ifstream in(kSource + "/configs/demo.json");
  nlohmann::json config = nlohmann::json::parse(in);
  config["run"]["name"] = "live-demo";
  // About 2 s per test of 3 x 30 games on 4 slots: a test row every few seconds, and the
  // games done of the test being played grow in between.
  config["surrogate"]["game_seconds"] = 0.08;
  config["search"]["phase1"]["initial_games"] = 30;
  config["search"]["phase1"]["games"] = 30;
  const std::string config_file = dir.File("live.json");
  testing::WriteFile(config_file, config.dump(2));
  const std::string db = dir.File("live-demo.db");

  ::setenv("DCA_WORKER_BINARY", kWorker.c_str(), 1);
  ChildProcess run({kMaster, "run", "--config", config_file, "--db", db, "--local-workers", "1",
                    "--worker-slots", "4"},
                   dir.File("run.log"));
  ASSERT_TRUE(testing::WaitFor([&] { return StoredTests(db) >= 2; }, std::chrono::seconds(90)))
      << run.Log();

  const int port = testing::FreeTcpPort();
  ChildProcess serve(
      {kMaster, "serve", "--db", db, "--listen", "127.0.0.1:" + std::to_string(port)},
      dir.File("serve.log"));
  ASSERT_TRUE(testing::WaitFor([&] { return serve.Log().find("serving") != std::string::npos; },
                               std::chrono::seconds(30)))
      << serve.Log();
  const std::string base = "http://127.0.0.1:" + std::to_string(port);
  // The URL serve prints carries its token; the browser keeps it in a cookie from then on.
  std::smatch printed;
  const std::string serve_log = serve.Log();
  ASSERT_TRUE(std::regex_search(serve_log, printed,
                                std::regex("open (" + base + "/\\?token=[0-9a-f]{32})\n")))
      << serve_log;

  DevToolsBrowser browser(*chromium, 1280, 900);
  browser.Open(base + "/runs/live-demo");
  EXPECT_EQ(browser.Evaluate("document.getElementById('tests-table') === null"), true)
      << "the page opened without the token";
  browser.Open(printed[1].str());
  EXPECT_EQ(browser.Evaluate("location.href"), base + "/") << "the token stays in the address";
  EXPECT_EQ(browser.Evaluate("document.querySelector('tr[data-run=\"live-demo\"]') !== null"),
            true);
  browser.Open(base + "/runs/live-demo");
  browser.Evaluate("window.dcaMarker = 'first load'");
  const std::string games = "Number(document.getElementById('games-done').dataset.value)";
  const std::string rows = "document.querySelectorAll('#tests-table tr[data-test]').length";
  const int64_t games_before = browser.Evaluate(games).get<int64_t>();
  const int64_t rows_before = browser.Evaluate(rows).get<int64_t>();
  EXPECT_GE(rows_before, 2);
  ASSERT_TRUE(browser.WaitFor(games + " > " + std::to_string(games_before) + " && " + rows + " > " +
                                  std::to_string(rows_before),
                              std::chrono::seconds(90)))
      << "games " << browser.Evaluate(games) << ", rows " << browser.Evaluate(rows) << "\n"
      << run.Log();
  EXPECT_EQ(browser.Evaluate("window.dcaMarker"), "first load") << "the page was reloaded";
  EXPECT_GT(browser.Evaluate("Number(document.body.dataset.refreshes)").get<int>(), 0);
  EXPECT_EQ(browser.Evaluate("document.getElementById('live').textContent"), "live");

  // The plot has an error bar per test row.
  EXPECT_EQ(browser.Evaluate("document.querySelectorAll('#plot svg.plot .errorbar').length"),
            browser.Evaluate(rows));
  // The constraint graph, once the search has induced a constraint.
  const std::string graph = report::FindProgram("dot")
                                ? "document.querySelector('#constraint-graph svg g.node') !== null"
                                : "document.getElementById('graphviz-missing') !== null";
  EXPECT_TRUE(browser.WaitFor(graph, std::chrono::seconds(120))) << run.Log();
  EXPECT_TRUE(browser.Evaluate("document.querySelector('#workers-table td') !== null"));
  const std::string run_png = Artifact("serve-run.png");
  browser.Screenshot(run_png);
  ExpectPng(run_png);

  browser.Open(base + "/");
  EXPECT_EQ(
      browser.Evaluate("document.querySelector('tr[data-run=\"live-demo\"] .state').textContent"),
      "running");
  const std::string runs_png = Artifact("serve-runs.png");
  browser.Screenshot(runs_png);
  ExpectPng(runs_png);

  browser.Open(base + "/runs/live-demo/tests/1");
  EXPECT_GT(
      browser.Evaluate("document.querySelectorAll('#games-table tbody tr').length").get<int>(), 0);
  const std::string test_png = Artifact("serve-test.png");
  browser.Screenshot(test_png);
  ExpectPng(test_png);

  // A clean stop of the master shows on the open page.
  browser.Open(base + "/runs/live-demo");
  run.Signal(SIGINT);
  EXPECT_EQ(run.Wait(std::chrono::seconds(60)), 0) << run.Log();
  EXPECT_TRUE(browser.WaitFor("document.querySelector('#run-header .state.stopped') !== null",
                              std::chrono::seconds(30)));
  const std::string stopped_png = Artifact("serve-run-stopped.png");
  browser.Screenshot(stopped_png);
  ExpectPng(stopped_png);

  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(std::chrono::seconds(20)), 0) << serve.Log();
}

TEST(ServeCommandTest, RefusesBadArgumentsBeforeServing) {
  testing::TempDir dir;
  const auto serve = [&](const std::string& args) {
    return testing::RunCommand("timeout 30 " + kMaster + " serve " + args);
  };
  const testing::CommandResult neither = serve("");
  EXPECT_EQ(neither.exit_code, 2);
  EXPECT_NE(neither.err.find("give --db"), std::string::npos) << neither.err;
  EXPECT_EQ(serve("--db a.db --runs " + dir.path()).exit_code, 2);
  const testing::CommandResult remote = serve("--db a.db --listen 0.0.0.0:1");
  EXPECT_EQ(remote.exit_code, 2);
  EXPECT_NE(remote.err.find("--allow-remote"), std::string::npos) << remote.err;
  const testing::CommandResult listen = serve("--db a.db --listen localhost");
  EXPECT_EQ(listen.exit_code, 2);
  EXPECT_NE(listen.err.find("--listen"), std::string::npos) << listen.err;
  EXPECT_EQ(serve("--runs " + dir.File("nowhere")).exit_code, 2);
  EXPECT_EQ(serve("--db x/a.db --db y/a.db").exit_code, 2);
  const testing::CommandResult both =
      serve("--db a.db --no-auth --token-file " + dir.File("serve.token"));
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(both.err.find("--no-auth and --token-file"), std::string::npos) << both.err;
  testing::WriteFile(dir.File("open.token"), "0123456789abcdef0123\n");
  ::chmod(dir.File("open.token").c_str(), 0644);
  const testing::CommandResult open = serve("--db a.db --token-file " + dir.File("open.token"));
  EXPECT_EQ(open.exit_code, 2);
  EXPECT_NE(open.err.find("other users may read it"), std::string::npos) << open.err;

  // A port that is taken: exit 1, saying so.
  const int port = testing::FreeTcpPort();
  ChildProcess first(
      {kMaster, "serve", "--runs", dir.path(), "--listen", "127.0.0.1:" + std::to_string(port)},
      dir.File("first.log"));
  ASSERT_TRUE(testing::WaitFor([&] { return first.Log().find("serving") != std::string::npos; },
                               std::chrono::seconds(30)));
  const testing::CommandResult taken =
      serve("--runs " + dir.path() + " --listen 127.0.0.1:" + std::to_string(port));
  EXPECT_EQ(taken.exit_code, 1);
  EXPECT_NE(taken.err.find("cannot listen on 127.0.0.1:" + std::to_string(port)), std::string::npos)
      << taken.err;
  first.Signal(SIGINT);
  EXPECT_EQ(first.Wait(std::chrono::seconds(20)), 0);
}

}  // namespace
}  // namespace dca
