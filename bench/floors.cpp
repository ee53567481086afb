#include "bench/floors.h"

#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <stdexcept>
#include <thread>
#include <vector>

#include <zmq.hpp>

#include "bench/support.h"
#include "master/store/run_store.h"

namespace dca::bench {

FloorResult ZmqFloor(int64_t games, int workers, int slots, size_t job_bytes, size_t result_bytes) {
  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::sndhwm, 0);
  router.set(zmq::sockopt::rcvhwm, 0);
  router.set(zmq::sockopt::linger, 0);
  router.bind("tcp://127.0.0.1:*");
  const std::string endpoint = router.get(zmq::sockopt::last_endpoint);

  // Each peer answers every job with a result until it gets an empty frame.
  std::vector<std::thread> peers;
  for (int w = 0; w < workers; ++w) {
    peers.emplace_back([&endpoint, result_bytes] {
      zmq::context_t own;
      zmq::socket_t dealer(own, zmq::socket_type::dealer);
      dealer.set(zmq::sockopt::sndhwm, 0);
      dealer.set(zmq::sockopt::rcvhwm, 0);
      dealer.set(zmq::sockopt::linger, 1000);
      dealer.connect(endpoint);
      const std::string result(result_bytes, 'r');
      dealer.send(zmq::buffer(std::string("hello")), zmq::send_flags::none);
      while (true) {
        zmq::message_t job;
        (void)dealer.recv(job, zmq::recv_flags::none);
        if (job.size() == 0) {
          return;
        }
        dealer.send(zmq::buffer(result), zmq::send_flags::none);
      }
    });
  }

  std::vector<std::string> ids;
  while (static_cast<int>(ids.size()) < workers) {
    zmq::message_t id, hello;
    (void)router.recv(id, zmq::recv_flags::none);
    (void)router.recv(hello, zmq::recv_flags::none);
    ids.push_back(id.to_string());
  }
  const std::string job(job_bytes, 'j');
  auto send_job = [&](const std::string& id) {
    router.send(zmq::buffer(id), zmq::send_flags::sndmore);
    router.send(zmq::buffer(job), zmq::send_flags::none);
  };

  const double cpu_before = SelfCpuSeconds();
  const Clock::time_point start = Clock::now();
  int64_t sent = 0, received = 0;
  for (int s = 0; s < slots; ++s) {
    for (const std::string& id : ids) {
      if (sent < games) {
        send_job(id);
        ++sent;
      }
    }
  }
  while (received < games) {
    zmq::message_t id, result;
    (void)router.recv(id, zmq::recv_flags::none);
    (void)router.recv(result, zmq::recv_flags::none);
    ++received;
    if (sent < games) {
      send_job(id.to_string());
      ++sent;
    }
  }
  FloorResult floor{games, Seconds(Clock::now() - start), SelfCpuSeconds() - cpu_before};
  for (const std::string& id : ids) {
    router.send(zmq::buffer(id), zmq::send_flags::sndmore);
    router.send(zmq::message_t(), zmq::send_flags::none);
  }
  for (std::thread& peer : peers) {
    peer.join();
  }
  return floor;
}

namespace {

void Check(sqlite3* db, int rc, const char* what) {
  if (rc != SQLITE_OK && rc != SQLITE_DONE && rc != SQLITE_ROW) {
    throw std::runtime_error(std::string(what) + ": " + sqlite3_errmsg(db));
  }
}

void Exec(sqlite3* db, const char* sql) {
  Check(db, sqlite3_exec(db, sql, nullptr, nullptr, nullptr), sql);
}

}  // namespace

FloorResult SqliteFloor(const std::string& path, int64_t games, int64_t jobs_batch,
                        int64_t attempts_batch, const std::string& worker,
                        const std::string& assignment) {
  std::filesystem::remove(path);
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
  // dca's own schema, tables and indexes exactly, from the store that creates it.
  { RunStore::Open(path, RunStore::Mode::kReadWrite); }
  sqlite3* db = nullptr;
  Check(db, sqlite3_open(path.c_str(), &db), "open");
  Exec(db, "PRAGMA journal_mode=WAL");
  Exec(db, "PRAGMA synchronous=NORMAL");

  sqlite3_stmt* job = nullptr;
  sqlite3_stmt* attempt = nullptr;
  Check(db,
        sqlite3_prepare_v2(db,
                           "INSERT INTO jobs(job, test, opponent, game, seed, side, assignment, "
                           "state, worker, attempt, goals_for, goals_against, duration_s, "
                           "finished_at) VALUES (?1, ?2, 0, ?3, ?4, 'left', ?5, 'done', ?6, 1, 1, "
                           "2, 0.0, ?7)",
                           -1, &job, nullptr),
        "prepare");
  Check(db,
        sqlite3_prepare_v2(db,
                           "INSERT INTO attempts(job, attempt, worker, leased_at, ended_at, "
                           "result, detail) VALUES (?1, 1, ?2, ?3, ?3, 'ok', '')",
                           -1, &attempt, nullptr),
        "prepare");
  const std::string stamp = FormatTimestamp(std::chrono::system_clock::now());

  const double cpu_before = SelfCpuSeconds();
  const Clock::time_point start = Clock::now();
  // Jobs and attempts interleave as in a run: a test's jobs, then its games' leases and results.
  for (int64_t first = 0; first < games; first += jobs_batch) {
    const int64_t last = std::min(games, first + jobs_batch);
    Exec(db, "BEGIN IMMEDIATE");
    for (int64_t id = first; id < last; ++id) {
      sqlite3_bind_int64(job, 1, id + 1);
      sqlite3_bind_int64(job, 2, first / jobs_batch);
      sqlite3_bind_int64(job, 3, id - first);
      sqlite3_bind_int64(job, 4, (id * 2654435761) % 2147483647);
      sqlite3_bind_text(job, 5, assignment.c_str(), -1, SQLITE_STATIC);
      sqlite3_bind_text(job, 6, worker.c_str(), -1, SQLITE_STATIC);
      sqlite3_bind_text(job, 7, stamp.c_str(), -1, SQLITE_STATIC);
      Check(db, sqlite3_step(job), "insert job");
      sqlite3_reset(job);
    }
    Exec(db, "COMMIT");
    for (int64_t batch = first; batch < last; batch += attempts_batch) {
      Exec(db, "BEGIN IMMEDIATE");
      for (int64_t id = batch; id < std::min(last, batch + attempts_batch); ++id) {
        sqlite3_bind_int64(attempt, 1, id + 1);
        sqlite3_bind_text(attempt, 2, worker.c_str(), -1, SQLITE_STATIC);
        sqlite3_bind_text(attempt, 3, stamp.c_str(), -1, SQLITE_STATIC);
        Check(db, sqlite3_step(attempt), "insert attempt");
        sqlite3_reset(attempt);
      }
      Exec(db, "COMMIT");
    }
  }
  FloorResult floor{games, Seconds(Clock::now() - start), SelfCpuSeconds() - cpu_before};
  sqlite3_finalize(job);
  sqlite3_finalize(attempt);
  sqlite3_close(db);
  return floor;
}

}  // namespace dca::bench
