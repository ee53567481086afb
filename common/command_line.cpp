#include "common/command_line.h"

namespace dca {

std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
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
