// What every dca-master command shares about errors: the exit codes of common/command_line.h
// (bad usage or configuration is reported before anything is written), the exception that
// means "bad usage", and the checks of arguments every command takes.
#pragma once

#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/command_line.h"
#include "common/config.h"
#include "master/query/formats.h"

namespace dca {

// Exit code 2; the message names the option or JSON path and what was expected.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Runs `command`; prints an exception as "error: ..." on `err` and returns its exit code.
inline int Guarded(const std::function<int()>& command, std::ostream& err) {
  try {
    return command();
  } catch (const UsageError& e) {
    err << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    err << "error: " << e.what() << "\n";
    return kExitFailure;
  }
}

// The config file, or a UsageError naming the file and the JSON path of the problem.
inline Config LoadConfigOrThrow(const std::string& file) {
  try {
    return LoadConfig(file);
  } catch (const ConfigError& e) {
    throw UsageError("config " + file + ": " + e.what());
  }
}

// --format as one of `allowed`, or a UsageError listing them.
inline Format FormatOrThrow(const std::string& text, const std::vector<Format>& allowed) {
  try {
    return ParseFormat(text, allowed);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

}  // namespace dca
