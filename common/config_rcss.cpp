// Real games: the rcss section (docs/rcss.md), its effective JSON, and ExpandPlaceholders, which
// fills in its command templates.
#include <algorithm>
#include <initializer_list>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca {

namespace config_parsing {

namespace {

using Placeholders = std::map<std::string, std::string, std::less<>>;

constexpr size_t kMaxTeamNameLength = 15;  // rcssserver's limit

// Every placeholder a template may use, each with a stand-in value for validation.
Placeholders PlaceholderSet(std::initializer_list<std::string_view> names) {
  Placeholders out;
  for (std::string_view name : names) {
    out.emplace(std::string(name), "x");
  }
  return out;
}

// Team names travel to rcssserver in (init NAME ...) and end up in its log file names.
std::string ReadTeamName(const json& value, const std::string& path) {
  const std::string name = ReadString(value, path);
  const bool valid =
      !name.empty() && name.size() <= kMaxTeamNameLength &&
      std::all_of(name.begin(), name.end(), [](char c) { return IsNameCharacter(c, "+-_"); });
  if (!valid) {
    Fail(path, "must be 1.." + std::to_string(kMaxTeamNameLength) +
                   " characters of [A-Za-z0-9+_-] (an rcssserver team name), got \"" + name + "\"");
  }
  return name;
}

void CheckTemplate(const std::string& text, const std::string& path, const Placeholders& allowed) {
  try {
    (void)ExpandPlaceholders(text, allowed);
  } catch (const std::invalid_argument& e) {
    Fail(path, e.what());
  }
}

// An array of arguments, or a string split at whitespace (no quoting: use the array form for
// arguments with spaces). Splitting happens before substitution, so a value never becomes two
// arguments and nothing is ever interpreted by a shell.
std::vector<std::string> ReadArgv(const json& value, const std::string& path,
                                  const Placeholders& allowed) {
  std::vector<std::string> argv;
  if (value.is_string()) {
    std::istringstream words(value.get<std::string>());
    for (std::string word; words >> word;) {
      argv.push_back(word);
    }
    for (const std::string& word : argv) {
      CheckTemplate(word, path, allowed);
    }
  } else if (value.is_array()) {
    for (size_t i = 0; i < value.size(); ++i) {
      argv.push_back(ReadString(value[i], IndexPath(path, i)));
      CheckTemplate(argv.back(), IndexPath(path, i), allowed);
    }
  } else {
    FailType(path, "an array of strings (program and arguments) or a string", value);
  }
  if (argv.empty() || argv[0].empty()) {
    Fail(path, "must name a program");
  }
  return argv;
}

bool IsEnvName(const std::string& name) {
  return !name.empty() && !(name[0] >= '0' && name[0] <= '9') &&
         std::all_of(name.begin(), name.end(), [](char c) { return IsNameCharacter(c, "_"); });
}

std::map<std::string, std::string> ReadEnv(const json& value, const std::string& path,
                                           const Placeholders& allowed) {
  if (!value.is_object()) {
    FailType(path, "an object {\"NAME\": \"value\", ...}", value);
  }
  // The runner sets these itself for every game; a second value would only confuse.
  constexpr std::string_view kReserved[] = {"DCA_DESIGN", "DCA_DESIGN_FILE", "DCA_SEED",
                                            "DCA_SIDE",   "DCA_GAME",        "RCSS_CONF_DIR"};
  std::map<std::string, std::string> env;
  for (const auto& item : value.items()) {
    const std::string item_path = KeyPath(path, item.key());
    if (!IsEnvName(item.key())) {
      Fail(item_path, "not a valid environment variable name (letters, digits, _)");
    }
    if (std::find(std::begin(kReserved), std::end(kReserved), item.key()) != std::end(kReserved)) {
      Fail(item_path, "set by the rcss runner for every game; remove it");
    }
    env[item.key()] = ReadString(item.value(), item_path);
    CheckTemplate(env[item.key()], item_path, allowed);
  }
  return env;
}

RcssCommand ParseCommand(const Section& section, const Placeholders& allowed) {
  RcssCommand out;
  out.argv = ReadArgv(section.Get("command", "an array [program, arguments...]"),
                      section.PathOf("command"), allowed);
  if (const json* env = section.Find("env")) {
    out.env = ReadEnv(*env, section.PathOf("env"), allowed);
  }
  if (const json* cwd = section.Find("cwd")) {
    out.cwd = ReadString(*cwd, section.PathOf("cwd"));
    if (out.cwd.empty()) {
      Fail(section.PathOf("cwd"), "expected a directory, got an empty string");
    }
    CheckTemplate(out.cwd, section.PathOf("cwd"), allowed);
  }
  return out;
}

// The runner sets these for every game (docs/rcss.md); a config value would silently lose.
constexpr std::string_view kForcedParameters[] = {
    "server::port",           "server::coach_port",
    "server::olcoach_port",   "server::synch_mode",
    "server::auto_mode",      "server::game_log_dir",
    "server::text_log_dir",   "server::game_logging",
    "server::game_log_fixed", "server::game_log_compression",
    "player::random_seed"};

bool IsParameterName(const std::string& name) {
  const size_t colons = name.find("::");
  if (colons == std::string::npos || colons == 0 || colons + 2 >= name.size()) {
    return false;
  }
  const std::string module = name.substr(0, colons);
  const std::string key = name.substr(colons + 2);
  auto word = [](const std::string& w) {
    return std::all_of(w.begin(), w.end(), [](char c) { return IsNameCharacter(c, "_"); });
  };
  return word(module) && word(key);
}

std::map<std::string, json> ReadParameters(const json& value, const std::string& path) {
  if (!value.is_object()) {
    FailType(path, "an object {\"server::half_time\": 300, ...}", value);
  }
  std::map<std::string, json> out;
  for (const auto& item : value.items()) {
    const std::string item_path = KeyPath(path, item.key());
    if (!IsParameterName(item.key())) {
      Fail(item_path, "expected a parameter name module::name, e.g. server::half_time");
    }
    if (std::find(std::begin(kForcedParameters), std::end(kForcedParameters), item.key()) !=
        std::end(kForcedParameters)) {
      Fail(item_path,
           "set by the rcss runner for every game (ports, synch and auto mode, logs, "
           "connect_wait from rcss.timeouts, player::random_seed from the game's seed); remove "
           "it");
    }
    const json& v = item.value();
    if (v.is_number()) {
      (void)ReadNumber(v, item_path);
    } else if (v.is_string()) {
      const std::string text = v.get<std::string>();
      if (text.find_first_of("\n\r") != std::string::npos) {
        Fail(item_path, "must be on one line");
      }
    } else if (!v.is_boolean()) {
      FailType(item_path, "a number, a boolean or a string", v);
    }
    out[item.key()] = v;
  }
  return out;
}

const Placeholders& ServerPlaceholders() {
  static const Placeholders kSet =
      PlaceholderSet({"host", "port", "coach_port", "olcoach_port", "seed", "match_dir"});
  return kSet;
}

Placeholders TeamPlaceholders(bool optimised, const std::string& delivery) {
  Placeholders set = PlaceholderSet(
      {"host", "port", "coach_port", "olcoach_port", "team", "seed", "match_dir", "side"});
  if (optimised) {
    set.emplace("design", "x");
    if (delivery != "list") {
      set.emplace("design_file", "x");
    }
  }
  return set;
}

std::map<std::string, RcssTeam> ParseRcssOpponents(const json& value,
                                                   const std::vector<OpponentConfig>& opponents,
                                                   const std::string& team_name) {
  const std::string path = "rcss.opponents";
  if (!value.is_object()) {
    FailType(path, "an object {\"<opponent name>\": {\"command\": [...]}, ...}", value);
  }
  std::map<std::string, RcssTeam> out;
  for (const auto& item : value.items()) {
    const std::string item_path = KeyPath(path, item.key());
    const bool known = std::any_of(opponents.begin(), opponents.end(),
                                   [&](const OpponentConfig& o) { return o.name == item.key(); });
    if (!known) {
      Fail(item_path, "no opponent of that name in opponents");
    }
    const Section entry(item.value(), item_path, {"name", "command", "env", "cwd"});
    RcssTeam team;
    const json* name = entry.Find("name");
    if (name == nullptr) {
      const json written = item.key();
      try {
        team.name = ReadTeamName(written, entry.PathOf("name"));
      } catch (const ConfigError&) {
        Fail(entry.PathOf("name"), "missing; the opponent's name \"" + item.key() +
                                       "\" is no valid rcssserver team name (1.." +
                                       std::to_string(kMaxTeamNameLength) +
                                       " characters of [A-Za-z0-9+_-]), so give one");
      }
    } else {
      team.name = ReadTeamName(*name, entry.PathOf("name"));
    }
    if (team.name == team_name) {
      Fail(entry.PathOf("name"), "team name \"" + team.name +
                                     "\" is also rcss.team.name; the two teams of a game need "
                                     "different names");
    }
    team.command = ParseCommand(entry, TeamPlaceholders(false, ""));
    out[item.key()] = std::move(team);
  }
  for (const OpponentConfig& o : opponents) {
    if (!out.contains(o.name)) {
      Fail(KeyPath(path, o.name), "missing; every opponent needs its team's command");
    }
  }
  return out;
}

double SecondsOr(const Section& section, std::string_view key, double fallback) {
  return section.NumberOr(key, fallback, Sign::kPositive);
}

std::string NonEmptyStringOr(const Section& section, std::string_view key,
                             const std::string& fallback) {
  const json* value = section.Find(key);
  if (value == nullptr) {
    return fallback;
  }
  const std::string text = ReadString(*value, section.PathOf(key));
  if (text.empty()) {
    Fail(section.PathOf(key), "expected a non-empty string");
  }
  return text;
}

}  // namespace

RcssTeam ParseOptimisedTeam(const json& value, RcssConfig* rcss, const std::string& team_path) {
  const Section team(value, team_path, {"name", "command", "env", "cwd", "design"});
  if (const json* design = team.Find("design")) {
    const std::string path = team.PathOf("design");
    rcss->design_delivery = ReadString(*design, path);
    if (rcss->design_delivery != "list" && rcss->design_delivery != "file" &&
        rcss->design_delivery != "both") {
      Fail(path, "expected \"list\", \"file\" or \"both\", got \"" + rcss->design_delivery + "\"");
    }
  }
  RcssTeam out;
  out.name = ReadTeamName(team.Get("name", "the team name its players send"), team.PathOf("name"));
  out.command = ParseCommand(team, TeamPlaceholders(true, rcss->design_delivery));
  return out;
}

RcssConfig ParseRcss(const json& value, const Config& config) {
  const Section rcss(value, "rcss",
                     {"server", "team", "opponents", "side", "cores_per_game", "host", "ports",
                      "lock_dir", "work_dir", "isolation", "timeouts", "logs"});
  RcssConfig out;
  {
    const Section server(rcss.Get("server", "an object {\"command\": [\"rcssserver\"], ...}"),
                         rcss.PathOf("server"), {"command", "parameters", "env", "cwd"});
    out.server = ParseCommand(server, ServerPlaceholders());
    if (const json* parameters = server.Find("parameters")) {
      out.parameters = ReadParameters(*parameters, server.PathOf("parameters"));
    }
  }
  out.team = ParseOptimisedTeam(rcss.Get("team", "an object {\"name\", \"command\"}"), &out);
  out.opponents =
      ParseRcssOpponents(rcss.Get("opponents", "an object with each opponent's command"),
                         config.opponents, out.team.name);

  out.side = OneOf(rcss, "side", "alternate", {"alternate", "left", "right"});
  if (out.side != "alternate" && config.alternate_sides) {
    Fail(rcss.PathOf("side"), "\"" + out.side +
                                  "\" needs evaluation.alternate_sides false (it is true, the "
                                  "default, which alternates sides by game)");
  }
  out.cores_per_game = rcss.NumberOr("cores_per_game", 1.5, Sign::kPositive);
  out.host = NonEmptyStringOr(rcss, "host", out.host);
  if (const json* ports = rcss.Find("ports")) {
    const Section range(*ports, rcss.PathOf("ports"), {"first", "last"});
    out.first_port = range.IntOr("first", out.first_port, 1024, 65535);
    out.last_port = range.IntOr("last", out.last_port, 1024, 65535);
    if (out.last_port - out.first_port + 1 < 3) {
      Fail(range.PathOf("last"), "the range " + std::to_string(out.first_port) + ".." +
                                     std::to_string(out.last_port) +
                                     " must hold at least 3 ports (one game's block)");
    }
  }
  out.lock_dir = NonEmptyStringOr(rcss, "lock_dir", out.lock_dir);
  if (const json* work_dir = rcss.Find("work_dir")) {
    out.work_dir = ReadString(*work_dir, rcss.PathOf("work_dir"));
  }
  out.isolation = OneOf(rcss, "isolation", "none", {"none", "namespaces", "auto"});
  if (const json* timeouts = rcss.Find("timeouts")) {
    const Section t(*timeouts, rcss.PathOf("timeouts"),
                    {"start_s", "connect_s", "game_s", "kill_grace_s"});
    out.start_timeout_s = SecondsOr(t, "start_s", out.start_timeout_s);
    out.connect_timeout_s = SecondsOr(t, "connect_s", out.connect_timeout_s);
    out.game_timeout_s = SecondsOr(t, "game_s", out.game_timeout_s);
    out.kill_grace_s = SecondsOr(t, "kill_grace_s", out.kill_grace_s);
  }
  if (const json* logs = rcss.Find("logs")) {
    const Section l(*logs, rcss.PathOf("logs"), {"keep", "dir", "compress"});
    out.keep_logs = OneOf(l, "keep", out.keep_logs, {"none", "failed", "all"});
    out.log_dir = NonEmptyStringOr(l, "dir", out.log_dir);
    out.compress_logs = l.BoolOr("compress", out.compress_logs);
  }
  return out;
}

json CommandJson(const RcssCommand& command) {
  return {{"command", command.argv}, {"env", command.env}, {"cwd", command.cwd}};
}

json RcssJson(const RcssConfig& rcss) {
  json server = CommandJson(rcss.server);
  server["parameters"] = rcss.parameters;
  json team = CommandJson(rcss.team.command);
  team["name"] = rcss.team.name;
  team["design"] = rcss.design_delivery;
  json opponents = json::object();
  for (const auto& [name, opponent] : rcss.opponents) {
    json entry = CommandJson(opponent.command);
    entry["name"] = opponent.name;
    opponents[name] = entry;
  }
  return {{"server", server},
          {"team", team},
          {"opponents", opponents},
          {"side", rcss.side},
          {"cores_per_game", rcss.cores_per_game},
          {"host", rcss.host},
          {"ports", {{"first", rcss.first_port}, {"last", rcss.last_port}}},
          {"lock_dir", rcss.lock_dir},
          {"work_dir", rcss.work_dir},
          {"isolation", rcss.isolation},
          {"timeouts",
           {{"start_s", rcss.start_timeout_s},
            {"connect_s", rcss.connect_timeout_s},
            {"game_s", rcss.game_timeout_s},
            {"kill_grace_s", rcss.kill_grace_s}}},
          {"logs",
           {{"keep", rcss.keep_logs}, {"dir", rcss.log_dir}, {"compress", rcss.compress_logs}}}};
}

}  // namespace config_parsing

using config_parsing::Join;

std::string ExpandPlaceholders(std::string_view text,
                               const std::map<std::string, std::string, std::less<>>& values) {
  auto known = [&values] {
    std::vector<std::string> names;
    for (const auto& [name, value] : values) {
      names.push_back("{" + name + "}");
    }
    return Join(names);
  };
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    const bool doubled = i + 1 < text.size() && text[i + 1] == c;
    if ((c == '{' || c == '}') && doubled) {
      out += c;
      ++i;
    } else if (c == '}') {
      throw std::invalid_argument("stray '}' in \"" + std::string(text) +
                                  "\" (write }} for a literal brace)");
    } else if (c == '{') {
      const size_t close = text.find('}', i);
      if (close == std::string_view::npos) {
        throw std::invalid_argument("unclosed '{' in \"" + std::string(text) +
                                    "\" (write {{ for a literal brace)");
      }
      const std::string_view name = text.substr(i + 1, close - i - 1);
      const auto it = values.find(name);
      if (it == values.end()) {
        throw std::invalid_argument("unknown placeholder {" + std::string(name) +
                                    "} (expected one of: " + known() + ")");
      }
      out += it->second;
      i = close;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace dca
