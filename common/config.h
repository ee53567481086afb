// The experiment configuration: a JSON file, validated in full before anything runs.
// docs/configuration.md documents every key. Errors name the JSON path of the bad value.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/design_point.h"
#include "common/sequential.h"

namespace dca {

// A bad configuration value; what() reads "<json path>: <what was expected>".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& path, const std::string& message)
      : std::runtime_error(path + ": " + message), path_(path) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Expected goals of one side at team strength 0 and 1 (linear in between).
struct GoalLine {
  double at_weakest = 0.0;
  double at_strongest = 0.0;
  double At(double strength) const { return at_weakest + (at_strongest - at_weakest) * strength; }
};

struct SurrogateOpponent {
  GoalLine goals_for;      // goals the optimised team scores against this opponent
  GoalLine goals_against;  // goals it concedes
  // Its own strength on the model's scale, for round-robin tournaments among the opponents
  // (SurrogateModel::PlayDuel); absent unless the config gives it.
  std::optional<double> strength;
};

struct OpponentConfig {
  std::string name;
  double weight = 1.0;
  SurrogateOpponent surrogate;
};

struct Interaction {
  Element a = 0;
  Element b = 0;
  double weight = 0.0;
};

// The statistical game model of DESIGN.md (see common/surrogate.h).
struct SurrogateConfig {
  int player_types = 18;  // heterogeneous types drawn per game
  int chances = 16;       // scoring chances per side per game
  std::map<Element, double> role_weights;
  std::vector<Interaction> interactions;
  double game_seconds = 0.0;  // simulated wall time of one game
};

struct Phase1Config {
  int initial_games = 2000;
  int games = 1000;
  double threshold_se = 1.0;
};

// Sequential early stopping (docs/statistics.md): a test is played in stages and stops as soon
// as the decision it exists for is settled, never beyond its phase's game count. Off, every test
// plays its phase's game count, as in the paper.
struct SequentialConfig {
  bool enabled = false;
  int first_stage = 30;  // games per opponent of a test's first look
  int stage = 30;        // games per opponent added before each further look
  SequentialTestConfig test;
};

// A game budget (docs/statistics.md "The game budget"): the most games the whole run may play,
// every phase and the confirmation included. The sequential search plans its precision to use
// it. No budget (games 0): every test is capped by its phase's game count, as before.
struct BudgetConfig {
  int64_t games = 0;
  // The budgets in force before `games`, oldest first, of a model-guided run whose budget grew
  // on resume: set by the run from its database, never read from a config file.
  std::vector<int64_t> grown_from = {};
};

// The model-guided search (docs/statistics.md "The fitness model"): a budgeted sequential
// search whose answer races the design points that a model of all its games proposes.
struct ModelConfig {
  bool enabled = false;
};

// How a test's fitness weighs the opponents: by their own `weight`s ("opponents"), or by dynamic
// Nash weights, re-solved from the opponents' round robin and the search's best design point
// whenever the best moves (docs/evaluation.md "Dynamic Nash weights").
struct FitnessConfig {
  std::string weights = "opponents";  // or "dynamic-nash"
  std::filesystem::path tournament;   // dynamic-nash: the round robin's database or JSON file
  std::string tournament_as_written;  // as the config spells it: what `effective` keeps
  // The round robin's payoff among the opponents, in config order (row against column): set by
  // the master from `tournament` (LoadTournamentPayoff), never read from a config file.
  std::vector<std::vector<double>> tournament_payoff = {};

  bool dynamic_nash() const { return weights == "dynamic-nash"; }
};

struct Phase2Config {
  bool enabled = true;
  int reevaluate_games = 16000;
  int games = 16000;
  int tests = 10;
  double t_start = 0.10;
  double t_step = 0.01;
  // Largest insertion shift of a proposal at t_start; it shrinks as T falls. ParseConfig
  // resolves the config's 0 ("n - 1", n = number of elements) so this holds 1..n-1.
  int max_shift_at_start = 0;
};

// One command of the rcss runner: argv templates with {placeholders} (ExpandPlaceholders),
// extra environment variables and the working directory, all expanded per game. Never run
// through a shell: a template is split into arguments before anything is substituted.
struct RcssCommand {
  std::vector<std::string> argv;  // argv[0] is the program, found on PATH if it has no '/'
  std::map<std::string, std::string> env;
  std::string cwd = "{match_dir}";
};

// A team as rcssserver sees it: the name its players send in (init NAME ...), and how to
// start it. The runner waits for 11 players of that name.
struct RcssTeam {
  std::string name;
  RcssCommand command;
};

// Real games: rcssserver in synch mode plus two teams per game (docs/rcss.md).
struct RcssConfig {
  RcssCommand server;
  // User parameters "server::half_time" -> 300 (a JSON scalar); the runner adds the forced ones.
  std::map<std::string, nlohmann::json> parameters;
  RcssTeam team;                              // the optimised team
  std::string design_delivery = "both";       // "list" (DCA_DESIGN), "file" or "both"
  std::map<std::string, RcssTeam> opponents;  // by opponent name, one per config opponent
  std::string side = "alternate";             // "alternate" (the job's side), "left", "right"
  double cores_per_game = 1.5;
  std::string host = "127.0.0.1";  // where the teams find the server
  int first_port = 20000;          // ports of games: blocks of three within [first, last]
  int last_port = 32767;
  std::string lock_dir = "/tmp/dca-rcss-ports";
  std::string work_dir;              // games' directories; empty: $TMPDIR or /tmp
  std::string isolation = "none";    // "none", "namespaces" or "auto"
  double start_timeout_s = 10.0;     // server start to its ports bound
  double connect_timeout_s = 30.0;   // ports bound to all 22 players connected
  double game_timeout_s = 600.0;     // server start to server exit
  double kill_grace_s = 2.0;         // SIGTERM to SIGKILL
  std::string keep_logs = "failed";  // "none", "failed" or "all"
  std::string log_dir = "rcss-logs";
  bool compress_logs = true;
};

// Substitutes every {name} of `text` with values.at(name); "{{" and "}}" stand for literal
// braces. Throws std::invalid_argument naming an unknown placeholder or a stray brace.
std::string ExpandPlaceholders(std::string_view text,
                               const std::map<std::string, std::string, std::less<>>& values);

// Games played by a long-lived program of the user's that speaks JSON lines
// (docs/evaluation.md "Games from a program"): one per slot, kept for many games.
struct ProcessConfig {
  std::vector<std::string> command;  // argv templates with {slot} and {run}; never a shell
  double timeout_s = 10.0;           // the longest wait for one game's answer
  double cores_per_game = 1.0;       // sets a worker's default slot count
};

// How games travel between master and workers (docs/protocol.md).
struct TransportConfig {
  int heartbeat_ms = 1000;          // heartbeat interval, both ways
  int liveness = 5;                 // missed intervals before a peer counts as dead
  int max_attempts = 3;             // failed attempts before a job is marked failed
  bool allow_failed_games = false;  // evaluate a test without its failed jobs, or stop
  int quarantine_after = 3;         // failures in a row that quarantine a worker (0: never)
};

// How the master writes its SQLite file (docs/schema.md). "normal" survives a crash of the
// master; "full" also the machine's power loss, at the cost of an fsync per commit.
struct StoreConfig {
  std::string synchronous = "normal";  // or "full"
};

// A team variant of a batch evaluation (`dca-master evaluate`): a version of the optimised team
// played against every opponent of the pool.
struct BatchVariant {
  std::string name;
  DesignPoint design;                    // what {design} and the surrogate's strength get
  std::optional<double> strength;        // surrogate: a fixed team strength instead of the design's
  std::optional<RcssTeam> team;          // rcss: its start command; absent: rcss.team
  std::string design_delivery = "both";  // of `team`, as rcss.team.design
};

// `evaluate`: variants x opponents, `games` games per pair.
struct EvaluateConfig {
  int games = 2000;
  std::vector<BatchVariant> variants;  // default: one variant "initial", design.initial
};

// `tournament`: a round robin among the opponents, `games` games per pair.
struct TournamentConfig {
  int games = 1000;
};

struct Config {
  std::string name;
  uint64_t seed = 1;
  std::vector<Element> elements;
  DesignPoint initial;
  std::vector<OpponentConfig> opponents;
  FitnessConfig fitness;
  std::string evaluation_kind;       // "surrogate", "table", "rcss" or "process"
  std::filesystem::path table_file;  // for "table", resolved against the config's folder
  bool alternate_sides = true;
  SurrogateConfig surrogate;
  RcssConfig rcss;        // for "rcss" only
  ProcessConfig process;  // for "process" only
  Phase1Config phase1;
  Phase2Config phase2;
  SequentialConfig sequential;
  BudgetConfig budget;
  ModelConfig model;
  // Game g against opponent o has the same seed (player types) for every candidate, so
  // comparisons cancel the luck of the draw. Off, every test draws its own seeds.
  bool common_random_numbers = true;
  TransportConfig transport;
  StoreConfig store;
  std::string log_level = "info";
  // Present only when the config has the section: it is not part of a search's identity.
  std::optional<EvaluateConfig> evaluate;
  std::optional<TournamentConfig> tournament;

  // The configuration with every default filled in: what is stored with a run and hashed.
  nlohmann::json effective;

  std::vector<double> OpponentWeights() const;
};

// Validates `document` and fills in defaults. `base_dir` resolves relative file names.
// Throws ConfigError on the first bad value.
Config ParseConfig(const nlohmann::json& document, const std::filesystem::path& base_dir);

// The `evaluate` section with its defaults when the config has none (what `dca-master evaluate`
// plays), and its effective JSON.
EvaluateConfig EvaluateOrDefault(const Config& config);
nlohmann::json EvaluateJson(const EvaluateConfig& evaluate);
nlohmann::json TournamentJson(const TournamentConfig& tournament);
// Throws ConfigError (naming the JSON path) unless the config can play a round robin among its
// opponents: at least two, each with surrogate.strength on the surrogate, with distinct team
// names on rcss.
void CheckTournament(const Config& config);

// Reads and parses a config file; a file that is not valid JSON is a ConfigError too.
Config LoadConfig(const std::filesystem::path& file);

}  // namespace dca
