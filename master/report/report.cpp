#include "master/report/report.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <optional>
#include <stdexcept>
#include <vector>

#include <spdlog/fmt/fmt.h>
#include <nlohmann/json.hpp>

#include "master/query/formats.h"
#include "master/report/graphviz.h"
#include "master/report/html.h"
#include "master/report/opponents.h"
#include "master/report/plot.h"
#include "master/report/sections.h"
#include "master/search/records.h"

namespace dca {

namespace {

using nlohmann::json;
using report::Count;
using report::Find;
using report::Plain;
using report::RunView;

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return text;
}

std::string Header(const RunView& run, const ReportOptions& options, std::string_view name) {
  const std::string state_class = run.state == "finished"  ? "finished"
                                  : run.state == "running" ? "running"
                                  : run.state == "stopped" ? "stopped"
                                                           : "other";
  std::string out = "<header>\n<h1>" + html::Escape(name) + "<span class=\"state " + state_class +
                    "\">" + html::Escape(run.state) + "</span></h1>\n";
  out += "<p class=\"sub\">Run database <code>" + html::Escape(run.db) +
         "</code> &middot; report written " +
         html::Escape(options.generated_at.empty() ? UtcNow() : options.generated_at) +
         " by <code>dca-master report</code></p>\n";
  // A master that was killed leaves "running" behind, so that note covers a stopped run too.
  if (run.state == "running" || run.state == "stopped") {
    out += "<p class=\"note warn\" id=\"not-finished\">The run has not finished.";
    if (run.progress && run.progress->is_object() && run.progress->contains("test")) {
      const json& p = *run.progress;
      out += " Its last recorded progress: test " + html::Escape(Plain(&p["test"]));
      if (p.contains("phase")) {
        out += " (phase " + html::Escape(Plain(&p["phase"])) + ")";
      }
      if (p.contains("games_done") && p.contains("games_asked")) {
        out += ", " + html::Escape(Count(&p["games_done"])) + " of " +
               html::Escape(Count(&p["games_asked"])) + " games";
      }
      if (run.broker && run.broker->is_object() && run.broker->contains("workers")) {
        out += ", " + html::Escape(Plain(&(*run.broker)["workers"])) + " worker(s) connected";
      }
      out += ".";
    }
    out +=
        " If it is still going, run the report again and reload the page to see more; if it "
        "was stopped, the same <code>dca-master run</code> command resumes it.</p>\n";
  }
  return out + "</header>\n";
}

std::string Cards(const RunView& run) {
  std::string out = "<div class=\"cards\">\n";
  if (!run.tests.empty()) {
    const TestRecord& best = *BestOfLatestPhase(run.tests);
    out += fmt::format(
        "<div class=\"card best\"><div class=\"label\">Best design point</div>"
        "<div class=\"value\" id=\"best-design\">{}</div>"
        "<div>goal difference <b>{}</b> &plusmn; {} over {} games (test {}, phase "
        "{})</div></div>\n",
        html::Escape(best.design.ToString()), html::Signed(best.fitness.goal_diff, 5),
        html::Fixed(best.fitness.std_error, 5), html::Grouped(best.fitness.games), best.index,
        best.phase);
  }
  int phase1 = 0, phase2 = 0;
  int64_t games = 0;
  for (const TestRecord& test : run.tests) {
    (test.phase == 2 ? phase2 : phase1) += 1;
    games += test.fitness.games;
  }
  int added = 0;
  for (const InducedConstraint& c : run.constraints) {
    added += c.added ? 1 : 0;
  }
  auto card = [&](const std::string& label, const std::string& value, const std::string& detail) {
    out += "<div class=\"card\"><div class=\"label\">" + label + "</div><div class=\"value\">" +
           value + "</div><div class=\"sub\">" + detail + "</div></div>\n";
  };
  card("Tests", std::to_string(run.tests.size()),
       fmt::format("phase 1: {}, phase 2: {}", phase1, phase2));
  card("Games", html::Grouped(games), "over all tests");
  card("Constraints", std::to_string(added), "in the partial order");
  return out + "</div>\n";
}

RunView LoadRun(const RunStore& store) {
  RunView run;
  run.db = store.path().string();
  run.state = store.State();
  run.config = store.StoredConfig();
  run.progress = store.Info("progress");
  run.broker = store.Info("broker");
  run.tests = store.LoadTests();
  run.constraints = store.LoadConstraints();
  run.weights = store.LoadWeights();
  run.jobs_done = store.CountJobs("done");
  run.jobs_queued = store.CountJobs("queued");
  run.jobs_failed = store.CountJobs("failed");
  const json* opponents = Find(run.config, {"opponents"});
  run.breakdowns = report::BreakdownByOpponent(
      store, run.tests, opponents && opponents->is_array() ? opponents->size() : 0);
  try {
    run.model = ReadRunModel(store);
  } catch (const std::runtime_error& e) {
    run.no_model = e.what();
  }
  return run;
}

}  // namespace

std::string RenderReport(const RunStore& store, const ReportOptions& options) {
  const RunView run = LoadRun(store);
  std::string name = Plain(Find(run.config, {"run", "name"}));
  if (name.empty()) {
    name = store.path().stem().string();
  }
  std::string page =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<meta name=\"generator\" content=\"dca-master report\">\n<title>" +
      html::Escape("dca run " + name) + "</title>\n<style>" + std::string(report::StyleSheet()) +
      "</style>\n</head>\n<body>\n<main>\n";
  page += Header(run, options, name);
  page += Cards(run);
  page += report::ConfigSection(run);
  page += report::PlotSection(run);
  page += report::TestsSection(run);
  page += report::OpponentsSection(run);
  page += report::ModelSection(run);
  page += report::ConstraintsSection(
      run, report::LayOutConstraints(report::ConstraintDot(run), options.dot_program,
                                     options.dot_timeout));
  page += "<footer>Written by <code>dca-master report --db " + html::Escape(run.db) +
          "</code>. The same data as text: <code>dca-master tests</code> and "
          "<code>dca-master constraints</code>.</footer>\n";
  return page + "</main>\n</body>\n</html>\n";
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents) {
  auto fail = [&](const std::string& what, int error) {
    throw std::runtime_error(path.string() + ": " + what + ": " + std::strerror(error));
  };
  // A name of our own next to the target: rename() is atomic only within one file system.
  // O_EXCL makes sure no other writer (or a leftover of a crash) is reused; 0666 lets the
  // umask decide the final permissions, as for any file a command writes.
  std::filesystem::path temp;
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {
    temp = path;
    temp += fmt::format(".tmp.{}.{}", ::getpid(), attempt);
    fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && (errno != EEXIST || attempt >= 100)) {
      fail("cannot create " + temp.string(), errno);
    }
  }
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      ::unlink(temp.c_str());
      fail("cannot write " + temp.string(), error);
    }
    written += static_cast<size_t>(n);
  }
  // Flushed before the rename, so a crash cannot leave the new name pointing at a file
  // whose data never reached the disk.
  const int synced = ::fsync(fd) == 0 ? 0 : errno;
  const int closed = ::close(fd) == 0 ? 0 : errno;
  if (synced != 0 || closed != 0) {
    ::unlink(temp.c_str());
    fail("cannot write " + temp.string(), synced != 0 ? synced : closed);
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int error = errno;
    ::unlink(temp.c_str());
    fail("cannot rename " + temp.string() + " to it", error);
  }
}

}  // namespace dca
