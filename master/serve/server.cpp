#include "master/serve/server.h"

#include <arpa/inet.h>
#include <sys/socket.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <httplib.h>
#include <spdlog/spdlog.h>

#include "master/query/formats.h"
#include "master/query/matches.h"
#include "master/query/status.h"
#include "master/query/workers.h"
#include "master/report/sections.h"
#include "master/serve/access.h"
#include "master/serve/api.h"
#include "master/serve/assets.h"
#include "master/serve/pages.h"
#include "master/serve/snapshot.h"

namespace dca::serve {

namespace {

using httplib::Request;
using httplib::Response;

constexpr const char* kHtml = "text/html; charset=utf-8";
constexpr const char* kJson = "application/json";
// A page of games holds at most this many; the API's `limit` too.
constexpr int64_t kGamesPerPage = 100;
constexpr int64_t kMaxApiGames = 10000;

// What a handler answers instead of its page: the status code and why.
struct HttpError {
  int status = 500;
  std::string message;
};

// What the server says of a status code httplib set itself (a request it could not read).
std::string Reason(int status) {
  switch (status) {
    case 400:
      return "the request could not be read";
    case 413:
      return "the request is too large";
    case 414:
      return "the URL is too long";
    case 431:
      return "the request's headers are too large";
    default:
      return "HTTP status " + std::to_string(status);
  }
}

// Whether the request is for the API (answered in JSON) or for a page (answered in HTML).
bool WantsJson(const Request& request) {
  return request.path.starts_with("/api/") || request.path == "/metrics" ||
         request.path.ends_with("/live");
}

std::string ErrorJson(const std::string& message) {
  return nlohmann::json{{"error", message}}.dump(-1, ' ', false,
                                                 nlohmann::json::error_handler_t::replace) +
         "\n";
}

// Sends `body` with an ETag, or 304 when the client has this very body already: a page polled
// every two seconds mostly has.
void Send(const Request& request, Response& response, const std::string& body,
          const char* content_type) {
  const std::string etag = "\"" + Fnv1a64Hex(body) + "\"";
  response.set_header("ETag", etag);
  response.set_header("Cache-Control", "no-cache");
  if (request.get_header_value("If-None-Match") == etag) {
    response.status = 304;
    return;
  }
  response.set_content(body, content_type);
}

void SendError(const Request& request, Response& response, const HttpError& error) {
  response.status = error.status;
  response.set_header("Cache-Control", "no-store");
  if (error.status == 503) {
    response.set_header("Retry-After", "5");
  }
  if (WantsJson(request)) {
    response.set_content(ErrorJson(error.message), kJson);
  } else {
    response.set_content(Document(ErrorPage(error.status, error.message)), kHtml);
  }
}

// A query parameter as a number in [lo, hi], or HttpError 400 naming it.
std::optional<int64_t> NumberParam(const Request& request, const char* name, int64_t lo,
                                   int64_t hi) {
  if (!request.has_param(name) || request.get_param_value(name).empty()) {
    return std::nullopt;
  }
  const std::string text = request.get_param_value(name);
  int64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || value < lo || value > hi) {
    throw HttpError{400, std::string(name) + ": expected a whole number from " +
                             std::to_string(lo) + " to " + std::to_string(hi) + ", got '" + text +
                             "'"};
  }
  return value;
}

// The page of jobs the query string asks for (test, opponent, status, worker, offset, limit).
JobFilter FilterOf(const Request& request, const std::vector<std::string>& opponents,
                   int64_t default_limit, int64_t max_limit) {
  JobFilter filter;
  filter.test = NumberParam(request, "test", 0, INT64_MAX);
  if (const auto opponent = NumberParam(request, "opponent", 0, INT32_MAX)) {
    if (!opponents.empty() && *opponent >= static_cast<int64_t>(opponents.size())) {
      throw HttpError{
          400, "opponent: the run has opponents 0 to " + std::to_string(opponents.size() - 1)};
    }
    filter.opponent = static_cast<int>(*opponent);
  }
  if (request.has_param("status") && !request.get_param_value("status").empty()) {
    const std::string status = request.get_param_value("status");
    if (status != "queued" && status != "done" && status != "failed") {
      throw HttpError{400, "status: expected queued, done or failed, got '" + status + "'"};
    }
    filter.state = status;
  }
  if (request.has_param("worker") && !request.get_param_value("worker").empty()) {
    filter.worker = request.get_param_value("worker");
  }
  filter.offset = NumberParam(request, "offset", 0, INT64_MAX).value_or(0);
  filter.limit = NumberParam(request, "limit", 1, max_limit).value_or(default_limit);
  return filter;
}

// How many jobs of the test match the filter, from the job totals.
int64_t Matching(const RunSnapshot& run, int64_t test, const JobFilter& filter) {
  int64_t matching = 0;
  for (const OutcomeTotals& t : run.outcomes) {
    if (t.test != test || (filter.opponent && t.opponent != *filter.opponent)) {
      continue;
    }
    matching += !filter.state               ? t.jobs.total
                : *filter.state == "done"   ? t.jobs.done
                : *filter.state == "failed" ? t.jobs.failed
                                            : t.jobs.queued();
  }
  return matching;
}

}  // namespace

std::pair<std::string, int> ParseListen(std::string_view text) {
  const auto fail = [&] {
    return std::invalid_argument("--listen: expected HOST:PORT such as 127.0.0.1:8080, got '" +
                                 std::string(text) + "'");
  };
  const size_t colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0) {
    throw fail();
  }
  std::string host(text.substr(0, colon));
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);  // [::1]
  } else if (host.find(':') != std::string::npos) {
    throw fail();  // an IPv6 address needs its brackets
  }
  const std::string_view digits = text.substr(colon + 1);
  int port = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), port);
  if (ec != std::errc() || end != digits.data() + digits.size() || port < 0 || port > 65535) {
    throw std::invalid_argument("--listen " + std::string(text) +
                                ": expected a port from 0 to 65535 after the colon");
  }
  return {host, port};
}

bool IsLoopback(const std::string& host) {
  if (host == "localhost" || host == "::1") {
    return true;
  }
  in_addr address{};
  return inet_pton(AF_INET, host.c_str(), &address) == 1 && (ntohl(address.s_addr) >> 24) == 127;
}

class DashboardServer::Handlers {
 public:
  Handlers(RunCatalog& catalog, const ServeOptions& options, std::string source)
      : catalog_(catalog), options_(options), source_(std::move(source)) {
    if (!options.no_auth && options.token.empty()) {
      throw std::invalid_argument("serve: a token is needed (or no_auth)");
    }
    const int threads = options.threads;
    http.new_task_queue = [threads] {
      return new httplib::ThreadPool(static_cast<size_t>(threads));
    };
    // A client that holds a connection without asking holds a thread: short timeouts. The
    // pages poll every 2 s, so a kept-alive connection is mostly reused anyway.
    http.set_keep_alive_max_count(100);
    http.set_keep_alive_timeout(3);
    http.set_read_timeout(5);
    http.set_write_timeout(10);
    http.set_payload_max_length(64 * 1024);
    // SO_REUSEADDR, so that a restarted server gets its port back at once, but not httplib's
    // default SO_REUSEPORT, with which a second server on a taken port would start unnoticed.
    http.set_socket_options([](int socket) {
      const int yes = 1;
      ::setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    http.set_default_headers({
        {"X-Content-Type-Options", "nosniff"},
        {"Referrer-Policy", "no-referrer"},
        {"Content-Security-Policy",
         "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
         "img-src 'self' data:; connect-src 'self'; form-action 'self'; frame-ancestors 'none'; "
         "base-uri 'none'"},
    });
    http.set_pre_routing_handler([this](const Request& request, Response& response) {
      if (Refused(request, response)) {
        return httplib::Server::HandlerResponse::Handled;
      }
      if (request.method == "GET" || request.method == "HEAD") {
        return httplib::Server::HandlerResponse::Unhandled;
      }
      response.set_header("Allow", "GET, HEAD");
      SendError(request, response,
                {405, request.method + " is not allowed: the server only reads"});
      return httplib::Server::HandlerResponse::Handled;
    });
    http.set_error_handler([](const Request& request, Response& response) {
      if (!response.body.empty()) {
        return;
      }
      const int status = response.status;
      SendError(request, response,
                {status, status == 404 ? "no such page: " + request.path : Reason(status)});
    });
    http.set_exception_handler(
        [](const Request& request, Response& response, std::exception_ptr exception) {
          std::string what = "internal error";
          try {
            std::rethrow_exception(exception);
          } catch (const std::exception& e) {
            what = e.what();
          } catch (...) {
          }
          spdlog::error("{} {}: {}", request.method, request.path, what);
          SendError(request, response, {500, what});
        });
    http.set_logger([](const Request& request, const Response& response) {
      spdlog::debug("{} {} {}", request.method, request.path, response.status);
    });
    Route();
  }

  httplib::Server http;

  // Once the port is known (it names the cookie): from now on only requests with the token
  // are answered, unless the options say no_auth.
  void Protect(int port) {
    if (!options_.no_auth) {
      access_.emplace(options_.token, port);
    }
  }

 private:
  // Answers a request without the token (401) or with it in the URL (the cookie and a
  // redirect to the URL without it); true when the request is answered so.
  bool Refused(const Request& request, Response& response) const {
    if (!access_) {
      return false;
    }
    std::optional<std::string> url_token;
    if (request.has_param("token")) {
      url_token = request.get_param_value("token");
    }
    switch (access_->Check(request.get_header_value("Authorization"),
                           request.get_header_value("Cookie"), url_token)) {
      case Access::kGranted:
        return false;
      case Access::kGrantedByUrl:
        response.set_header("Set-Cookie", access_->SetCookie());
        response.set_header("Cache-Control", "no-store");
        response.set_redirect(AccessCheck::WithoutToken(request.target), 303);
        return true;
      case Access::kRefused:
        break;
    }
    response.set_header("WWW-Authenticate", "Bearer realm=\"dca\"");
    SendError(request, response,
              {401, url_token ? "wrong token: open the URL dca-master serve printed"
                              : "this needs the token: open the URL dca-master serve printed "
                                "(it ends in ?token=...), or send Authorization: Bearer TOKEN"});
    return true;
  }

  // Wraps a handler: an HttpError or StoreError becomes its page or JSON.
  httplib::Server::Handler Guard(std::function<void(const Request&, Response&)> handler) {
    return [handler = std::move(handler)](const Request& request, Response& response) {
      try {
        handler(request, response);
      } catch (const HttpError& error) {
        SendError(request, response, error);
      }
    };
  }

  void Route() {
    http.Get("/", Guard([this](const Request& q, Response& r) {
               Send(q, r, Document(RunsPage(Lines(), source_), "/live"), kHtml);
             }));
    http.Get("/live", Guard([this](const Request& q, Response& r) {
               Send(q, r, LiveJson(RunsPage(Lines(), source_)), kJson);
             }));
    http.Get(
        R"(/runs/([^/]+))", Guard([this](const Request& q, Response& r) {
          const ServedRun run = Find(q.matches[1]);
          Send(q, r,
               Document(RunPage(run.name, Snapshot(run), Layout()), RunPath(run.name) + "/live"),
               kHtml);
        }));
    http.Get(R"(/runs/([^/]+)/live)", Guard([this](const Request& q, Response& r) {
               const ServedRun run = Find(q.matches[1]);
               Send(q, r, LiveJson(RunPage(run.name, Snapshot(run), Layout())), kJson);
             }));
    http.Get(R"(/runs/([^/]+)/tests/(\d+))", Guard([this](const Request& q, Response& r) {
               const std::string live =
                   q.path + "/live" + (q.params.empty() ? "" : "?" + QueryString(q));
               Send(q, r, Document(Games(q), live), kHtml);
             }));
    http.Get(R"(/runs/([^/]+)/tests/(\d+)/live)", Guard([this](const Request& q, Response& r) {
               Send(q, r, LiveJson(Games(q)), kJson);
             }));
    http.Get("/api/runs", Guard([this](const Request& q, Response& r) {
               Send(q, r, RunsJson(Lines()), kJson);
             }));
    http.Get(R"(/api/runs/([^/]+))", Guard([this](const Request& q, Response& r) {
               const ServedRun run = Find(q.matches[1]);
               const RunStore store = Open(run);
               Send(
                   q, r,
                   FormatStatus(ReadStatus(store, std::chrono::system_clock::now()), Format::kJson),
                   kJson);
             }));
    http.Get(R"(/api/runs/([^/]+)/(tests|constraints|workers))",
             Guard([this](const Request& q, Response& r) {
               const ServedRun run = Find(q.matches[1]);
               const RunStore store = Open(run);
               const std::string what = q.matches[2];
               std::string body;
               store.ReadConsistently([&] {
                 body = what == "tests" ? FormatTests(store.LoadTests(), Format::kJson)
                        : what == "constraints"
                            ? FormatConstraints(store.LoadConstraints(), Format::kJson)
                            : FormatWorkers(ReadWorkers(store), Format::kJson);
               });
               Send(q, r, body, kJson);
             }));
    http.Get(R"(/api/runs/([^/]+)/matches)", Guard([this](const Request& q, Response& r) {
               const ServedRun run = Find(q.matches[1]);
               const RunStore store = Open(run);
               std::ostringstream out;
               store.ReadConsistently([&] {
                 const std::vector<std::string> opponents =
                     OpponentNames(store.StoredConfig().value_or(nlohmann::json::object()));
                 const JobFilter filter = FilterOf(q, opponents, kMaxApiGames, kMaxApiGames);
                 WriteMatches([&](const auto& visit) { store.ForEachJob(filter, visit); },
                              opponents, Format::kJson, out);
               });
               Send(q, r, out.str(), kJson);
             }));
    http.Get("/metrics", Guard([this](const Request& q, Response& r) {
               Send(q, r, MetricsText(Lines()), "text/plain; version=0.0.4; charset=utf-8");
             }));
    http.Get("/assets/dca.css", [](const Request& q, Response& r) {
      Send(q, r, StyleSheet(), "text/css; charset=utf-8");
    });
    http.Get("/assets/dca.js", [](const Request& q, Response& r) {
      Send(q, r, std::string(Script()), "text/javascript; charset=utf-8");
    });
  }

  static std::string QueryString(const Request& request) {
    std::string query;
    for (const auto& [key, value] : request.params) {
      query += (query.empty() ? "" : "&") + httplib::detail::encode_query_param(key) + "=" +
               httplib::detail::encode_query_param(value);
    }
    return query;
  }

  ServedRun Find(const std::string& name) {
    std::optional<ServedRun> run = catalog_.Find(name);
    if (!run) {
      throw HttpError{404, "no run named '" + name + "'"};
    }
    return *run;
  }

  RunStore Open(const ServedRun& run) {
    std::error_code error;
    if (!std::filesystem::exists(run.path, error)) {
      throw HttpError{503, run.path.string() +
                               " does not exist yet; it appears when its master "
                               "starts the run"};
    }
    try {
      return catalog_.Open(run);
    } catch (const StoreError& e) {
      throw HttpError{500, e.what()};
    }
  }

  RunSnapshot Snapshot(const ServedRun& run) {
    const RunStore store = Open(run);
    try {
      return ReadSnapshot(store, std::chrono::system_clock::now(), /*with_model=*/true);
    } catch (const StoreError& e) {
      throw HttpError{500, e.what()};
    }
  }

  std::vector<RunLine> Lines() {
    std::vector<RunLine> lines;
    for (const ServedRun& run : catalog_.List()) {
      RunLine line{run, std::nullopt, ""};
      try {
        const RunStore store = Open(run);
        line.status = ReadStatus(store, std::chrono::system_clock::now());
      } catch (const HttpError& e) {
        line.error = e.message;
      } catch (const StoreError& e) {
        line.error = e.what();
      }
      lines.push_back(std::move(line));
    }
    return lines;
  }

  Page Games(const Request& q) {
    const ServedRun run = Find(q.matches[1]);
    int64_t test = 0;
    const std::string digits = q.matches[2];
    if (std::from_chars(digits.data(), digits.data() + digits.size(), test).ec != std::errc()) {
      throw HttpError{404, "no test " + digits};
    }
    const RunStore store = Open(run);
    GamesView view;
    RunSnapshot snapshot;
    store.ReadConsistently([&] {
      snapshot = ReadSnapshot(store, std::chrono::system_clock::now(), /*with_model=*/false);
      view.name = run.name;
      view.test = test;
      view.filter = FilterOf(q, snapshot.opponents, kGamesPerPage, kGamesPerPage);
      view.filter.test = test;
      view.matching = Matching(snapshot, test, view.filter);
      if (view.matching == 0 && Matching(snapshot, test, JobFilter{}) == 0 &&
          std::none_of(snapshot.tests.begin(), snapshot.tests.end(),
                       [&](const TestRecord& t) { return t.index == test; })) {
        throw HttpError{404, "run '" + run.name + "' has no test " + std::to_string(test)};
      }
      view.jobs = store.LoadJobs(view.filter);
    });
    view.run = &snapshot;
    return TestPage(view);
  }

  // The constraint graph, laid out once per distinct DOT text: Graphviz is a process to start,
  // and a page polled every two seconds mostly shows the same graph.
  GraphLayout Layout() {
    return [this](const std::string& dot) {
      std::lock_guard lock(graphs_mutex_);
      if (auto it = graphs_.find(dot); it != graphs_.end()) {
        return it->second;
      }
      if (graphs_.size() > 64) {
        graphs_.clear();
      }
      report::GraphvizSvg graph =
          report::LayOutConstraints(dot, options_.dot_program, std::chrono::seconds(30));
      graphs_.emplace(dot, graph);
      return graph;
    };
  }

  RunCatalog& catalog_;
  ServeOptions options_;
  std::string source_;
  std::optional<AccessCheck> access_;  // set by Protect, before the first request
  std::mutex graphs_mutex_;
  std::map<std::string, report::GraphvizSvg> graphs_;
};

DashboardServer::DashboardServer(RunCatalog& catalog, ServeOptions options, std::string source)
    : catalog_(catalog),
      options_(std::move(options)),
      handlers_(std::make_unique<Handlers>(catalog_, options_, std::move(source))) {}

DashboardServer::~DashboardServer() = default;

void DashboardServer::Bind() {
  errno = 0;
  if (options_.port == 0) {
    port_ = handlers_->http.bind_to_any_port(options_.host);
  } else {
    port_ = handlers_->http.bind_to_port(options_.host, options_.port) ? options_.port : -1;
  }
  if (port_ < 0) {
    const int error = errno;
    throw std::runtime_error("cannot listen on " + options_.host + ":" +
                             std::to_string(options_.port) +
                             (error != 0 ? std::string(": ") + std::strerror(error) : ""));
  }
  handlers_->Protect(port_);
}

bool DashboardServer::Run() {
  return handlers_->http.listen_after_bind();
}

void DashboardServer::Stop() {
  handlers_->http.stop();
}

}  // namespace dca::serve
