// `dca-master serve` in process: the server of master/serve on a free loopback port, over the
// query tests' fixture databases, asked by a real HTTP client (cpp-httplib's) and by raw
// sockets for requests no client would send. The API and /metrics are checked against
// `status --format json` of the same database; bad databases and bad requests get their status
// codes while the server keeps serving.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "master/query/formats.h"
#include "master/query/matches.h"
#include "master/query/status.h"
#include "master/query/workers.h"
#include "master/serve/access.h"
#include "master/serve/catalog.h"
#include "master/serve/server.h"
#include "tests/query/fixture.h"
#include "tests/support/process.h"

namespace dca {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The status of `db` now, as `status --format json` prints it, without the fields that depend
// on the moment it was asked.
json StatusNow(const fs::path& db) {
  const RunStore store = RunStore::Open(db, RunStore::Mode::kReadOnly);
  json status =
      json::parse(FormatStatus(ReadStatus(store, std::chrono::system_clock::now()), Format::kJson));
  for (const char* moment : {"now", "seconds_since_update", "window_s"}) {
    status.erase(moment);
  }
  return status;
}

// The token of the servers the tests start, and the header that carries it.
const std::string& Token() {
  static const std::string token = serve::NewToken();
  return token;
}
std::string AuthorizationLine() {
  return "Authorization: Bearer " + Token() + "\r\n";
}

// Sends `request` as it is and returns the status code of the answer (0 if none came).
int RawStatus(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return 0;
  }
  for (size_t sent = 0; sent < request.size();) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) {
      break;  // the server may close early on an oversized request
    }
    sent += static_cast<size_t>(n);
  }
  std::string answer;
  char chunk[4096];
  while (answer.find("\r\n") == std::string::npos) {
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n <= 0) {
      break;
    }
    answer.append(chunk, static_cast<size_t>(n));
  }
  ::close(fd);
  std::smatch match;
  return std::regex_search(answer, match, std::regex("^HTTP/1\\.[01] (\\d{3})"))
             ? std::stoi(match[1])
             : 0;
}

// One sample of the metrics text: name{labels} value.
struct Sample {
  std::string name;
  std::map<std::string, std::string> labels;
  double value = 0;
};

// Parses the Prometheus text format strictly enough to catch what a scraper would refuse: every
// sample's family has # HELP and # TYPE lines before it, labels are quoted, values are numbers.
std::vector<Sample> ParseMetrics(const std::string& text) {
  std::vector<Sample> samples;
  std::map<std::string, int> described;
  std::istringstream in(text);
  const std::regex sample_line(R"(^([a-z_]+)\{([^}]*)\} (\S+)$)");
  const std::regex label(R"re(([a-z_]+)="((?:[^"\\]|\\.)*)")re");
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("# HELP ") || line.starts_with("# TYPE ")) {
      described[line.substr(7, line.find(' ', 7) - 7)] += 1;
      continue;
    }
    std::smatch m;
    EXPECT_TRUE(std::regex_match(line, m, sample_line)) << line;
    if (m.empty()) {
      continue;
    }
    Sample sample;
    sample.name = m[1];
    EXPECT_EQ(described[sample.name], 2) << "no HELP and TYPE for " << sample.name;
    const std::string labels = m[2];
    for (auto it = std::sregex_iterator(labels.begin(), labels.end(), label);
         it != std::sregex_iterator(); ++it) {
      sample.labels[(*it)[1]] = (*it)[2];
    }
    sample.value = std::stod(m[3]);
    samples.push_back(std::move(sample));
  }
  return samples;
}

std::optional<double> Find(const std::vector<Sample>& samples, const std::string& name,
                           const std::map<std::string, std::string>& labels) {
  for (const Sample& s : samples) {
    bool all = s.name == name;
    for (const auto& [key, value] : labels) {
      all = all && s.labels.count(key) && s.labels.at(key) == value;
    }
    if (all) {
      return s.value;
    }
  }
  return std::nullopt;
}

// The fixture databases, a stopped copy, and three bad files, served on a free port.
class ServeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    {
      testing::FixtureWriter writer(Db("running"));
      testing::WriteRunningFixture(writer);
    }
    {
      testing::FixtureWriter writer(Db("finished"));
      testing::WriteFinishedFixture(writer);
    }
    {
      testing::FixtureWriter writer(Db("stopped"));
      testing::WriteRunningFixture(writer);
      // Identities and a quarantine (the workers table), which the workers endpoint shows.
      writer.Hello("w1", true, "node1");
      writer.Hello("w2", false, "node2");
      writer.Quarantine("w2", "runner_error x7: \"crashed\"");
      writer.store().SetState("stopped");
    }
    testing::WriteFile(Db("notes").string(), "these are not the runs you are looking for\n");
    // A dca database whose pages past the header are overwritten.
    fs::copy_file(Db("finished"), Db("corrupt"));
    {
      std::fstream file(Db("corrupt"), std::ios::in | std::ios::out | std::ios::binary);
      file.seekp(4096 + 100);
      file << std::string(8192, '\x5a');
    }
    std::vector<fs::path> files;
    for (const char* name : {"running", "finished", "stopped", "notes", "corrupt", "later"}) {
      files.push_back(Db(name));
    }
    catalog_ = new serve::RunCatalog(files);
    serve::ServeOptions options;
    options.port = 0;
    options.token = Token();
    server_ = new serve::DashboardServer(*catalog_, options, "the fixtures");
    server_->Bind();
    thread_ = new std::thread([] { server_->Run(); });
  }

  static void TearDownTestSuite() {
    server_->Stop();
    thread_->join();
    delete thread_;
    delete server_;
    delete catalog_;
    delete dir_;
  }

  static fs::path Db(const std::string& name) { return fs::path(dir_->path()) / (name + ".db"); }

  static httplib::Result Get(const std::string& path, const httplib::Headers& headers = {}) {
    httplib::Client client("127.0.0.1", server_->port());
    client.set_read_timeout(30);
    client.set_bearer_token_auth(Token());
    return client.Get(path, headers);
  }

  static json GetJson(const std::string& path) {
    const httplib::Result r = Get(path);
    EXPECT_TRUE(r) << path;
    if (!r) {
      return nullptr;
    }
    EXPECT_EQ(r->status, 200) << path << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << path;
    return json::parse(r->body);
  }

  static testing::TempDir* dir_;
  static serve::RunCatalog* catalog_;
  static serve::DashboardServer* server_;
  static std::thread* thread_;
};

testing::TempDir* ServeTest::dir_ = nullptr;
serve::RunCatalog* ServeTest::catalog_ = nullptr;
serve::DashboardServer* ServeTest::server_ = nullptr;
std::thread* ServeTest::thread_ = nullptr;

TEST_F(ServeTest, RunStatusIsThatOfTheStatusQuery) {
  for (const char* name : {"running", "finished", "stopped"}) {
    json api = GetJson(std::string("/api/runs/") + name);
    for (const char* moment : {"now", "seconds_since_update", "window_s"}) {
      api.erase(moment);
    }
    EXPECT_EQ(api, StatusNow(Db(name))) << name;
  }
  const json running = GetJson("/api/runs/running");
  EXPECT_EQ(running["state"], "running");
  EXPECT_EQ(running["kind"], "search");
  EXPECT_EQ(running["games"]["done"], 15);
  EXPECT_TRUE(running["games"]["budget"].is_null());
  EXPECT_EQ(GetJson("/api/runs/finished")["state"], "finished");
  EXPECT_EQ(GetJson("/api/runs/stopped")["state"], "stopped");
}

TEST_F(ServeTest, TestsConstraintsWorkersAndMatchesAreTheQueriesJson) {
  const RunStore store = RunStore::Open(Db("running"), RunStore::Mode::kReadOnly);
  EXPECT_EQ(GetJson("/api/runs/running/tests"),
            json::parse(FormatTests(store.LoadTests(), Format::kJson)));
  EXPECT_EQ(GetJson("/api/runs/running/constraints"),
            json::parse(FormatConstraints(store.LoadConstraints(), Format::kJson)));
  const json workers = GetJson("/api/runs/running/workers");
  EXPECT_EQ(workers, json::parse(FormatWorkers(ReadWorkers(store), Format::kJson)));
  ASSERT_EQ(workers.size(), 3u);
  EXPECT_EQ(workers[0]["worker"], "w1");
  EXPECT_EQ(workers[0]["games"], 14);
  EXPECT_EQ(workers[1]["worker"], "w2");
  EXPECT_EQ(workers[1]["failures"], 7);  // 3 lost leases, 3 attempts of job 17, 1 of job 18
  EXPECT_EQ(workers[2]["failures"], 1);  // the abandoned game

  std::ostringstream matches;
  JobFilter filter;
  filter.test = 2;
  WriteMatches([&](const auto& visit) { store.ForEachJob(filter, visit); },
               OpponentNames(*store.StoredConfig()), Format::kJson, matches);
  EXPECT_EQ(GetJson("/api/runs/running/matches?test=2"), json::parse(matches.str()));
  const json page = GetJson("/api/runs/running/matches?test=2&offset=2&limit=2");
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0], json::parse(matches.str())[2]);
  EXPECT_EQ(GetJson("/api/runs/running/matches?status=failed").size(), 1u);
}

// Byte for byte what `workers --format json` prints, identities and quarantine included.
TEST_F(ServeTest, WorkersEndpointIsTheWorkersQueryByteForByte) {
  const httplib::Result r = Get("/api/runs/stopped/workers");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  const RunStore store = RunStore::Open(Db("stopped"), RunStore::Mode::kReadOnly);
  EXPECT_EQ(r->body, FormatWorkers(ReadWorkers(store), Format::kJson));
  const json workers = json::parse(r->body);
  ASSERT_EQ(workers.size(), 3u);
  EXPECT_EQ(workers[0]["authenticated"], true);
  EXPECT_EQ(workers[0]["host"], "node1");
  EXPECT_TRUE(workers[0]["quarantined_at"].is_null());
  EXPECT_EQ(workers[1]["authenticated"], false);
  EXPECT_EQ(workers[1]["quarantine_reason"], "runner_error x7: \"crashed\"");
  EXPECT_FALSE(workers[1]["quarantined_at"].is_null());
  EXPECT_TRUE(workers[2]["authenticated"].is_null()) << "w3 never said hello in this file";
  const httplib::Result page = Get("/runs/stopped");
  ASSERT_TRUE(page);
  EXPECT_NE(page->body.find("node2"), std::string::npos);
  EXPECT_NE(page->body.find("quarantined"), std::string::npos);
  EXPECT_NE(page->body.find("runner_error x7: &quot;crashed&quot;"), std::string::npos);
}

TEST_F(ServeTest, RunsListNamesEveryDatabaseWithItsStatusOrItsError) {
  const json runs = GetJson("/api/runs");
  ASSERT_EQ(runs.size(), 6u);
  std::map<std::string, json> by_name;
  for (const json& run : runs) {
    by_name[run["name"]] = run;
  }
  EXPECT_EQ(by_name["running"]["db"], "running.db");
  EXPECT_EQ(by_name["running"]["status"]["games"]["asked"], 18);
  EXPECT_TRUE(by_name["running"]["error"].is_null());
  EXPECT_EQ(by_name["stopped"]["status"]["state"], "stopped");
  EXPECT_TRUE(by_name["notes"]["status"].is_null());
  EXPECT_NE(by_name["notes"]["error"].get<std::string>().find("not a dca database"),
            std::string::npos);
  EXPECT_NE(by_name["corrupt"]["error"].get<std::string>().find("corrupt"), std::string::npos);
  EXPECT_NE(by_name["later"]["error"].get<std::string>().find("does not exist yet"),
            std::string::npos);

  const httplib::Result page = Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  for (const char* state : {">running<", ">finished<", ">stopped<"}) {
    EXPECT_NE(page->body.find(state), std::string::npos) << state;
  }
  EXPECT_NE(page->body.find("not a dca database"), std::string::npos);
}

TEST_F(ServeTest, MetricsAgreeWithTheStatus) {
  const httplib::Result r = Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::vector<Sample> samples = ParseMetrics(r->body);
  EXPECT_EQ(Find(samples, "dca_workers_quarantined", {{"run", "stopped"}}), 1.0);
  for (const char* name : {"running", "finished", "stopped"}) {
    const json status = StatusNow(Db(name));
    const std::map<std::string, std::string> run = {{"run", name}};
    EXPECT_EQ(Find(samples, "dca_up", run), 1.0);
    EXPECT_EQ(Find(samples, "dca_run_info", {{"run", name}, {"state", status["state"]}}), 1.0);
    EXPECT_EQ(Find(samples, "dca_games_done_total", run), status["games"]["done"].get<double>());
    EXPECT_EQ(Find(samples, "dca_games_failed_total", run),
              status["games"]["failed"].get<double>());
    EXPECT_EQ(Find(samples, "dca_games_queued", run), status["games"]["queued"].get<double>());
    EXPECT_EQ(Find(samples, "dca_games_asked_total", run), status["games"]["asked"].get<double>());
    for (const auto& [kind, count] : status["failures"].items()) {
      EXPECT_EQ(Find(samples, "dca_failed_attempts_total", {{"run", name}, {"kind", kind}}),
                count.get<double>())
          << name << " " << kind;
    }
    EXPECT_EQ(Find(samples, "dca_games_per_second", {{"run", name}, {"window", "5m"}}),
              status["games_per_s"]["5m"].get<double>());
    EXPECT_EQ(Find(samples, "dca_workers_active", run),
              static_cast<double>(status["workers"].size()));
    EXPECT_EQ(Find(samples, "dca_workers_quarantined", run),
              static_cast<double>(status["quarantined"].size()));
    EXPECT_EQ(Find(samples, "dca_tests", {{"run", name}, {"phase", "1"}}),
              status["tests"]["phase1"].get<double>());
    if (status["best"].is_object()) {
      EXPECT_EQ(Find(samples, "dca_best_goal_diff", run),
                status["best"]["goal_diff"].get<double>());
      EXPECT_EQ(Find(samples, "dca_best_test", run), status["best"]["test"].get<double>());
    }
    if (status["broker"].is_object()) {
      EXPECT_EQ(Find(samples, "dca_slots", run), status["broker"]["slots"].get<double>());
      EXPECT_EQ(Find(samples, "dca_slots_busy", run), status["broker"]["busy"].get<double>());
      EXPECT_EQ(Find(samples, "dca_workers", run), status["broker"]["workers"].get<double>());
    }
  }
  for (const char* name : {"notes", "corrupt", "later"}) {
    EXPECT_EQ(Find(samples, "dca_up", {{"run", name}}), 0.0) << name;
    EXPECT_FALSE(Find(samples, "dca_games_done_total", {{"run", name}})) << name;
  }
}

TEST_F(ServeTest, PagesShowTheRunItsTestsAndItsGames) {
  const httplib::Result run = Get("/runs/running");
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, 200);
  EXPECT_EQ(run->get_header_value("Content-Type"), "text/html; charset=utf-8");
  for (const char* part :
       {"id=\"summary\"", "id=\"tests-table\"", "<svg class=\"plot\"", "id=\"workers-table\"",
        "id=\"failures-table\"", "id=\"per-opponent\"", "id=\"constraints\"",
        "<section id=\"model\">", "w3, rack 2", "data-live=\"/runs/running/live\""}) {
    EXPECT_NE(run->body.find(part), std::string::npos) << part;
  }
  // The live update carries the same sections.
  const json live = GetJson("/runs/running/live");
  for (const char* id : {"run-header", "summary", "plot", "tests", "per-opponent", "constraints",
                         "model", "workers", "failures", "config"}) {
    ASSERT_TRUE(live["sections"].contains(id)) << id;
    EXPECT_NE(run->body.find(live["sections"][id].get<std::string>().substr(0, 40)),
              std::string::npos)
        << id;
  }
  // The finished run's phase 2 has its annealing chart.
  const httplib::Result finished = Get("/runs/finished");
  ASSERT_TRUE(finished);
  EXPECT_NE(finished->body.find("<svg class=\"plot annealing\""), std::string::npos);

  const httplib::Result games = Get("/runs/running/tests/2");
  ASSERT_TRUE(games);
  EXPECT_EQ(games->status, 200);
  size_t rows = 0;
  for (size_t at = games->body.find("<tr class=\"status-"); at != std::string::npos;
       at = games->body.find("<tr class=\"status-", at + 1)) {
    ++rows;
  }
  EXPECT_EQ(rows, 6u);
  const httplib::Result failed = Get("/runs/running/tests/2?status=failed");
  ASSERT_TRUE(failed);
  EXPECT_NE(failed->body.find("games 1 to 1 of 1"), std::string::npos);
  EXPECT_NE(failed->body.find("<tr class=\"status-failed\" data-job=\"17\">"), std::string::npos);
}

TEST_F(ServeTest, AnUnchangedAnswerIsNotSentAgain) {
  const httplib::Result first = Get("/api/runs/finished/tests");
  ASSERT_TRUE(first);
  const std::string etag = first->get_header_value("ETag");
  ASSERT_FALSE(etag.empty());
  const httplib::Result again = Get("/api/runs/finished/tests", {{"If-None-Match", etag}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
}

TEST_F(ServeTest, BadDatabasesAndBadRequestsGetTheirStatusCodes) {
  const std::vector<std::pair<std::string, int>> cases = {
      {"/runs/nope", 404},
      {"/api/runs/nope", 404},
      {"/runs/notes", 500},
      {"/api/runs/notes", 500},
      {"/runs/corrupt", 500},
      {"/api/runs/corrupt/tests", 500},
      {"/runs/later", 503},
      {"/api/runs/later", 503},
      {"/runs/running/tests/99", 404},
      {"/runs/running/tests/99999999999999999999999", 404},
      {"/api/runs/running/matches?test=two", 400},
      {"/api/runs/running/matches?limit=0", 400},
      {"/api/runs/running/matches?status=lost", 400},
      {"/runs/running/tests/2?opponent=7", 400},
      {"/no/such/page", 404},
      {"/runs/..%2F..%2Fetc%2Fpasswd", 404},
      {"/api/runs/..%2Frunning", 404},
  };
  for (const auto& [path, status] : cases) {
    const httplib::Result r = Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, status) << path << ": " << r->body;
    EXPECT_FALSE(r->body.empty()) << path;
  }
  const httplib::Result missing = Get("/api/runs/notes");
  ASSERT_TRUE(missing);
  EXPECT_NE(json::parse(missing->body)["error"].get<std::string>().find("not a dca database"),
            std::string::npos);
  EXPECT_EQ(Get("/runs/later")->get_header_value("Retry-After"), "5");

  const int port = server_->port();
  EXPECT_EQ(RawStatus(port, "GET /runs/../../etc/passwd HTTP/1.1\r\nHost: x\r\n" +
                                AuthorizationLine() + "\r\n"),
            404);
  EXPECT_EQ(RawStatus(port, "GET /runs/..%2f..%2frunning.db HTTP/1.1\r\nHost: x\r\n" +
                                AuthorizationLine() + "\r\n"),
            404);
  EXPECT_EQ(RawStatus(port, "POST /api/runs HTTP/1.1\r\nHost: x\r\n" + AuthorizationLine() +
                                "Content-Length: 2\r\n\r\n{}"),
            405);
  EXPECT_EQ(RawStatus(port, "DELETE /runs/running HTTP/1.1\r\nHost: x\r\n" + AuthorizationLine() +
                                "\r\n"),
            405);
  EXPECT_EQ(RawStatus(port, "GET /" + std::string(20000, 'a') + " HTTP/1.1\r\nHost: x\r\n" +
                                AuthorizationLine() + "\r\n"),
            414);
  EXPECT_EQ(RawStatus(port, "GET / HTTP/1.1\r\nHost: x\r\n" + AuthorizationLine() +
                                "X-Big: " + std::string(20000, 'b') + "\r\n\r\n"),
            400);
  EXPECT_EQ(RawStatus(port, "PUT /runs/running HTTP/1.1\r\nHost: x\r\n" + AuthorizationLine() +
                                "Content-Length: 1000000\r\n\r\n" + std::string(100000, 'c')),
            405);
  EXPECT_EQ(RawStatus(port, "NONSENSE\r\n\r\n"), 400);

  // And the server goes on serving.
  const httplib::Result after = Get("/runs/running");
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
}

TEST_F(ServeTest, ManyConcurrentClientsAreAllAnswered) {
  constexpr int kClients = 48;
  std::atomic<int> ok{0}, failed{0};
  std::vector<std::thread> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.emplace_back([&, i] {
      const std::string paths[] = {"/runs/running/live", "/metrics", "/api/runs", "/runs/stopped",
                                   "/runs/running/tests/1"};
      for (int round = 0; round < 5; ++round) {
        const httplib::Result r = Get(paths[(i + round) % 5]);
        (r && r->status == 200 ? ok : failed) += 1;
      }
    });
  }
  for (std::thread& client : clients) {
    client.join();
  }
  EXPECT_EQ(ok.load(), kClients * 5);
  EXPECT_EQ(failed.load(), 0);
  EXPECT_EQ(Get("/")->status, 200);
}

// Every user of the machine can connect to 127.0.0.1: only the token opens anything, the
// pages, the API, the metrics, the live updates and the assets alike.
TEST_F(ServeTest, EveryUrlNeedsTheToken) {
  httplib::Client client("127.0.0.1", server_->port());
  client.set_read_timeout(30);
  const std::string wrong = serve::NewToken();
  for (const std::string path :
       {"/", "/live", "/api/runs", "/api/runs/running", "/metrics", "/runs/running",
        "/runs/running/live", "/runs/running/tests/2", "/assets/dca.js", "/no/such/page"}) {
    const httplib::Result none = client.Get(path);
    ASSERT_TRUE(none) << path;
    EXPECT_EQ(none->status, 401) << path;
    EXPECT_EQ(none->body.find("running.db"), std::string::npos) << path << ": " << none->body;
    EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer realm=\"dca\"") << path;
    EXPECT_EQ(client.Get(path, {{"Authorization", "Bearer " + wrong}})->status, 401) << path;
    EXPECT_EQ(
        client
            .Get(path, {{"Cookie", "dca-token-" + std::to_string(server_->port()) + "=" + wrong}})
            ->status,
        401)
        << path;
    EXPECT_EQ(client.Get(path + "?token=" + wrong)->status, 401) << path;
  }
  // A token meant for another server (another port's cookie) opens nothing here either.
  EXPECT_EQ(client.Get("/api/runs", {{"Cookie", "dca-token-1=" + Token()}})->status, 401);
  EXPECT_EQ(client.Get("/api/runs", {{"Authorization", "Bearer " + Token()}})->status, 200);
}

// The printed URL: its ?token= sets the cookie and leads to the same URL without the token,
// which the cookie then opens, as do the links of the page.
TEST_F(ServeTest, TheTokenInTheUrlBecomesACookie) {
  httplib::Client client("127.0.0.1", server_->port());
  client.set_read_timeout(30);
  const httplib::Result first = client.Get("/runs/running/tests/2?status=failed&token=" + Token());
  ASSERT_TRUE(first);
  EXPECT_EQ(first->status, 303);
  EXPECT_EQ(first->get_header_value("Location"), "/runs/running/tests/2?status=failed");
  const std::string cookie = first->get_header_value("Set-Cookie");
  const std::string pair = "dca-token-" + std::to_string(server_->port()) + "=" + Token();
  EXPECT_TRUE(cookie.starts_with(pair + ";")) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
  EXPECT_EQ(client.Get("/?token=" + Token())->get_header_value("Location"), "/");
  for (const std::string path : {"/", "/runs/running", "/runs/running/live", "/metrics"}) {
    const httplib::Result r = client.Get(path, {{"Cookie", "theme=dark; " + pair}});
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path;
  }
}

TEST(ServeTokenFileTest, IsMadePrivateOnceAndReadAfter) {
  testing::TempDir dir;
  const fs::path file = dir.File("serve.token");
  const std::string made = serve::TokenFromFile(file);
  EXPECT_TRUE(std::regex_match(made, std::regex("[0-9a-f]{32}"))) << made;
  struct stat info {};
  ASSERT_EQ(::stat(file.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  EXPECT_EQ(serve::TokenFromFile(file), made);
  EXPECT_NE(serve::NewToken(), serve::NewToken());

  testing::WriteFile(dir.File("mine.token"), "a-token-of-my-own-42\n");
  ::chmod(dir.File("mine.token").c_str(), 0600);
  EXPECT_EQ(serve::TokenFromFile(dir.File("mine.token")), "a-token-of-my-own-42");
  ::chmod(dir.File("mine.token").c_str(), 0644);
  try {
    serve::TokenFromFile(dir.File("mine.token"));
    ADD_FAILURE() << "a token others can read was taken";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("mine.token: other users may read it (mode 644)"),
              std::string::npos)
        << e.what();
  }
  testing::WriteFile(dir.File("short.token"), "abc\n");
  ::chmod(dir.File("short.token").c_str(), 0600);
  EXPECT_THROW(serve::TokenFromFile(dir.File("short.token")), std::runtime_error);
}

TEST(ServeListenTest, AddressesAndTheirLoopbackness) {
  EXPECT_EQ(serve::ParseListen("127.0.0.1:8080"), std::make_pair(std::string("127.0.0.1"), 8080));
  EXPECT_EQ(serve::ParseListen("[::1]:9"), std::make_pair(std::string("::1"), 9));
  EXPECT_EQ(serve::ParseListen("0.0.0.0:0"), std::make_pair(std::string("0.0.0.0"), 0));
  for (const char* bad : {"8080", ":8080", "host:", "host:65536", "host:-1", "::1:80", "a:b"}) {
    EXPECT_THROW(serve::ParseListen(bad), std::invalid_argument) << bad;
  }
  EXPECT_TRUE(serve::IsLoopback("127.0.0.1"));
  EXPECT_TRUE(serve::IsLoopback("127.3.2.1"));
  EXPECT_TRUE(serve::IsLoopback("localhost"));
  EXPECT_TRUE(serve::IsLoopback("::1"));
  EXPECT_FALSE(serve::IsLoopback("0.0.0.0"));
  EXPECT_FALSE(serve::IsLoopback("10.1.2.3"));
  EXPECT_FALSE(serve::IsLoopback("node7"));
}

// A server of `catalog` on a free loopback port, serving on its own thread for its lifetime (so
// that a failed ASSERT still stops it), and clients of it.
class ServerThread {
 public:
  explicit ServerThread(serve::RunCatalog& catalog)
      : server_(catalog, Options(), "the test's files") {
    server_.Bind();
    thread_ = std::thread([this] { server_.Run(); });
  }
  ~ServerThread() {
    server_.Stop();
    thread_.join();
  }
  httplib::Client Client() const {
    httplib::Client client("127.0.0.1", server_.port());
    client.set_read_timeout(30);
    client.set_bearer_token_auth(Token());
    return client;
  }

 private:
  static serve::ServeOptions Options() {
    serve::ServeOptions options;
    options.port = 0;
    options.token = Token();
    return options;
  }
  serve::DashboardServer server_;
  std::thread thread_;
};

// Files an older dca wrote (schemas 2 and 3, without the summaries) are shown by scanning their
// rows, with the status the query reads of them, and left exactly as they were: serve only reads.
TEST(ServeOlderFilesTest, AreShownAndNeverWritten) {
  testing::TempDir dir;
  {
    testing::FixtureWriter writer(dir.File("current.db"));
    testing::WriteRunningFixture(writer);
  }
  std::vector<fs::path> files;
  std::map<fs::path, std::string> bytes;
  for (int version : {2, 3}) {
    const fs::path old = dir.File("schema" + std::to_string(version) + ".db");
    testing::MakeOlderSchema(dir.File("current.db"), old, version);
    files.push_back(old);
    bytes[old] = testing::ReadFile(old.string());
  }
  serve::RunCatalog catalog(files);
  auto serving = std::make_unique<ServerThread>(catalog);
  httplib::Client client = serving->Client();
  for (const fs::path& file : files) {
    const std::string name = file.stem().string();
    for (const std::string& path :
         std::vector<std::string>{"/runs/" + name, "/runs/" + name + "/live",
                                  "/api/runs/" + name + "/workers", "/metrics"}) {
      const httplib::Result r = client.Get(path);
      ASSERT_TRUE(r) << path;
      EXPECT_EQ(r->status, 200) << path << ": " << r->body;
    }
    const httplib::Result status = client.Get("/api/runs/" + name);
    ASSERT_TRUE(status);
    json api = json::parse(status->body);
    for (const char* moment : {"now", "seconds_since_update", "window_s"}) {
      api.erase(moment);
    }
    EXPECT_EQ(api, StatusNow(file)) << name;
    EXPECT_EQ(api["games"]["done"], 15) << name;
  }
  serving.reset();
  for (const fs::path& file : files) {
    EXPECT_EQ(testing::ReadFile(file.string()), bytes[file]) << file << " was changed";
    EXPECT_FALSE(fs::exists(file.string() + "-wal")) << file;
  }
}

// Real batch runs, played to the end by the real master with local workers: an evaluation and a
// round robin are shown as finished runs of their kind, with their tables.
TEST(ServeBatchRunsTest, EvaluateAndTournamentShowTheirTables) {
  testing::TempDir dir;
  json opponents = json::array();
  for (const auto& [name, strength] : {std::pair{"Weak", 0.1}, {"Mid", 0.4}, {"Strong", 0.7}}) {
    opponents.push_back(
        {{"name", name},
         {"surrogate",
          {{"goals_for", {1.0, 5.0}}, {"goals_against", {5.0, 1.0}}, {"strength", strength}}}});
  }
  const json config = {{"run", {{"name", "batch"}, {"seed", 11}}},
                       {"design", {{"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
                       {"opponents", opponents},
                       {"evaluation", {{"kind", "surrogate"}}},
                       {"evaluate",
                        {{"games", 4},
                         {"variants",
                          {{{"name", "variant-low"}, {"surrogate", {{"strength", 0.2}}}},
                           {{"name", "variant-high"}, {"surrogate", {{"strength", 0.8}}}}}}}},
                       {"tournament", {{"games", 4}}}};
  testing::WriteFile(dir.File("config.json"), config.dump(2));
  for (const char* kind : {"evaluate", "tournament"}) {
    const testing::CommandResult r = testing::RunCommand(
        std::string(DCA_MASTER_BINARY) + " " + kind + " --config " + dir.File("config.json") +
        " --db " + dir.File(std::string(kind) + ".db") + " --worker-slots 4");
    ASSERT_EQ(r.exit_code, 0) << kind << ": " << r.err;
  }
  serve::RunCatalog catalog(
      {fs::path(dir.File("evaluate.db")), fs::path(dir.File("tournament.db"))});
  ServerThread serving(catalog);
  httplib::Client client = serving.Client();
  for (const std::string kind : {"evaluate", "tournament"}) {
    const httplib::Result api = client.Get("/api/runs/" + kind);
    ASSERT_TRUE(api);
    const json status = json::parse(api->body);
    EXPECT_EQ(status["kind"], kind);
    EXPECT_EQ(status["state"], "finished");
    EXPECT_EQ(status, [&] {
      json now = StatusNow(dir.File(kind + ".db"));
      now["now"] = status["now"];
      now["seconds_since_update"] = status["seconds_since_update"];
      if (status.contains("window_s")) {
        now["window_s"] = status["window_s"];
      }
      return now;
    }());
    const httplib::Result page = client.Get("/runs/" + kind);
    ASSERT_TRUE(page);
    EXPECT_EQ(page->status, 200);
    // An evaluation's tests are its variants; a round robin's entrants are the opponents.
    EXPECT_NE(page->body.find(kind == "tournament" ? "Strong" : "variant-high"), std::string::npos)
        << kind;
    EXPECT_NE(page->body.find(kind == "tournament" ? "id=\"tournament\"" : "id=\"per-opponent\""),
              std::string::npos)
        << kind;
    EXPECT_EQ(page->body.find("id=\"constraints\""), std::string::npos) << kind;
    EXPECT_EQ(page->body.find("<section id=\"model\">"), std::string::npos) << kind;
  }
}

// A run with dynamic Nash weights: its page plots each opponent's weight over the tests, one
// marker per weights of its history, and its tests table names the weights of each test; the
// HTML report shows the same.
TEST(ServeDynamicWeightsTest, TheRunPageAndTheReportPlotTheWeights) {
  testing::TempDir dir;
  const json tournament = {
      {"complete", true},
      {"teams", {"A", "B", "C"}},
      {"payoff", {{nullptr, 1.0, -1.0}, {-1.0, nullptr, 1.0}, {1.0, -1.0, nullptr}}},
      {"games", {{0, 100, 100}, {100, 0, 100}, {100, 100, 0}}}};
  testing::WriteFile(dir.File("round-robin.json"), tournament.dump());
  json opponents = json::array();
  for (const auto& [name, against] : {std::pair{"A", 3.0}, {"B", 5.0}, {"C", 3.0}}) {
    opponents.push_back(
        {{"name", name},
         {"surrogate", {{"goals_for", {0.0, 2.0}}, {"goals_against", {against, 0.3}}}}});
  }
  const json config = {
      {"run", {{"name", "dynamic"}, {"seed", 5}}},
      {"design", {{"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
      {"opponents", opponents},
      {"evaluation", {{"kind", "surrogate"}}},
      {"fitness", {{"weights", "dynamic-nash"}, {"tournament", "round-robin.json"}}},
      {"search", {{"sequential", {{"enabled", true}}}, {"budget", {{"games", 6000}}}}}};
  testing::WriteFile(dir.File("config.json"), config.dump(2));
  const std::string db = dir.File("dynamic.db");
  const testing::CommandResult r =
      testing::RunCommand(std::string(DCA_MASTER_BINARY) + " run --in-process --config " +
                          dir.File("config.json") + " --db " + db);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json status = StatusNow(db);
  ASSERT_TRUE(status["weights"].is_array()) << status.dump();
  const size_t weights = status["weights"].size();
  ASSERT_GE(weights, 2u) << "the weights moved with the best";

  serve::RunCatalog catalog(std::vector<fs::path>{fs::path(db)});
  ServerThread serving(catalog);
  httplib::Client client = serving.Client();
  const httplib::Result api = client.Get("/api/runs/dynamic");
  ASSERT_TRUE(api);
  EXPECT_EQ(json::parse(api->body)["weights"], status["weights"]);
  const httplib::Result page = client.Get("/runs/dynamic");
  ASSERT_TRUE(page);
  const std::string report_file = dir.File("report.html");
  ASSERT_EQ(testing::RunCommand(std::string(DCA_MASTER_BINARY) + " report --db " + db + " --out " +
                                report_file)
                .exit_code,
            0);
  for (const std::string& html : {page->body, testing::ReadFile(report_file)}) {
    EXPECT_NE(html.find("<svg class=\"plot weights\""), std::string::npos);
    size_t markers = 0;
    for (size_t at = html.find("<g class=\"weights\""); at != std::string::npos;
         at = html.find("<g class=\"weights\"", at + 1)) {
      ++markers;
    }
    EXPECT_EQ(markers, weights);
    EXPECT_NE(html.find("<th class=\"num\">Weights</th>"), std::string::npos);
  }
}

TEST(ServeCatalogTest, AFolderShowsItsRunDatabasesAsTheyAppear) {
  testing::TempDir dir;
  serve::RunCatalog catalog(serve::RunCatalog::Folder{dir.path(), std::chrono::milliseconds(0)});
  EXPECT_TRUE(catalog.List().empty());
  testing::WriteFile(dir.File("notes.txt"), "not a run");
  {
    testing::FixtureWriter writer(dir.File("a.db"));
    testing::WriteFinishedFixture(writer);
  }
  const std::vector<serve::ServedRun> runs = catalog.List();
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].name, "a");
  EXPECT_TRUE(catalog.Find("a"));
  EXPECT_FALSE(catalog.Find("notes.txt"));
  EXPECT_EQ(catalog.Open(runs[0]).State(), "finished");

  EXPECT_THROW(serve::RunCatalog({fs::path("x/a.db"), fs::path("y/a.db")}), std::invalid_argument);
  EXPECT_THROW(serve::RunCatalog(serve::RunCatalog::Folder{dir.File("nowhere")}),
               std::invalid_argument);
}

}  // namespace
}  // namespace dca
