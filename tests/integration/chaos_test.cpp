// The weather of a busy cluster, seeded and bounded in time: while a sequential search plays on
// three workers, every one to three seconds the master is killed -9 and restarted, a worker is
// killed -9 and restarted, or a worker is stopped (SIGSTOP) for longer than the heartbeat's
// liveness and then continued. However often that happens, the run ends by itself with the
// in-process table: no job failed, no lease left open, and no honest worker reported as out of
// line.
#include <signal.h>

#include <memory>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/integration/run_checks.h"
#include "tests/support/process.h"

namespace dca {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::CommandResult;
using testing::FreeTcpPort;
using testing::ReadFile;
using testing::RunCommand;
using testing::TempDir;

using integration::kMaster;
using integration::kWorker;

constexpr int kMasterKills = 10;
constexpr int kWorkers = 3;
constexpr auto kDeadline = 240s;

class Chaos {
 public:
  Chaos(const TempDir& dir, const std::string& config, const std::string& db, bool speculate,
        uint64_t seed)
      : dir_(dir),
        config_(config),
        db_(db),
        speculate_(speculate),
        random_(seed),
        port_(FreeTcpPort()),
        keys_(dir.File(speculate ? "spec-keys" : "nospec-keys")) {
    // Workers that outlive their master reconnect over TCP, as on a cluster: with keys.
    const CommandResult keygen = RunCommand(kMaster + " keygen --out " + keys_);
    EXPECT_EQ(keygen.exit_code, 0) << keygen.err;
    StartMaster();
    for (int w = 0; w < kWorkers; ++w) {
      StartWorker(w);
    }
  }

  // Plays the weather until the run ends by itself; returns the master's last exit code.
  int Play() {
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    std::uniform_int_distribution<int> pause_ms(1000, 3000), stop_ms(1200, 3000);
    std::uniform_int_distribution<int> worker(0, kWorkers - 1);
    std::bernoulli_distribution coin(0.5);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto next =
          std::chrono::steady_clock::now() + std::chrono::milliseconds(pause_ms(random_));
      while (std::chrono::steady_clock::now() < next) {
        ContinueStoppedWorkersDue();
        if (const int code = master_->Wait(20ms); code != -1) {
          if (code != 0 || master_kills_ >= kMasterKills) {
            ContinueAll();
            return code;
          }
          ADD_FAILURE() << "the run ended after " << master_kills_ << " master kills of "
                        << kMasterKills << ": make it longer";
          return code;
        }
      }
      // 0: kill the master (one action in two until it was killed ten times), 1: kill a
      // worker, 2: stop a worker.
      const int what = master_kills_ < kMasterKills && coin(random_) ? 0 : 1 + coin(random_);
      const int w = worker(random_);
      if (what == 0) {
        master_->Signal(SIGKILL);
        master_->Wait(30s);
        ++master_kills_;
        StartMaster();
      } else if (what == 1) {
        if (stopped_until_[w]) {
          workers_[w]->Signal(SIGCONT);
          stopped_until_[w].reset();
        }
        workers_[w]->Signal(SIGKILL);
        workers_[w]->Wait(10s);
        ++worker_kills_;
        StartWorker(w);
      } else if (!stopped_until_[w]) {
        workers_[w]->Signal(SIGSTOP);
        stopped_until_[w] =
            std::chrono::steady_clock::now() + std::chrono::milliseconds(stop_ms(random_));
        ++worker_stops_;
      }
    }
    ContinueAll();
    ADD_FAILURE() << "the run did not end within " << kDeadline.count() << " s";
    return -1;
  }

  std::string MasterLogs() const {
    std::string logs;
    for (int i = 1; i <= master_starts_; ++i) {
      logs += ReadFile(dir_.File(Name("master", i)));
    }
    return logs;
  }
  int master_kills() const { return master_kills_; }
  int worker_kills() const { return worker_kills_; }
  int worker_stops() const { return worker_stops_; }

 private:
  std::string Name(const std::string& what, int i) const {
    return (speculate_ ? "spec-" : "nospec-") + what + std::to_string(i) + ".log";
  }
  void StartMaster() {
    std::vector<std::string> args = {
        kMaster,  "run", "--config", config_,
        "--db",   db_,   "--bind",   "tcp://127.0.0.1:" + std::to_string(port_),
        "--keys", keys_};
    if (!speculate_) {
      args.push_back("--no-speculation");
    }
    master_ = std::make_unique<ChildProcess>(args, dir_.File(Name("master", ++master_starts_)));
  }
  void StartWorker(int w) {
    workers_[w] = std::make_unique<ChildProcess>(
        std::vector<std::string>{kWorker, "--connect", "tcp://127.0.0.1:" + std::to_string(port_),
                                 "--name", "w" + std::to_string(w), "--slots", "2", "--keys",
                                 keys_},
        dir_.File(Name("worker" + std::to_string(w) + "-", ++worker_starts_)));
  }
  void ContinueStoppedWorkersDue() {
    for (int w = 0; w < kWorkers; ++w) {
      if (stopped_until_[w] && std::chrono::steady_clock::now() >= *stopped_until_[w]) {
        workers_[w]->Signal(SIGCONT);
        stopped_until_[w].reset();
      }
    }
  }
  void ContinueAll() {
    for (int w = 0; w < kWorkers; ++w) {
      if (stopped_until_[w]) {
        workers_[w]->Signal(SIGCONT);
        stopped_until_[w].reset();
      }
    }
  }

  const TempDir& dir_;
  const std::string config_, db_;
  const bool speculate_;
  std::mt19937_64 random_;
  const int port_;
  const std::string keys_;
  std::unique_ptr<ChildProcess> master_;
  std::unique_ptr<ChildProcess> workers_[kWorkers];
  std::optional<std::chrono::steady_clock::time_point> stopped_until_[kWorkers];
  int master_starts_ = 0, worker_starts_ = 0;
  int master_kills_ = 0, worker_kills_ = 0, worker_stops_ = 0;
};

// One run of the weather, with or without speculative games; ends with the in-process table.
void ExpectTheWeatherChangesNothing(bool speculate, uint64_t seed) {
  TempDir dir;
  const std::string config = integration::WriteSmallSequentialConfig(dir, 0.01);
  const std::string reference = integration::ReferenceCsv(dir, config);
  const std::string db = dir.File("run.db");
  Chaos chaos(dir, config, db, speculate, seed);
  ASSERT_EQ(chaos.Play(), 0) << chaos.MasterLogs();
  EXPECT_EQ(chaos.master_kills(), kMasterKills);
  EXPECT_GT(chaos.worker_kills(), 0);
  EXPECT_GT(chaos.worker_stops(), 0);
  EXPECT_EQ(integration::TestsCsv(db), reference) << chaos.MasterLogs();
  integration::ExpectEveryTestHasExactlyItsGames(db);
  EXPECT_EQ(integration::QueryInt(db, "SELECT COUNT(*) FROM jobs WHERE state = 'failed'"), 0);
  EXPECT_EQ(integration::QueryInt(db, "SELECT COUNT(*) FROM attempts WHERE ended_at IS NULL"), 0)
      << "leases the finished run never ended";
  EXPECT_GT(
      integration::QueryInt(db,
                            "SELECT COUNT(*) FROM attempts WHERE result = 'lost' AND detail LIKE "
                            "'lost: worker %'"),
      0)
      << "the weather cost leases, or it was no weather";
  // No honest worker is out of line, in the log or in status.
  EXPECT_EQ(chaos.MasterLogs().find("out of line"), std::string::npos) << chaos.MasterLogs();
  const CommandResult status = RunCommand(kMaster + " status --db " + db + " --format json");
  ASSERT_EQ(status.exit_code, 0) << status.err;
  const nlohmann::json outliers = nlohmann::json::parse(status.out)["outliers"];
  EXPECT_EQ(outliers.size(), static_cast<size_t>(kWorkers)) << status.out;
  for (const nlohmann::json& o : outliers) {
    EXPECT_FALSE(o["flagged"].get<bool>()) << o.dump();
  }
}

TEST(Chaos, KillsAndStopsWithSpeculationEndWithTheInProcessTable) {
  ExpectTheWeatherChangesNothing(true, 26);
}

TEST(Chaos, KillsAndStopsWithoutSpeculationEndWithTheInProcessTable) {
  ExpectTheWeatherChangesNothing(false, 27);
}

}  // namespace
}  // namespace dca
