#include "common/config.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "common/surrogate.h"

namespace dca {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<Element> kPaperElements = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11};

// The smallest valid config: everything else takes its default.
json Minimal() {
  return json::parse(R"({
    "run": {"name": "demo"},
    "design": {"initial": [11, 2, 3, 10, 9, 6, 4, 5, 7, 8]},
    "opponents": [
      {"name": "helios", "surrogate": {"goals_for": [0.5, 2.0], "goals_against": [4.0, 1.0]}}
    ],
    "evaluation": {"kind": "surrogate"}
  })");
}

// `document` with the value at `pointer` (e.g. "/search/phase2/t_step") set, creating parents.
json With(json document, const std::string& pointer, json value) {
  document[json::json_pointer(pointer)] = std::move(value);
  return document;
}

json Without(json document, const std::string& pointer) {
  const json::json_pointer p(pointer);
  document[p.parent_pointer()].erase(p.back());
  return document;
}

json TableConfig() {
  json document = Minimal();
  document["evaluation"] = {{"kind", "table"}, {"table", "results.csv"}};
  document["opponents"] = json::array({{{"name", "helios"}}});
  return document;
}

// Parses `document` and returns the error it must raise; a success is a test failure.
ConfigError ErrorOf(const json& document, const fs::path& base_dir = {}) {
  try {
    ParseConfig(document, base_dir);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError for " << document.dump();
  return ConfigError("(none)", "(none)");
}

bool Mentions(const ConfigError& error, const std::string& fragment) {
  return std::string(error.what()).find(fragment) != std::string::npos;
}

void ExpectError(const json& document, const std::string& path, const std::string& fragment) {
  const ConfigError error = ErrorOf(document);
  EXPECT_EQ(error.path(), path) << error.what();
  EXPECT_TRUE(Mentions(error, fragment)) << "'" << error.what() << "' lacks '" << fragment << "'";
}

// A fresh directory per test for config and table files.
class ConfigFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("dca_config_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path file = dir_ / name;
    fs::create_directories(file.parent_path());
    std::ofstream(file) << text;
    return file;
  }

  ConfigError LoadError(const fs::path& file) {
    try {
      LoadConfig(file);
    } catch (const ConfigError& e) {
      return e;
    }
    ADD_FAILURE() << "no ConfigError for " << file;
    return ConfigError("(none)", "(none)");
  }

  fs::path dir_;
};

// ---------------------------------------------------------------------------------------------
// Defaults and the effective config

TEST(ConfigTest, MinimalConfigGetsEveryDefault) {
  const Config config = ParseConfig(Minimal(), {});
  EXPECT_EQ(config.name, "demo");
  EXPECT_EQ(config.seed, 1u);
  EXPECT_EQ(config.elements, kPaperElements);
  EXPECT_EQ(config.initial.ToString(), "11 2 3 10 9 6 4 5 7 8");
  ASSERT_EQ(config.opponents.size(), 1u);
  EXPECT_EQ(config.opponents[0].name, "helios");
  EXPECT_EQ(config.opponents[0].weight, 1.0);
  EXPECT_EQ(config.opponents[0].surrogate.goals_for.at_weakest, 0.5);
  EXPECT_EQ(config.opponents[0].surrogate.goals_against.at_strongest, 1.0);
  EXPECT_EQ(config.evaluation_kind, "surrogate");
  EXPECT_TRUE(config.table_file.empty());
  EXPECT_TRUE(config.alternate_sides);

  EXPECT_EQ(config.surrogate.player_types, 18);
  EXPECT_EQ(config.surrogate.chances, 16);
  EXPECT_EQ(config.surrogate.role_weights, DefaultRoleWeights());
  EXPECT_TRUE(config.surrogate.interactions.empty());
  EXPECT_EQ(config.surrogate.game_seconds, 0.0);

  EXPECT_EQ(config.phase1.initial_games, 2000);
  EXPECT_EQ(config.phase1.games, 1000);
  EXPECT_EQ(config.phase1.threshold_se, 1.0);
  EXPECT_TRUE(config.phase2.enabled);
  EXPECT_EQ(config.phase2.reevaluate_games, 16000);
  EXPECT_EQ(config.phase2.games, 16000);
  EXPECT_EQ(config.phase2.tests, 10);
  EXPECT_DOUBLE_EQ(config.phase2.t_start, 0.1);
  EXPECT_DOUBLE_EQ(config.phase2.t_step, 0.01);
  EXPECT_EQ(config.phase2.max_shift_at_start, 9);  // 0 means n - 1
  EXPECT_EQ(config.log_level, "info");
}

TEST(ConfigTest, EffectiveOfMinimalEqualsFullySpelledOut) {
  json weights = json::object();
  for (const auto& [element, weight] : DefaultRoleWeights()) {
    weights[std::to_string(element)] = weight;
  }
  // Integers where the defaults are reals (1 for 1.0) and the resolved max shift: the same
  // meaning, hence the same effective config.
  const json full = {
      {"run", {{"name", "demo"}, {"seed", 1}}},
      {"design", {{"elements", kPaperElements}, {"initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 8}}}},
      {"opponents",
       {{{"name", "helios"},
         {"weight", 1},
         {"surrogate", {{"goals_for", {0.5, 2}}, {"goals_against", {4, 1}}}}}}},
      {"evaluation", {{"kind", "surrogate"}, {"alternate_sides", true}}},
      {"surrogate",
       {{"player_types", 18},
        {"chances", 16},
        {"role_weights", weights},
        {"interactions", json::array()},
        {"game_seconds", 0}}},
      {"search",
       {{"phase1", {{"initial_games", 2000}, {"games", 1000}, {"threshold_se", 1}}},
        {"phase2",
         {{"enabled", true},
          {"reevaluate_games", 16000},
          {"games", 16000},
          {"tests", 10},
          {"t_start", 0.1},
          {"t_step", 0.01},
          {"max_shift_at_start", 9}}}}},
      {"logging", {{"level", "info"}}}};

  const json minimal = ParseConfig(Minimal(), {}).effective;
  EXPECT_EQ(ParseConfig(full, {}).effective.dump(), minimal.dump());
  EXPECT_EQ(ParseConfig(With(Minimal(), "/search/phase2/max_shift_at_start", 0), {}).effective,
            minimal);
}

TEST(ConfigTest, EffectiveHasEveryKeyAndParsesToItself) {
  const json effective = ParseConfig(Minimal(), {}).effective;
  for (const char* key :
       {"run", "design", "opponents", "evaluation", "surrogate", "search", "logging"}) {
    EXPECT_TRUE(effective.contains(key)) << key;
  }
  EXPECT_EQ(effective["run"]["seed"], 1);
  EXPECT_EQ(effective["search"]["phase2"]["max_shift_at_start"], 9);
  EXPECT_EQ(effective["surrogate"]["role_weights"].size(), 10u);
  EXPECT_EQ(ParseConfig(effective, {}).effective, effective);
}

TEST(ConfigTest, DifferentMeaningGivesDifferentEffective) {
  EXPECT_NE(ParseConfig(With(Minimal(), "/run/seed", 2), {}).effective,
            ParseConfig(Minimal(), {}).effective);
}

TEST(ConfigTest, OpponentWeightsKeepOrder) {
  json document = Minimal();
  const json lines = document["opponents"][0]["surrogate"];
  document["opponents"] = {{{"name", "a"}, {"weight", 2}, {"surrogate", lines}},
                           {{"name", "b"}, {"weight", 0}, {"surrogate", lines}},
                           {{"name", "c"}, {"surrogate", lines}}};
  EXPECT_EQ(ParseConfig(document, {}).OpponentWeights(), (std::vector<double>{2.0, 0.0, 1.0}));
}

TEST(ConfigTest, LargeSeedIsKept) {
  const uint64_t seed = 18446744073709551615u;
  EXPECT_EQ(ParseConfig(With(Minimal(), "/run/seed", seed), {}).seed, seed);
}

// ---------------------------------------------------------------------------------------------
// Unknown keys, types, ranges, missing keys

TEST(ConfigTest, RootMustBeAnObject) {
  ExpectError(json::array(), "(root)", "expected an object, got array");
}

TEST(ConfigTest, UnknownTopLevelKey) {
  ExpectError(With(Minimal(), "/foo", 1), "foo",
              "unknown key (expected one of: run, design, opponents, evaluation, surrogate, "
              "rcss, process, fitness, search, transport, store, logging, evaluate, tournament)");
}

TEST(ConfigTest, UnknownNestedKey) {
  ExpectError(With(Minimal(), "/search/phase2/t_stpe", 0.01), "search.phase2.t_stpe",
              "unknown key (expected one of: enabled, reevaluate_games, games, tests, t_start, "
              "t_step, max_shift_at_start)");
  ExpectError(With(Minimal(), "/opponents/0/wieght", 1), "opponents[0].wieght", "weight");
  ExpectError(With(Minimal(), "/opponents/0/surrogate/goals", 1), "opponents[0].surrogate.goals",
              "goals_for, goals_against");
}

TEST(ConfigTest, WrongType) {
  ExpectError(With(Minimal(), "/opponents/0/name", 5), "opponents[0].name",
              "expected a string, got number");
  ExpectError(With(Minimal(), "/evaluation/alternate_sides", "yes"), "evaluation.alternate_sides",
              "expected a boolean (true or false), got string");
  ExpectError(With(Minimal(), "/search", json::array()), "search", "expected an object, got array");
  ExpectError(With(Minimal(), "/opponents", json::object()), "opponents",
              "expected an array, got object");
  ExpectError(With(Minimal(), "/search/phase1/threshold_se", "1"), "search.phase1.threshold_se",
              "expected a number, got string");
}

TEST(ConfigTest, IntegerFieldsRejectReals) {
  ExpectError(With(Minimal(), "/search/phase1/games", 2.5), "search.phase1.games",
              "expected an integer, got 2.5");
  ExpectError(With(Minimal(), "/search/phase1/games", 2.0), "search.phase1.games",
              "expected an integer, got 2.0");
  ExpectError(With(Minimal(), "/run/seed", 1.5), "run.seed", "expected an unsigned integer");
}

TEST(ConfigTest, IntegerOverflowIsAnError) {
  ExpectError(With(Minimal(), "/search/phase2/games", 3000000000u), "search.phase2.games",
              "must be <= 2147483647, got 3000000000");
  ExpectError(With(Minimal(), "/search/phase2/games", 18446744073709551615u), "search.phase2.games",
              "must be <= 2147483647");
  ExpectError(With(Minimal(), "/design/initial/0", 4294967307u), "design.initial[0]",
              "must be between -2147483648 and 2147483647");
}

TEST(ConfigTest, OutOfRange) {
  ExpectError(With(Minimal(), "/search/phase2/t_step", 0), "search.phase2.t_step", "must be > 0");
  ExpectError(With(Minimal(), "/search/phase2/t_start", -0.1), "search.phase2.t_start",
              "must be > 0, got -0.1");
  ExpectError(With(Minimal(), "/opponents/0/weight", -1), "opponents[0].weight", "must be >= 0");
  ExpectError(With(Minimal(), "/search/phase1/initial_games", 1), "search.phase1.initial_games",
              "must be >= 2, got 1");
  ExpectError(With(Minimal(), "/search/phase2/tests", -1), "search.phase2.tests", "must be >= 0");
  ExpectError(With(Minimal(), "/run/seed", -3), "run.seed", "must be >= 0, got -3");
  ExpectError(With(Minimal(), "/surrogate/chances", 0), "surrogate.chances", "must be >= 1");
  ExpectError(With(Minimal(), "/surrogate/player_types", 9), "surrogate.player_types",
              "must be >= 10, got 9");
  ExpectError(With(Minimal(), "/surrogate/game_seconds", -1), "surrogate.game_seconds",
              "must be >= 0");
}

TEST(ConfigTest, MaxShiftAtStart) {
  EXPECT_EQ(ParseConfig(With(Minimal(), "/search/phase2/max_shift_at_start", 3), {})
                .phase2.max_shift_at_start,
            3);
  ExpectError(With(Minimal(), "/search/phase2/max_shift_at_start", 10),
              "search.phase2.max_shift_at_start",
              "must be 0 (meaning n - 1 = 9) or between 1 and 9, got 10");
  ExpectError(With(Minimal(), "/search/phase2/max_shift_at_start", -1),
              "search.phase2.max_shift_at_start", "between 1 and 9");
}

TEST(ConfigTest, MissingRequired) {
  ExpectError(Without(Minimal(), "/run/name"), "run.name", "missing; expected a string");
  ExpectError(Without(Minimal(), "/design"), "design", "missing; expected an object");
  ExpectError(Without(Minimal(), "/design/initial"), "design.initial",
              "missing; expected an array of integers");
  ExpectError(Without(Minimal(), "/evaluation/kind"), "evaluation.kind",
              "missing; expected \"surrogate\", \"table\", \"rcss\" or \"process\"");
  ExpectError(Without(Minimal(), "/opponents/0/surrogate/goals_against"),
              "opponents[0].surrogate.goals_against", "missing; expected two numbers");
}

TEST(ConfigTest, NamesUseASmallAlphabet) {
  ExpectError(With(Minimal(), "/run/name", "my run"), "run.name",
              "must be 1..64 characters of [A-Za-z0-9_.-], got \"my run\"");
  ExpectError(With(Minimal(), "/run/name", ""), "run.name", "must be 1..64 characters");
  ExpectError(With(Minimal(), "/run/name", std::string(65, 'a')), "run.name",
              "must be 1..64 characters");
  ExpectError(With(Minimal(), "/opponents/0/name", "a/b"), "opponents[0].name", "[A-Za-z0-9_.+-]");
  EXPECT_EQ(
      ParseConfig(With(Minimal(), "/opponents/0/name", "Cyrus2D+v1.0_x-y"), {}).opponents[0].name,
      "Cyrus2D+v1.0_x-y");
}

TEST(ConfigTest, EvaluationKindMustBeKnown) {
  ExpectError(With(Minimal(), "/evaluation/kind", "rcssserver"), "evaluation.kind",
              "expected \"surrogate\", \"table\", \"rcss\" or \"process\", got \"rcssserver\"");
}

// ---------------------------------------------------------------------------------------------
// Games from a program: the process section

json ProcessKindConfig() {
  json document = Minimal();
  document["evaluation"] = {{"kind", "process"}};
  document["opponents"] = json::array({{{"name", "helios"}}});  // no goal lines needed
  document["process"] = {{"command", {"python3", "game.py", "--slot", "{slot}", "{run}.log"}}};
  return document;
}

TEST(ConfigTest, ProcessSectionGetsItsDefaultsAndParsesToItself) {
  const Config config = ParseConfig(ProcessKindConfig(), {});
  EXPECT_EQ(config.evaluation_kind, "process");
  EXPECT_EQ(config.process.command,
            (std::vector<std::string>{"python3", "game.py", "--slot", "{slot}", "{run}.log"}));
  EXPECT_EQ(config.process.timeout_s, 10.0);
  EXPECT_EQ(config.process.cores_per_game, 1.0);
  EXPECT_EQ(config.effective["process"]["timeout_s"], 10.0);
  EXPECT_EQ(ParseConfig(config.effective, {}).effective, config.effective);
  EXPECT_FALSE(ParseConfig(Minimal(), {}).effective.contains("process"))
      << "other kinds keep the effective config (and its hash) they had";
  EXPECT_NE(ParseConfig(With(ProcessKindConfig(), "/process/command/1", "other.py"), {}).effective,
            config.effective);
}

TEST(ConfigTest, ProcessSectionErrorsNameTheirPath) {
  ExpectError(Without(ProcessKindConfig(), "/process"), "process", "missing; expected an object");
  ExpectError(With(Minimal(), "/process", ProcessKindConfig()["process"]), "process",
              "only allowed when evaluation.kind is \"process\"");
  ExpectError(Without(ProcessKindConfig(), "/process/command"), "process.command", "missing");
  ExpectError(With(ProcessKindConfig(), "/process/command", json::array()), "process.command",
              "must name a program");
  ExpectError(With(ProcessKindConfig(), "/process/command", "python3 game.py"), "process.command",
              "expected a non-empty array of strings");
  ExpectError(With(ProcessKindConfig(), "/process/command/2", 3), "process.command[2]",
              "expected a string, got number");
  ExpectError(With(ProcessKindConfig(), "/process/command/3", "{seed}"), "process.command[3]",
              "unknown placeholder {seed}");
  ExpectError(With(ProcessKindConfig(), "/process/timeout_s", 0), "process.timeout_s",
              "must be > 0");
  ExpectError(With(ProcessKindConfig(), "/process/timeout_s", 1e9), "process.timeout_s",
              "must be at most 86400");
  ExpectError(With(ProcessKindConfig(), "/process/cores_per_game", -1), "process.cores_per_game",
              "must be > 0");
}

// ---------------------------------------------------------------------------------------------
// Real games: the rcss section

json RcssConfig() {
  return json::parse(R"({
    "run": {"name": "real"},
    "design": {"initial": [11, 2, 3, 10, 9, 6, 4, 5, 7, 8]},
    "opponents": [{"name": "HELIOS2018"}, {"name": "Cyrus.2021", "weight": 2}],
    "evaluation": {"kind": "rcss"},
    "rcss": {
      "server": {"command": ["rcssserver"],
                 "parameters": {"server::half_time": 300, "server::nr_extra_halfs": 0,
                                "server::penalty_shoot_outs": false,
                                "server::log_date_format": "%Y%m%d%H%M%S-"}},
      "team": {"name": "dca_team",
               "command": "/teams/dca/start.sh -h {host} -p {port} -t {team}",
               "env": {"TEAM_DESIGN": "{design}"}},
      "opponents": {
        "HELIOS2018": {"command": ["/teams/helios/start.sh", "-h", "{host}", "-p", "{port}"]},
        "Cyrus.2021": {"name": "CYRUS", "command": ["/teams/cyrus/start.sh", "{port}"],
                       "cwd": "/teams/cyrus"}
      }
    }
  })");
}

TEST(ConfigRcssTest, DefaultsAndTemplatesAsWritten) {
  const Config config = ParseConfig(RcssConfig(), {});
  const dca::RcssConfig& rcss = config.rcss;
  EXPECT_EQ(rcss.server.argv, std::vector<std::string>{"rcssserver"});
  EXPECT_EQ(rcss.parameters.at("server::half_time"), 300);
  EXPECT_EQ(rcss.parameters.at("server::penalty_shoot_outs"), false);
  EXPECT_EQ(rcss.team.name, "dca_team");
  // A string command is split at whitespace before anything is substituted.
  EXPECT_EQ(rcss.team.command.argv, (std::vector<std::string>{"/teams/dca/start.sh", "-h", "{host}",
                                                              "-p", "{port}", "-t", "{team}"}));
  EXPECT_EQ(rcss.team.command.cwd, "{match_dir}");
  EXPECT_EQ(rcss.design_delivery, "both");
  EXPECT_EQ(rcss.opponents.at("HELIOS2018").name, "HELIOS2018");  // the opponent's own name
  EXPECT_EQ(rcss.opponents.at("Cyrus.2021").name, "CYRUS");
  EXPECT_EQ(rcss.opponents.at("Cyrus.2021").command.cwd, "/teams/cyrus");
  EXPECT_EQ(rcss.side, "alternate");
  EXPECT_EQ(rcss.cores_per_game, 1.5);
  EXPECT_EQ(rcss.first_port, 20000);
  EXPECT_EQ(rcss.last_port, 32767);
  EXPECT_EQ(rcss.isolation, "none");
  EXPECT_EQ(rcss.game_timeout_s, 600.0);
  EXPECT_EQ(rcss.keep_logs, "failed");
  EXPECT_TRUE(rcss.compress_logs);

  // The effective config holds the section in full and parses to itself.
  const json& effective = config.effective;
  EXPECT_EQ(effective["rcss"]["team"]["command"][0], "/teams/dca/start.sh");
  EXPECT_EQ(effective["rcss"]["timeouts"]["connect_s"], 30.0);
  EXPECT_EQ(ParseConfig(effective, {}).effective, effective);
}

TEST(ConfigRcssTest, OtherKindsHaveNoRcssSection) {
  EXPECT_FALSE(ParseConfig(Minimal(), {}).effective.contains("rcss"));
  ExpectError(With(Minimal(), "/rcss", RcssConfig()["rcss"]), "rcss",
              "only allowed when evaluation.kind is \"rcss\"");
  ExpectError(Without(RcssConfig(), "/rcss"), "rcss", "missing; expected an object");
}

TEST(ConfigRcssTest, PlaceholdersAreCheckedWithTheirPath) {
  ExpectError(With(RcssConfig(), "/rcss/team/command", json::array({"start.sh", "{prot}"})),
              "rcss.team.command[1]", "unknown placeholder {prot} (expected one of:");
  ExpectError(With(RcssConfig(), "/rcss/team/command", "start.sh {port"), "rcss.team.command",
              "unclosed '{'");
  ExpectError(With(RcssConfig(), "/rcss/team/command", json::array({"a}"})), "rcss.team.command[0]",
              "stray '}'");
  // Only the optimised team gets the design; {design_file} only when a file is written.
  ExpectError(
      With(RcssConfig(), "/rcss/opponents/HELIOS2018/command", json::array({"x", "{design}"})),
      "rcss.opponents.HELIOS2018.command[1]", "unknown placeholder {design}");
  ExpectError(
      With(With(RcssConfig(), "/rcss/team/design", "list"), "/rcss/team/env/F", "{design_file}"),
      "rcss.team.env.F", "unknown placeholder {design_file}");
  ExpectError(With(RcssConfig(), "/rcss/server/command", json::array({"rcssserver", "{team}"})),
              "rcss.server.command[1]", "unknown placeholder {team}");
  ExpectError(With(RcssConfig(), "/rcss/team/cwd", "{nope}"), "rcss.team.cwd",
              "unknown placeholder {nope}");
  // Literal braces are written twice.
  EXPECT_EQ(ParseConfig(With(RcssConfig(), "/rcss/team/env/J", "{{\"a\": {seed}}}"), {})
                .rcss.team.command.env.at("J"),
            "{{\"a\": {seed}}}");
}

TEST(ConfigRcssTest, ExpandPlaceholdersSubstitutesInsideOneArgument) {
  const std::map<std::string, std::string, std::less<>> values = {{"port", "20003"},
                                                                  {"design", "11 2 3"}};
  EXPECT_EQ(ExpandPlaceholders("--port={port}", values), "--port=20003");
  EXPECT_EQ(ExpandPlaceholders("{design}", values), "11 2 3");
  EXPECT_EQ(ExpandPlaceholders("{{port}}", values), "{port}");
  EXPECT_THROW(ExpandPlaceholders("{seed}", values), std::invalid_argument);
}

TEST(ConfigRcssTest, TeamsAndOpponentsMustMatch) {
  ExpectError(Without(RcssConfig(), "/rcss/opponents/HELIOS2018"), "rcss.opponents.HELIOS2018",
              "missing; every opponent needs its team's command");
  ExpectError(With(RcssConfig(), "/rcss/opponents/Nobody", {{"command", "x"}}),
              "rcss.opponents.Nobody", "no opponent of that name in opponents");
  // "Cyrus.2021" holds a '.', which no rcssserver team name may.
  ExpectError(Without(RcssConfig(), "/rcss/opponents/Cyrus.2021/name"),
              "rcss.opponents.Cyrus.2021.name", "is no valid rcssserver team name");
  ExpectError(With(RcssConfig(), "/rcss/team/name", "a_much_too_long_name"), "rcss.team.name",
              "must be 1..15 characters of [A-Za-z0-9+_-]");
  ExpectError(With(RcssConfig(), "/rcss/opponents/Cyrus.2021/name", "dca_team"),
              "rcss.opponents.Cyrus.2021.name", "also rcss.team.name");
  ExpectError(With(RcssConfig(), "/rcss/team/command", json::array()), "rcss.team.command",
              "must name a program");
}

TEST(ConfigRcssTest, TheRunnersParametersAreNotTheConfigs) {
  ExpectError(With(RcssConfig(), "/rcss/server/parameters/server::port", 6000),
              "rcss.server.parameters.server::port", "set by the rcss runner for every game");
  ExpectError(With(RcssConfig(), "/rcss/server/parameters/player::random_seed", 5),
              "rcss.server.parameters.player::random_seed", "set by the rcss runner");
  ExpectError(With(RcssConfig(), "/rcss/server/parameters/half_time", 5),
              "rcss.server.parameters.half_time", "expected a parameter name module::name");
  ExpectError(With(RcssConfig(), "/rcss/server/parameters/server::half_time", json::array()),
              "rcss.server.parameters.server::half_time", "a number, a boolean or a string");
  ExpectError(With(RcssConfig(), "/rcss/team/env/DCA_DESIGN", "x"), "rcss.team.env.DCA_DESIGN",
              "set by the rcss runner");
}

TEST(ConfigRcssTest, SidesPortsAndPolicies) {
  ExpectError(With(RcssConfig(), "/rcss/side", "left"), "rcss.side",
              "needs evaluation.alternate_sides false");
  const Config right = ParseConfig(
      With(With(RcssConfig(), "/rcss/side", "right"), "/evaluation/alternate_sides", false), {});
  EXPECT_EQ(right.rcss.side, "right");
  ExpectError(With(RcssConfig(), "/rcss/side", "middle"), "rcss.side", "expected one of");
  ExpectError(With(RcssConfig(), "/rcss/ports", {{"first", 20000}, {"last", 20001}}),
              "rcss.ports.last", "must hold at least 3 ports");
  ExpectError(With(RcssConfig(), "/rcss/ports", {{"first", 80}}), "rcss.ports.first",
              "must be between 1024 and 65535");
  ExpectError(With(RcssConfig(), "/rcss/logs", {{"keep", "some"}}), "rcss.logs.keep",
              "expected one of \"none\", \"failed\", \"all\"");
  ExpectError(With(RcssConfig(), "/rcss/isolation", "docker"), "rcss.isolation", "expected one of");
  ExpectError(With(RcssConfig(), "/rcss/timeouts/game_s", 0), "rcss.timeouts.game_s",
              "must be > 0");
  ExpectError(With(RcssConfig(), "/rcss/cores", 2), "rcss.cores", "unknown key");
}

TEST(ConfigRcssTest, ExampleConfigsParse) {
  for (const char* name : {"rcss-helios.json", "rcss-short.json"}) {
    const fs::path file = fs::path(DCA_SOURCE_DIR) / "configs" / name;
    const Config config = LoadConfig(file);
    EXPECT_EQ(config.evaluation_kind, "rcss") << name;
  }
}

TEST(ConfigTest, BadLogLevel) {
  ExpectError(
      With(Minimal(), "/logging/level", "verbose"), "logging.level",
      "expected one of \"trace\", \"debug\", \"info\", \"warn\", \"error\", got \"verbose\"");
  EXPECT_EQ(ParseConfig(With(Minimal(), "/logging/level", "debug"), {}).log_level, "debug");
}

// ---------------------------------------------------------------------------------------------
// Design points

TEST(ConfigTest, InitialMustBeAPermutationOfElements) {
  ExpectError(With(Minimal(), "/design/initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 7}),
              "design.initial", "must be a permutation of design.elements");
  ExpectError(With(Minimal(), "/design/initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 7}),
              "design.initial", "appears twice");
  ExpectError(With(Minimal(), "/design/initial", {2, 3}), "design.initial",
              "has 2 elements, expected 10");
  ExpectError(With(Minimal(), "/design/initial", {11, 2, 3, 10, 9, 6, 4, 5, 7, 1}),
              "design.initial", "unknown element 1");
}

TEST(ConfigTest, ElementsMustBeDistinctAndAtLeastTwo) {
  json document = With(Minimal(), "/design/elements", {1, 2, 1});
  ExpectError(document, "design.elements[2]", "element 1 appears twice; must be distinct");
  document = With(With(Minimal(), "/design/elements", {1}), "/design/initial", {1});
  ExpectError(document, "design.elements", "must hold at least 2 elements, got 1");
}

// ---------------------------------------------------------------------------------------------
// Opponents

TEST(ConfigTest, DuplicateOpponentName) {
  json document = Minimal();
  document["opponents"].push_back(document["opponents"][0]);
  ExpectError(document, "opponents[1].name", "\"helios\" appears twice; names must be unique");
}

TEST(ConfigTest, OpponentsMustNotBeEmpty) {
  ExpectError(With(Minimal(), "/opponents", json::array()), "opponents",
              "must hold at least one opponent");
}

TEST(ConfigTest, AllWeightsZero) {
  json document = Minimal();
  document["opponents"].push_back(document["opponents"][0]);
  document["opponents"][1]["name"] = "cyrus";
  document["opponents"][0]["weight"] = 0;
  document["opponents"][1]["weight"] = 0.0;
  ExpectError(document, "opponents", "at least one opponent needs a weight > 0");
}

TEST(ConfigTest, SurrogateLinesRequiredOnlyForSurrogateKind) {
  ExpectError(Without(Minimal(), "/opponents/0/surrogate"), "opponents[0].surrogate",
              "required when evaluation.kind is \"surrogate\"");
}

TEST(ConfigTest, GoalLineShape) {
  ExpectError(With(Minimal(), "/opponents/0/surrogate/goals_for", {1, 2, 3}),
              "opponents[0].surrogate.goals_for",
              "expected two numbers [at_weakest, at_strongest], got 3 values");
  ExpectError(With(Minimal(), "/opponents/0/surrogate/goals_for/1", "2"),
              "opponents[0].surrogate.goals_for[1]", "expected a number, got string");
}

TEST(ConfigTest, GoalLineOutOfRange) {
  ExpectError(With(Minimal(), "/opponents/0/surrogate/goals_against", {1, -0.4}),
              "opponents[0].surrogate.goals_against",
              "gives -0.4 expected goals at strength 1.0; must stay within [0, 16] (chances)");
  ExpectError(With(Minimal(), "/opponents/0/surrogate/goals_for", {0.5, 17}),
              "opponents[0].surrogate.goals_for", "must stay within [0, 16] (chances)");
  // The bound follows chances.
  EXPECT_NO_THROW(ParseConfig(With(With(Minimal(), "/opponents/0/surrogate/goals_for", {0.5, 17}),
                                   "/surrogate/chances", 20),
                              {}));
}

// ---------------------------------------------------------------------------------------------
// The surrogate section

TEST(ConfigTest, RoleWeightsMissingAnElement) {
  json weights = json::object();
  for (Element e : kPaperElements) {
    weights[std::to_string(e)] = 0.5;
  }
  weights.erase("7");
  ExpectError(With(Minimal(), "/surrogate/role_weights", weights), "surrogate.role_weights",
              "missing a weight for element 7");
}

TEST(ConfigTest, RoleWeightsExtraKey) {
  json weights = json::object();
  for (Element e : kPaperElements) {
    weights[std::to_string(e)] = 0.5;
  }
  weights["12"] = 0.5;
  ExpectError(With(Minimal(), "/surrogate/role_weights", weights), "surrogate.role_weights.12",
              "unknown key (expected one of the design elements: 2, 3, 4");
  weights.erase("12");
  weights.erase("2");
  weights["02"] = 0.5;  // not the canonical spelling of element 2
  ExpectError(With(Minimal(), "/surrogate/role_weights", weights), "surrogate.role_weights.02",
              "unknown key");
}

TEST(ConfigTest, RoleWeightsMustBeNonNegative) {
  json weights = json::object();
  for (Element e : kPaperElements) {
    weights[std::to_string(e)] = 0.5;
  }
  weights["3"] = -0.1;
  ExpectError(With(Minimal(), "/surrogate/role_weights", weights), "surrogate.role_weights.3",
              "must be >= 0");
}

TEST(ConfigTest, RoleWeightsOfOtherElements) {
  json document = With(Minimal(), "/design/elements", {1, 2, 3});
  document["design"]["initial"] = {3, 1, 2};
  ExpectError(document, "surrogate.role_weights", "required when design.elements are not 2..11");

  document["surrogate"]["role_weights"] = {{"1", 0.1}, {"2", 0.2}, {"3", 0.3}};
  const Config config = ParseConfig(document, {});
  EXPECT_EQ(config.surrogate.role_weights,
            (std::map<Element, double>{{1, 0.1}, {2, 0.2}, {3, 0.3}}));
  EXPECT_EQ(config.phase2.max_shift_at_start, 2);
}

TEST(ConfigTest, Interactions) {
  const json one = {{"a", 2}, {"b", 3}, {"weight", -0.2}};
  const Config config = ParseConfig(With(Minimal(), "/surrogate/interactions", {one}), {});
  ASSERT_EQ(config.surrogate.interactions.size(), 1u);
  EXPECT_EQ(config.surrogate.interactions[0].a, 2);
  EXPECT_EQ(config.surrogate.interactions[0].b, 3);
  EXPECT_EQ(config.surrogate.interactions[0].weight, -0.2);

  ExpectError(With(Minimal(), "/surrogate/interactions", {{{"a", 2}, {"b", 2}, {"weight", 1}}}),
              "surrogate.interactions[0].b", "must differ from a (2)");
  ExpectError(With(Minimal(), "/surrogate/interactions", {{{"a", 2}, {"b", 12}, {"weight", 1}}}),
              "surrogate.interactions[0].b", "must be one of design.elements");
  ExpectError(With(Minimal(), "/surrogate/interactions", {{{"a", 2}, {"b", 3}}}),
              "surrogate.interactions[0].weight", "missing; expected a number");
  ExpectError(
      With(Minimal(), "/surrogate/interactions", {one, {{"a", 3}, {"b", 2}, {"weight", 0.1}}}),
      "surrogate.interactions[1]", "pair (3, 2) is already given at surrogate.interactions[0]");
}

// ---------------------------------------------------------------------------------------------
// Phase 2 temperatures

TEST(ConfigTest, TemperatureStepTooLarge) {
  ExpectError(With(Minimal(), "/search/phase2/tests", 12), "search.phase2.t_step",
              "with t_start 0.1 and 12 tests the last temperature would be -0.01; must stay > 0");
  // 0.1 - 10 * 0.01 is zero up to rounding, and zero is not a temperature.
  ExpectError(With(Minimal(), "/search/phase2/tests", 11), "search.phase2.t_step",
              "the last temperature would be 0.0; must stay > 0");
  EXPECT_NO_THROW(ParseConfig(With(Minimal(), "/search/phase2/tests", 0), {}));
  EXPECT_NO_THROW(ParseConfig(With(Minimal(), "/search/phase2/tests", 1), {}));
}

// ---------------------------------------------------------------------------------------------
// Table evaluation and files

TEST_F(ConfigFileTest, TableFileMissing) {
  const ConfigError error = ErrorOf(TableConfig(), dir_);
  EXPECT_EQ(error.path(), "evaluation.table");
  EXPECT_TRUE(Mentions(error, (dir_ / "results.csv").string())) << error.what();
  EXPECT_TRUE(Mentions(error, "does not exist")) << error.what();
}

TEST_F(ConfigFileTest, TableIsResolvedButKeptAsWrittenInEffective) {
  Write("results.csv", "design,opponent,goals_for,goals_against\n");
  const Config config = ParseConfig(TableConfig(), dir_);
  EXPECT_EQ(config.evaluation_kind, "table");
  EXPECT_EQ(config.table_file, (dir_ / "results.csv").lexically_normal());
  EXPECT_EQ(config.effective["evaluation"]["table"], "results.csv");
  // Without lines, the opponent's surrogate is zeros and the role weights the defaults.
  EXPECT_EQ(config.opponents[0].surrogate.goals_for.at_strongest, 0.0);
  EXPECT_EQ(config.surrogate.role_weights, DefaultRoleWeights());
}

TEST_F(ConfigFileTest, TableRequiredIffKindIsTable) {
  ExpectError(Without(TableConfig(), "/evaluation/table"), "evaluation.table",
              "missing; expected a file name");
  ExpectError(With(Minimal(), "/evaluation/table", "results.csv"), "evaluation.table",
              "only allowed when evaluation.kind is \"table\"");
}

TEST_F(ConfigFileTest, TableKindFillsRoleWeightsOfOtherElements) {
  Write("results.csv", "");
  json document = With(TableConfig(), "/design/elements", {1, 2, 3});
  document["design"]["initial"] = {1, 2, 3};
  const Config config = ParseConfig(document, dir_);
  EXPECT_EQ(config.surrogate.role_weights,
            (std::map<Element, double>{{1, 1.0}, {2, 1.0}, {3, 1.0}}));
}

TEST_F(ConfigFileTest, LoadConfigResolvesAgainstTheFilesFolder) {
  Write("sub/results.csv", "");
  json document = TableConfig();
  document["evaluation"]["table"] = "results.csv";
  const fs::path file = Write("sub/experiment.json", document.dump(2));
  const Config config = LoadConfig(file);
  EXPECT_EQ(config.table_file, (dir_ / "sub" / "results.csv").lexically_normal());
}

TEST_F(ConfigFileTest, InvalidJsonSyntax) {
  const fs::path file = Write("broken.json", "{\"run\": {\"name\": \"demo\",}}");
  const ConfigError error = LoadError(file);
  EXPECT_EQ(error.path(), "(file)");
  EXPECT_TRUE(Mentions(error, "invalid JSON in " + file.string() + " at byte ")) << error.what();
  EXPECT_TRUE(Mentions(error, "parse error")) << error.what();
}

TEST_F(ConfigFileTest, EmptyFileIsInvalidJson) {
  EXPECT_EQ(LoadError(Write("empty.json", "")).path(), "(file)");
}

TEST_F(ConfigFileTest, UnreadableFile) {
  const fs::path file = dir_ / "absent.json";
  const ConfigError error = LoadError(file);
  EXPECT_EQ(error.path(), file.string());
  EXPECT_TRUE(Mentions(error, "cannot read the config file")) << error.what();
  EXPECT_EQ(LoadError(dir_).path(), dir_.string());
}

TEST_F(ConfigFileTest, DuplicateKeysAreRejected) {
  ConfigError error = LoadError(Write(
      "a.json", R"({"run": {"name": "a"}, "search": {"phase1": {"games": 10, "games": 20}}})"));
  EXPECT_EQ(error.path(), "search.phase1.games");
  EXPECT_TRUE(Mentions(error, "duplicate key")) << error.what();

  error = LoadError(Write("b.json", R"({"opponents": [{"name": "a"}, [1, 2], {"name": "b",
      "weight": 1, "weight": 2}]})"));
  EXPECT_EQ(error.path(), "opponents[2].weight");
}

TEST_F(ConfigFileTest, LoadConfigParsesAValidFile) {
  const Config config = LoadConfig(Write("ok.json", Minimal().dump()));
  EXPECT_EQ(config.effective, ParseConfig(Minimal(), {}).effective);
}

TEST(ConfigTest, StoreSynchronous) {
  EXPECT_EQ(ParseConfig(Minimal(), {}).store.synchronous, "normal");
  EXPECT_EQ(ParseConfig(With(Minimal(), "/store/synchronous", "full"), {}).store.synchronous,
            "full");
  EXPECT_EQ(ParseConfig(With(Minimal(), "/store/synchronous", "full"), {})
                .effective["store"]["synchronous"],
            "full");
  ExpectError(With(Minimal(), "/store/synchronous", "off"), "store.synchronous",
              "expected one of \"normal\", \"full\", got \"off\"");
  ExpectError(With(Minimal(), "/store/journal", "wal"), "store.journal", "unknown key");
}

TEST(ConfigTest, SequentialSection) {
  // Off by default, and then absent from the effective config: a paper run keeps its hash.
  const Config plain = ParseConfig(Minimal(), {});
  EXPECT_FALSE(plain.sequential.enabled);
  EXPECT_FALSE(plain.effective["search"].contains("sequential"));

  const json section = {{"enabled", true}, {"first_stage", 50}, {"stage", 25},
                        {"alpha", 0.01},   {"beta", 0.1},       {"indifference", 0.2}};
  const Config config = ParseConfig(With(Minimal(), "/search/sequential", section), {});
  EXPECT_TRUE(config.sequential.enabled);
  EXPECT_EQ(config.sequential.first_stage, 50);
  EXPECT_EQ(config.sequential.stage, 25);
  EXPECT_EQ(config.sequential.test.alpha, 0.01);
  EXPECT_EQ(config.sequential.test.beta, 0.1);
  EXPECT_EQ(config.sequential.test.indifference, 0.2);
  EXPECT_EQ(config.effective["search"]["sequential"], section);

  ExpectError(With(Minimal(), "/search/sequential/first_stage", 5), "search.sequential.first_stage",
              ">= 10");
  ExpectError(With(Minimal(), "/search/sequential/stage", 0), "search.sequential.stage", ">= 1");
  ExpectError(With(Minimal(), "/search/sequential/alpha", 0.5), "search.sequential.alpha",
              "expected an error rate in (0, 0.5), got 0.5");
  ExpectError(With(Minimal(), "/search/sequential/beta", 0), "search.sequential.beta", "> 0");
  ExpectError(With(Minimal(), "/search/sequential/indifference", -1),
              "search.sequential.indifference", "> 0");
  ExpectError(With(Minimal(), "/search/sequential/stages", 3), "search.sequential.stages",
              "unknown key");
}

// Sequential decisions alone get the search benchmark's best settings.
TEST(ConfigTest, SequentialDefaultsAreTheBenchmarksBest) {
  const Config config =
      ParseConfig(With(Minimal(), "/search/sequential", json{{"enabled", true}}), {});
  EXPECT_EQ(config.sequential.first_stage, 30);
  EXPECT_EQ(config.sequential.stage, 30);
  EXPECT_EQ(config.sequential.test.alpha, 0.05);
  EXPECT_EQ(config.sequential.test.beta, 0.05);
  EXPECT_EQ(config.sequential.test.indifference, 0.15);
  EXPECT_EQ(config.phase2.tests, 30);
  EXPECT_DOUBLE_EQ(config.phase2.t_step, 0.1 / 30);
  // A schedule the config spells out stays as written, and the paper's stays the paper's.
  const Config paper = ParseConfig(Minimal(), {});
  EXPECT_EQ(paper.phase2.tests, 10);
  EXPECT_EQ(paper.phase2.t_step, 0.01);
  json spelled = With(Minimal(), "/search/sequential", json{{"enabled", true}});
  spelled["search"]["phase2"] = {{"tests", 8}};
  EXPECT_EQ(ParseConfig(spelled, {}).phase2.tests, 8);
  EXPECT_EQ(ParseConfig(spelled, {}).phase2.t_step, 0.01);
}

TEST(ConfigTest, BudgetSection) {
  const Config plain = ParseConfig(Minimal(), {});
  EXPECT_EQ(plain.budget.games, 0);
  EXPECT_FALSE(plain.effective["search"].contains("budget"));

  json budgeted = With(Minimal(), "/search/sequential", json{{"enabled", true}});
  budgeted["search"]["budget"] = {{"games", 250000}};
  const Config config = ParseConfig(budgeted, {});
  EXPECT_EQ(config.budget.games, 250000);
  EXPECT_EQ(config.effective["search"]["budget"], json({{"games", 250000}}));

  for (const json& bad : {json(0), json(-5), json(1.5), json("many"), json(int64_t{1} << 51)}) {
    SCOPED_TRACE(bad.dump());
    ExpectError(With(budgeted, "/search/budget/games", bad), "search.budget.games", "");
  }
  ExpectError(With(budgeted, "/search/budget", json::object()), "search.budget.games", "missing");
  ExpectError(With(budgeted, "/search/budget/share", 0.5), "search.budget.share", "unknown key");
  ExpectError(With(Minimal(), "/search/budget", json{{"games", 1000}}), "search.budget.games",
              "needs search.sequential.enabled");
}

TEST(ConfigTest, ModelSection) {
  json budgeted = With(Minimal(), "/search/sequential", json{{"enabled", true}});
  budgeted["search"]["budget"] = {{"games", 250000}};
  EXPECT_FALSE(ParseConfig(budgeted, {}).model.enabled);
  EXPECT_FALSE(ParseConfig(budgeted, {}).effective["search"].contains("model"))
      << "runs without the model keep the effective config (and hash) they had";
  const Config guided = ParseConfig(With(budgeted, "/search/model/enabled", true), {});
  EXPECT_TRUE(guided.model.enabled);
  EXPECT_EQ(guided.effective["search"]["model"], json({{"enabled", true}}));
  EXPECT_FALSE(ParseConfig(With(budgeted, "/search/model/enabled", false), {}).model.enabled);

  ExpectError(With(budgeted, "/search/model/enabled", "yes"), "search.model.enabled", "");
  ExpectError(With(budgeted, "/search/model/share", 0.1), "search.model.share", "unknown key");
  json unbudgeted = With(Minimal(), "/search/sequential", json{{"enabled", true}});
  ExpectError(With(unbudgeted, "/search/model/enabled", true), "search.model.enabled",
              "needs search.budget.games");
}

TEST(ConfigTest, FitnessSection) {
  // Absent: the opponents' own weights, and no section in the effective config (nor the hash).
  EXPECT_FALSE(ParseConfig(Minimal(), {}).fitness.dynamic_nash());
  EXPECT_FALSE(ParseConfig(Minimal(), {}).effective.contains("fitness"));
  EXPECT_FALSE(
      ParseConfig(With(Minimal(), "/fitness/weights", "opponents"), {}).fitness.dynamic_nash());

  json pool = With(Minimal(), "/search/sequential", json{{"enabled", true}});
  pool["opponents"].push_back(
      {{"name", "mt"}, {"surrogate", {{"goals_for", {0.5, 2.5}}, {"goals_against", {3.0, 0.5}}}}});
  const json dynamic =
      With(pool, "/fitness", {{"weights", "dynamic-nash"}, {"tournament", "rr/round-robin.db"}});
  const Config config = ParseConfig(dynamic, "/experiments");
  EXPECT_TRUE(config.fitness.dynamic_nash());
  EXPECT_EQ(config.fitness.tournament, "/experiments/rr/round-robin.db")
      << "resolved against the config's folder, not opened: a worker parses it too";
  EXPECT_EQ(config.effective["fitness"],
            json({{"weights", "dynamic-nash"}, {"tournament", "rr/round-robin.db"}}));
  EXPECT_TRUE(config.fitness.tournament_payoff.empty()) << "the master's to read";
  // Its effective config parses again as it is (workers and queries do).
  EXPECT_TRUE(ParseConfig(config.effective, ".").fitness.dynamic_nash());

  ExpectError(With(pool, "/fitness/weights", "nash"), "fitness.weights",
              "expected \"opponents\" or \"dynamic-nash\"");
  ExpectError(With(pool, "/fitness/tournament", "rr.db"), "fitness.tournament",
              "only allowed when fitness.weights is \"dynamic-nash\"");
  ExpectError(Without(dynamic, "/fitness/tournament"), "fitness.tournament", "missing");
  ExpectError(With(dynamic, "/fitness/tournament", ""), "fitness.tournament", "empty");
  ExpectError(With(dynamic, "/fitness/extra", 1), "fitness.extra", "unknown key");
  ExpectError(With(dynamic, "/opponents/1/weight", 0.5), "opponents[1].weight",
              "has no effect with fitness.weights \"dynamic-nash\"");
  ExpectError(Without(dynamic, "/search/sequential"), "fitness.weights",
              "needs search.sequential.enabled");
  json one = dynamic;
  one["opponents"].erase(1);
  ExpectError(one, "fitness.weights", "at least 2 opponents");
}

TEST(ConfigTest, CommonRandomNumbersAreOnUnlessTurnedOff) {
  EXPECT_TRUE(ParseConfig(Minimal(), {}).common_random_numbers);
  EXPECT_FALSE(
      ParseConfig(Minimal(), {}).effective["evaluation"].contains("common_random_numbers"));
  const Config off = ParseConfig(With(Minimal(), "/evaluation/common_random_numbers", false), {});
  EXPECT_FALSE(off.common_random_numbers);
  EXPECT_EQ(off.effective["evaluation"]["common_random_numbers"], false);
  ExpectError(With(Minimal(), "/evaluation/common_random_numbers", "yes"),
              "evaluation.common_random_numbers", "boolean");
}

TEST(ConfigTest, EvaluateSection) {
  // Absent: not part of the effective config, so a search's identity does not change.
  EXPECT_FALSE(ParseConfig(Minimal(), {}).evaluate.has_value());
  EXPECT_FALSE(ParseConfig(Minimal(), {}).effective.contains("evaluate"));

  const json variants = {{{"name", "v1.6"}},
                         {{"name", "v2.6"}, {"design", {5, 4, 2, 3, 7, 6, 8, 10, 11, 9}}}};
  const Config config =
      ParseConfig(With(Minimal(), "/evaluate", {{"games", 50}, {"variants", variants}}), {});
  ASSERT_TRUE(config.evaluate.has_value());
  EXPECT_EQ(config.evaluate->games, 50);
  ASSERT_EQ(config.evaluate->variants.size(), 2U);
  EXPECT_EQ(config.evaluate->variants[0].design, config.initial);  // the default design
  EXPECT_EQ(config.evaluate->variants[1].design.ToString(), "5 4 2 3 7 6 8 10 11 9");
  EXPECT_TRUE(config.effective.contains("evaluate"));

  ExpectError(With(Minimal(), "/evaluate/games", 1), "evaluate.games", ">= 2");
  ExpectError(With(Minimal(), "/evaluate/variants", json::array()), "evaluate.variants",
              "at least one variant");
  ExpectError(With(Minimal(), "/evaluate/variants", {{{"name", "a"}}, {{"name", "a"}}}),
              "evaluate.variants[1].name", "appears twice");
  ExpectError(With(Minimal(), "/evaluate/variants", {{{"name", "a"}, {"design", {2, 3}}}}),
              "evaluate.variants[0].design", "permutation");
  ExpectError(With(Minimal(), "/evaluate/variants", {{{"name", "a"}, {"color", "red"}}}),
              "evaluate.variants[0].color", "unknown key");
  ExpectError(With(Minimal(), "/evaluate/variants", {{{"name", "a"}, {"rcss", json::object()}}}),
              "evaluate.variants[0].rcss", "only allowed when evaluation.kind is \"rcss\"");
}

TEST(ConfigTest, TournamentSection) {
  EXPECT_FALSE(ParseConfig(Minimal(), {}).tournament.has_value());
  json two = Minimal();
  two["opponents"] = json::array();
  for (const auto& [name, strength] : {std::pair{"a", 0.3}, std::pair{"b", 0.7}}) {
    two["opponents"].push_back(
        {{"name", name},
         {"surrogate",
          {{"goals_for", {0.5, 2.0}}, {"goals_against", {4.0, 1.0}}, {"strength", strength}}}});
  }
  const Config config = ParseConfig(With(two, "/tournament/games", 10), {});
  ASSERT_TRUE(config.tournament.has_value());
  EXPECT_EQ(config.tournament->games, 10);
  ExpectError(With(two, "/tournament/games", 0), "tournament.games", ">= 2");
  ExpectError(With(two, "/tournament/rounds", 3), "tournament.rounds", "unknown key");
  ExpectError(With(Minimal(), "/tournament/games", 10), "opponents", "at least 2 teams");
}

}  // namespace
}  // namespace dca
