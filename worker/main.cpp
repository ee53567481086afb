// dca-worker: plays match jobs for a dca-master. Distributed evaluation over ZeroMQ is the
// next milestone; until then `dca-master run` plays every game in its own process.
#include <iostream>

#include <CLI/CLI.hpp>

int main(int argc, char** argv) {
  CLI::App app{"dca-worker: plays RoboCup 2D games for a dca-master"};
  std::string endpoint;
  int slots = 0;
  app.add_option("--connect", endpoint, "master endpoint, e.g. tcp://host:5555")->required();
  app.add_option("--slots", slots, "games to run at once");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  std::cerr << "dca-worker: this version plays games inside dca-master only; distributed "
               "workers are not available yet\n";
  return 1;
}
