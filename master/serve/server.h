// The HTTP server of `dca-master serve` (cpp-httplib): the pages, the JSON API and /metrics of
// the runs of a catalog, read-only. docs/serve.md lists every URL and its status codes.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "master/serve/catalog.h"

namespace dca::serve {

struct ServeOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: a free port, chosen when binding
  std::string dot_program = "dot";
  int threads = 16;  // requests answered at once; more wait
  // Every request must carry this token (access.h), unless no_auth: then anyone who can
  // connect reads everything.
  std::string token;
  bool no_auth = false;
};

// "127.0.0.1:8080", "localhost:8080", "[::1]:8080", "0.0.0.0:8080" as host and port. Throws
// std::invalid_argument saying what was expected.
std::pair<std::string, int> ParseListen(std::string_view text);
// Whether `host` names only this machine (127.0.0.0/8, ::1, localhost).
bool IsLoopback(const std::string& host);

class DashboardServer {
 public:
  // `source` says where the runs come from, for the runs page ("runs/*.db", "2 databases").
  // Throws std::invalid_argument without a token unless no_auth.
  DashboardServer(RunCatalog& catalog, ServeOptions options, std::string source);
  ~DashboardServer();
  DashboardServer(const DashboardServer&) = delete;
  DashboardServer& operator=(const DashboardServer&) = delete;

  // Throws std::runtime_error naming the address when it cannot be bound.
  void Bind();
  int port() const { return port_; }
  // Answers requests until Stop(); returns false if the server failed.
  bool Run();
  // From any thread.
  void Stop();

 private:
  class Handlers;
  RunCatalog& catalog_;
  ServeOptions options_;
  int port_ = 0;
  std::unique_ptr<Handlers> handlers_;
};

}  // namespace dca::serve
