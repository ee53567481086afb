#include "master/serve/api.h"

#include <functional>

#include <nlohmann/json.hpp>

#include "master/query/text.h"

namespace dca::serve {

namespace {

// A label value with backslash, double quote and line feed escaped, as the format asks.
std::string LabelValue(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

// One metric family: its help and type once, then a sample per run that has a value.
class Family {
 public:
  Family(std::string& out, const std::string& name, const std::string& type,
         const std::string& help)
      : out_(out), name_(name) {
    out_ += "# HELP " + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
  }
  // `labels` are pairs of name and value after the run's.
  void Sample(const std::string& run, double value,
              const std::vector<std::pair<std::string, std::string>>& labels = {}) {
    out_ += name_ + "{run=\"" + LabelValue(run) + "\"";
    for (const auto& [label, text] : labels) {
      out_ += "," + label + "=\"" + LabelValue(text) + "\"";
    }
    out_ += "} " + Shortest(value) + "\n";
  }

 private:
  std::string& out_;
  std::string name_;
};

double Counter(const RunStatus& s, const char* key) {
  if (!s.broker || !s.broker->is_object() || !s.broker->contains(key) ||
      !(*s.broker)[key].is_number()) {
    return 0;
  }
  return (*s.broker)[key].get<double>();
}

using Sampler = std::function<void(Family&, const std::string& run, const RunStatus&)>;

}  // namespace

std::string RunsJson(const std::vector<RunLine>& runs) {
  nlohmann::ordered_json array = nlohmann::ordered_json::array();
  for (const RunLine& line : runs) {
    nlohmann::ordered_json o;
    o["name"] = line.run.name;
    o["db"] = line.run.path.filename().string();
    o["status"] = line.status ? StatusToJson(*line.status) : nlohmann::ordered_json(nullptr);
    o["error"] = line.status ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(line.error);
    array.push_back(std::move(o));
  }
  return array.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

std::string MetricsText(const std::vector<RunLine>& runs) {
  std::string out;
  {
    Family up(out, "dca_up", "gauge", "1 if the run's database could be read, else 0.");
    for (const RunLine& line : runs) {
      up.Sample(line.run.name, line.status ? 1 : 0);
    }
  }
  // The families of the runs that could be read, each sampled from the run's status.
  auto family = [&](const std::string& name, const std::string& type, const std::string& help,
                    const Sampler& sample) {
    Family f(out, name, type, help);
    for (const RunLine& line : runs) {
      if (line.status) {
        sample(f, line.run.name, *line.status);
      }
    }
  };
  family("dca_run_info", "gauge", "The run's kind and state (the value is always 1).",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, 1, {{"kind", s.kind}, {"state", s.state}, {"name", s.name}});
         });
  family("dca_games_done_total", "counter", "Games with a stored result.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, static_cast<double>(s.games.done));
         });
  family("dca_games_failed_total", "counter",
         "Games that failed for good (transport.max_attempts failed attempts).",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, static_cast<double>(s.games.failed));
         });
  family("dca_games_queued", "gauge", "Games waiting or being played.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, static_cast<double>(s.games.queued()));
         });
  family("dca_games_asked_total", "counter", "Games the run has asked for so far.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, static_cast<double>(s.games.total));
         });
  family(
      "dca_games_per_second", "gauge",
      "Games finished per second over the window (1m, 5m, 15m) before the scrape.",
      [](Family& f, const std::string& run, const RunStatus& s) {
        for (size_t i = 0; i < kRateWindowsMin.size(); ++i) {
          f.Sample(run, s.games_per_s[i], {{"window", std::to_string(kRateWindowsMin[i]) + "m"}});
        }
      });
  family("dca_workers", "gauge", "Worker connections the master had, as it last wrote them.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, Counter(s, "workers"));
         });
  family("dca_workers_active", "gauge", "Workers that took a game in the last 5 minutes.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, static_cast<double>(s.workers.size()));
         });
  family("dca_workers_quarantined", "gauge", "Workers in quarantine (dca-master release).",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, static_cast<double>(s.quarantined.size()));
         });
  family("dca_slots", "gauge", "Slots (games at once) of the connected workers.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, Counter(s, "slots"));
         });
  family("dca_slots_busy", "gauge", "Slots with a game leased out.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, Counter(s, "busy"));
         });
  family("dca_failed_attempts_total", "counter",
         "Attempts that ended without a result, by kind (lost, abandoned, runner_error, ...; "
         "cancelled speculative games included).",
         [](Family& f, const std::string& run, const RunStatus& s) {
           for (const auto& [kind, count] : s.failures) {
             f.Sample(run, static_cast<double>(count), {{"kind", kind}});
           }
         });
  family("dca_tests", "gauge", "Stored tests, by phase.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           f.Sample(run, s.phase1_tests, {{"phase", "1"}});
           f.Sample(run, s.phase2_tests, {{"phase", "2"}});
         });
  family("dca_phase", "gauge", "The phase of the current or last test (0 before the first).",
         [](Family& f, const std::string& run, const RunStatus& s) { f.Sample(run, s.phase); });
  family("dca_best_goal_diff", "gauge", "Goal difference of the best test so far.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           if (s.best) {
             f.Sample(run, s.best->fitness.goal_diff);
           }
         });
  family("dca_best_std_error", "gauge", "Standard error of the best test's goal difference.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           if (s.best) {
             f.Sample(run, s.best->fitness.std_error);
           }
         });
  family("dca_best_test", "gauge", "The index of the best test so far.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           if (s.best) {
             f.Sample(run, s.best->index);
           }
         });
  family("dca_eta_seconds", "gauge",
         "Seconds until the current phase ends at the 5-minute rate (an upper bound in phase 1).",
         [](Family& f, const std::string& run, const RunStatus& s) {
           if (s.eta && s.eta->seconds) {
             f.Sample(run, *s.eta->seconds);
           }
         });
  family("dca_seconds_since_update", "gauge", "Seconds since the master last wrote the database.",
         [](Family& f, const std::string& run, const RunStatus& s) {
           if (s.seconds_since_update) {
             f.Sample(run, *s.seconds_since_update);
           }
         });
  return out;
}

}  // namespace dca::serve
