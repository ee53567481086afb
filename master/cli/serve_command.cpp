#include "master/cli/serve_command.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/logging.h"
#include "master/cli/usage.h"
#include "master/serve/access.h"
#include "master/serve/catalog.h"
#include "master/serve/server.h"

namespace dca {

namespace {

struct Options {
  std::vector<std::string> dbs;
  std::string runs;
  std::string listen = "127.0.0.1:8080";
  bool allow_remote = false;
  std::string token_file;
  bool no_auth = false;
  std::string log_level = "info";
};

std::string HostName() {
  char name[256] = {};
  return ::gethostname(name, sizeof name - 1) == 0 ? std::string(name) : "HOST";
}

int Serve(const Options& o, const ServeContext& context) {
  if (o.dbs.empty() == o.runs.empty()) {
    throw UsageError("serve: give --db (one or more run databases) or --runs DIR, not both");
  }
  serve::ServeOptions options;
  try {
    std::tie(options.host, options.port) = serve::ParseListen(o.listen);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const bool loopback = serve::IsLoopback(options.host);
  if (!loopback && !o.allow_remote) {
    throw UsageError("--listen " + o.listen +
                     ": not a loopback address, so the pages would show the runs to anyone who "
                     "can reach the port; add --allow-remote to do that, or keep 127.0.0.1 and "
                     "use an ssh tunnel");
  }
  if (o.no_auth && !o.token_file.empty()) {
    throw UsageError("--no-auth and --token-file: give one of them (--no-auth: no token at all)");
  }
  options.no_auth = o.no_auth;
  if (!o.no_auth) {
    try {
      options.token = o.token_file.empty() ? serve::NewToken() : serve::TokenFromFile(o.token_file);
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
  }
  std::unique_ptr<serve::RunCatalog> catalog;
  std::string source;
  try {
    if (o.runs.empty()) {
      std::vector<std::filesystem::path> files(o.dbs.begin(), o.dbs.end());
      catalog = std::make_unique<serve::RunCatalog>(files);
      source = files.size() == 1 ? files[0].string() : std::to_string(files.size()) + " databases";
    } else {
      catalog = std::make_unique<serve::RunCatalog>(serve::RunCatalog::Folder{o.runs});
      source = "every run database in " + o.runs;
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  SetUpLogging(o.log_level);

  serve::DashboardServer server(*catalog, options, source);
  server.Bind();
  const std::string address =
      (options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host) +
      ":" + std::to_string(server.port());
  // The URL to open carries the token, as Jupyter prints one; the browser keeps it in a cookie.
  const std::string query = o.no_auth ? "" : "?token=" + options.token;
  *context.out << "serving " << source << " (read-only; Ctrl-C stops); open http://" << address
               << "/" << query << "\n";
  if (loopback) {
    *context.out << "from a laptop: ssh -N -L " << server.port() << ":localhost:" << server.port()
                 << " " << HostName() << ", then open http://localhost:" << server.port() << "/"
                 << query << "\n";
  }
  if (o.no_auth) {
    *context.out << "warning: --no-auth: anyone who can connect to " << address
                 << (loopback ? " (every user of this machine)" : "")
                 << " can read the runs, their API and metrics\n";
  } else if (!loopback) {
    *context.out << "warning: listening on " << address
                 << ": anyone who can reach this port and learns the token can read the runs; "
                    "the token travels in clear text (plain HTTP)\n";
  }
  context.out->flush();

  context.install_stop_handlers();
  std::atomic<bool> served{false};
  std::thread stopper([&] {
    while (!context.stop->load() && !served.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    server.Stop();
  });
  const bool ok = server.Run();
  served = true;
  stopper.join();
  if (!ok) {
    *context.err << "error: the server stopped unexpectedly\n";
    return kExitFailure;
  }
  return 0;
}

}  // namespace

void AddServeCommand(CLI::App& app, std::function<int()>& action, ServeContext context) {
  auto o = std::make_shared<Options>();
  CLI::App* serve = app.add_subcommand(
      "serve", "serve a read-only live dashboard, JSON API and Prometheus metrics of runs");
  serve->add_option("--db", o->dbs, "a run database to show (repeat for more)");
  serve->add_option("--runs", o->runs, "a folder: show every run database in it, new ones too");
  serve->add_option("--listen", o->listen, "HOST:PORT to listen on (default 127.0.0.1:8080)");
  serve->add_flag(
      "--allow-remote", o->allow_remote,
      "allow a non-loopback --listen address (anyone reaching it with the token reads the "
      "runs)");
  serve->add_option("--token-file", o->token_file,
                    "read the token from FILE (made, mode 0600, with a new token if missing): "
                    "it outlives a restart and Prometheus can send it (default: a new token "
                    "each start)");
  serve->add_flag("--no-auth", o->no_auth,
                  "no token: anyone who can connect reads the runs (a trusted network only)");
  serve->add_option("--log-level", o->log_level, "trace, debug (every request), info, warn, error");
  serve->callback([o, context, &action] {
    action = [o, context] { return Guarded([&] { return Serve(*o, context); }, *context.err); };
  });
}

}  // namespace dca
