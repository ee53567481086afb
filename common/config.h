// The experiment configuration: a JSON file, validated in full before anything runs.
// docs/configuration.md documents every key. Errors name the JSON path of the bad value.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/design_point.h"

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

// How games travel between master and workers (docs/protocol.md).
struct TransportConfig {
  int heartbeat_ms = 1000;          // heartbeat interval, both ways
  int liveness = 5;                 // missed intervals before a peer counts as dead
  int max_attempts = 3;             // failed attempts before a job is marked failed
  bool allow_failed_games = false;  // evaluate a test without its failed jobs, or stop
};

struct Config {
  std::string name;
  uint64_t seed = 1;
  std::vector<Element> elements;
  DesignPoint initial;
  std::vector<OpponentConfig> opponents;
  std::string evaluation_kind;       // "surrogate" or "table"
  std::filesystem::path table_file;  // for "table", resolved against the config's folder
  bool alternate_sides = true;
  SurrogateConfig surrogate;
  Phase1Config phase1;
  Phase2Config phase2;
  TransportConfig transport;
  std::string log_level = "info";

  // The configuration with every default filled in: what is stored with a run and hashed.
  nlohmann::json effective;

  std::vector<double> OpponentWeights() const;
};

// Validates `document` and fills in defaults. `base_dir` resolves relative file names.
// Throws ConfigError on the first bad value.
Config ParseConfig(const nlohmann::json& document, const std::filesystem::path& base_dir);

// Reads and parses a config file; a file that is not valid JSON is a ConfigError too.
Config LoadConfig(const std::filesystem::path& file);

}  // namespace dca
