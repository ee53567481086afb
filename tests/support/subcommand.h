// Runs dca-master subcommands in the test's own process, as MasterMain would: the output and
// exit code of one command line, without a child process.
#pragma once

#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace dca::testing {

struct SubcommandResult {
  int code = -1;
  std::string out;
  std::string err;
};

// `add` registers the subcommands on the app, writing to `out` and `err`; then `args` (without
// the program name) is parsed and the chosen command run. A parse error gives code 2.
using AddSubcommands = std::function<void(CLI::App& app, std::function<int()>& action,
                                          std::ostream* out, std::ostream* err)>;

inline SubcommandResult RunSubcommand(std::vector<std::string> args, const AddSubcommands& add) {
  CLI::App app;
  app.require_subcommand(1);
  std::function<int()> action;
  std::ostringstream out, err;
  add(app, action, &out, &err);
  args.insert(args.begin(), "dca-master");
  std::vector<char*> argv;
  for (std::string& arg : args) {
    argv.push_back(arg.data());
  }
  SubcommandResult result;
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
    result.code = action();
  } catch (const CLI::ParseError& e) {
    result.code = app.exit(e, out, err) == 0 ? 0 : 2;
  }
  result.out = out.str();
  result.err = err.str();
  return result;
}

}  // namespace dca::testing
