// Config parsing's own, for common/config*.cpp only: the parser of each section of the config
// (each section's file is named below) and the effective-JSON writers used across those files.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/surrogate.h"

namespace dca::config_parsing {

// design.elements when the config gives none: the paper's.
inline const std::vector<Element> kPaperElements = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11};

// run, design, evaluation and opponents (common/config_experiment.cpp).
void ParseRun(const json& value, Config* config);
void ParseDesign(const json& value, Config* config);
// Returns the table path as the user wrote it: that, not the resolved one, goes into
// `effective`, so moving an experiment folder does not change its identity.
std::string ParseEvaluation(const json& value, const std::filesystem::path& base_dir,
                            Config* config);
void ParseOpponents(const json& value, Config* config);
// fitness: how the opponents are weighed (after the opponents, the evaluation and the search).
FitnessConfig ParseFitness(const json& value, const std::filesystem::path& base_dir,
                           const Config& config);

// surrogate, and the goal lines and strengths it must keep valid (common/config_surrogate.cpp).
SurrogateConfig ParseSurrogate(const json& value, const Config& config);
void CheckGoalLines(const Config& config);
// A team strength must lie where the goal lines are valid binomial means.
void CheckStrength(double strength, const StrengthRange& range, const std::string& path);

// search: phase1, phase2, sequential and budget (common/config_search.cpp).
void ParseSearch(const json& value, Config* config);

// transport, store and logging (common/config_operation.cpp).
TransportConfig ParseTransport(const json& value);
StoreConfig ParseStore(const json& value);
std::string ParseLogging(const json& value);

// rcss, the real games (common/config_rcss.cpp).
RcssConfig ParseRcss(const json& value, const Config& config);
RcssTeam ParseOptimisedTeam(const json& value, RcssConfig* rcss,
                            const std::string& team_path = "rcss.team");
json CommandJson(const RcssCommand& command);
json RcssJson(const RcssConfig& rcss);

// process, games from a program of the user's (common/config_process.cpp).
ProcessConfig ParseProcess(const json& value);
json ProcessJson(const ProcessConfig& process);

// evaluate and tournament (common/config_batch.cpp).
EvaluateConfig ParseEvaluate(const json& value, const Config& config);
TournamentConfig ParseTournament(const json& value);

// The effective configuration (common/config_effective.cpp).
json EffectiveJson(const Config& config, const std::string& table_as_written);

}  // namespace dca::config_parsing
