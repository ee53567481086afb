// Games from a program of the user's: the process section (docs/evaluation.md "Games from a
// program") and its effective JSON.
#include <map>
#include <string>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca::config_parsing {

namespace {

constexpr double kLongestTimeout = 86400.0;

// A word of the command may name the slot and the run; stand-in values find every other
// placeholder, and stray braces, before anything runs.
void CheckWord(const std::string& word, const std::string& path) {
  try {
    (void)ExpandPlaceholders(word, {{"slot", "0"}, {"run", "run"}});
  } catch (const std::invalid_argument& e) {
    Fail(path, e.what());
  }
}

}  // namespace

ProcessConfig ParseProcess(const json& value) {
  const Section process(value, "process", {"command", "timeout_s", "cores_per_game"});
  ProcessConfig out;
  const std::string path = process.PathOf("command");
  const json& command = process.Get(
      "command", "a non-empty array of strings (the program and its arguments, never a shell)");
  if (!command.is_array()) {
    FailType(path, "a non-empty array of strings (the program and its arguments)", command);
  }
  if (command.empty()) {
    Fail(path, "must name a program: expected a non-empty array of strings, got []");
  }
  for (size_t i = 0; i < command.size(); ++i) {
    const std::string word_path = IndexPath(path, i);
    if (!command[i].is_string()) {
      FailType(word_path, "a string", command[i]);
    }
    out.command.push_back(command[i].get<std::string>());
    CheckWord(out.command.back(), word_path);
  }
  if (out.command[0].empty()) {
    Fail(IndexPath(path, 0), "must name a program, got an empty string");
  }
  out.timeout_s = process.NumberOr("timeout_s", out.timeout_s, Sign::kPositive);
  if (out.timeout_s > kLongestTimeout) {
    Fail(process.PathOf("timeout_s"), "must be at most " + FormatNumber(kLongestTimeout) +
                                          " (a day), got " + FormatNumber(out.timeout_s));
  }
  out.cores_per_game = process.NumberOr("cores_per_game", out.cores_per_game, Sign::kPositive);
  return out;
}

json ProcessJson(const ProcessConfig& process) {
  return {{"command", process.command},
          {"timeout_s", process.timeout_s},
          {"cores_per_game", process.cores_per_game}};
}

}  // namespace dca::config_parsing
