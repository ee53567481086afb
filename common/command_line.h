// What dca-master and dca-worker share about their command lines: the exit codes (0 success,
// 1 a failure while running, 2 bad usage or configuration) and the reading of argv with CLI11.
#pragma once

#include <optional>

#include <CLI/CLI.hpp>

namespace dca {

inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// Parses argv into `app`. Returns the exit code when the program should stop now: 0 after
// --help (printed), kExitUsage after a usage error (CLI11 has printed it); nothing to go on.
// Inline, since CLI11 is header-only and slow to compile: only the two mains pay for it.
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the error and the hint to --help
    return kExitUsage;
  }
  return std::nullopt;
}

}  // namespace dca
