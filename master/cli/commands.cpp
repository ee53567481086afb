#include "master/cli/commands.h"

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/config.h"
#include "common/logging.h"
#include "common/surrogate.h"
#include "master/query/formats.h"
#include "master/run.h"
#include "master/store/run_store.h"

namespace dca {

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// A usage or configuration error: reported with exit code 2, before anything is written.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

Config LoadConfigOrThrow(const std::string& file) {
  try {
    return LoadConfig(file);
  } catch (const ConfigError& e) {
    throw UsageError("config " + file + ": " + e.what());
  }
}

Format FormatOrThrow(const std::string& text, const std::vector<Format>& allowed) {
  try {
    return ParseFormat(text, allowed);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

int Run(const std::string& config_file, const std::string& db_file, const std::string& log_level) {
  const Config config = LoadConfigOrThrow(config_file);
  SetUpLogging(log_level.empty() ? config.log_level : log_level);
  RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadWrite);
  const RunSummary summary = RunSearch(config, store);
  std::cout << (summary.already_finished ? "run already finished: " : "finished: ") << "best "
            << summary.best.design.ToString() << " with goal difference "
            << fmt::format("{:.5f} ± {:.5f}", summary.best.fitness.goal_diff,
                           summary.best.fitness.std_error)
            << " (test " << summary.best.index << "), " << summary.tests << " tests in " << db_file
            << "\n";
  return 0;
}

int Truth(const std::string& config_file, const std::string& design_text, bool optimum) {
  const Config config = LoadConfigOrThrow(config_file);
  if (design_text.empty() == !optimum) {
    throw UsageError("truth: give exactly one of --design or --optimum");
  }
  const SurrogateModel model(config.surrogate, config.opponents);
  DesignPoint design;
  if (optimum) {
    const auto start = std::chrono::steady_clock::now();
    design = model.Optimum();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    spdlog::info("searched all permutations of {} elements in {:.2f} s", design.size(), seconds);
  } else {
    try {
      design = DesignPoint::Parse(design_text, config.elements);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--design: ") + e.what());
    }
  }
  std::cout << "design point     " << design.ToString() << "\n";
  std::cout << fmt::format("expected strength {:.6f}\n", model.ExpectedStrength(design));
  for (size_t o = 0; o < config.opponents.size(); ++o) {
    std::cout << fmt::format("vs {:<14} {:+.5f} (weight {})\n", config.opponents[o].name,
                             model.TrueGoalDiff(design, static_cast<int>(o)),
                             config.opponents[o].weight);
  }
  std::cout << fmt::format("true fitness     {:+.5f}\n", model.TrueFitness(design));
  return 0;
}

int Tests(const std::string& db_file, const std::string& format_text) {
  const Format format =
      FormatOrThrow(format_text, {Format::kTable, Format::kCsv, Format::kJson, Format::kMarkdown});
  const RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadOnly);
  std::cout << FormatTests(store.LoadTests(), format);
  return 0;
}

int Constraints(const std::string& db_file, const std::string& format_text) {
  const Format format =
      FormatOrThrow(format_text, {Format::kTable, Format::kCsv, Format::kJson, Format::kDot});
  const RunStore store = RunStore::Open(db_file, RunStore::Mode::kReadOnly);
  std::cout << FormatConstraints(store.LoadConstraints(), format);
  return 0;
}

}  // namespace

int MasterMain(int argc, char** argv) {
  CLI::App app{"dca-master: Dynamic Constraint Annealing for RoboCup Soccer 2D design points"};
  app.require_subcommand(1);
  std::string config_file, db_file, format = "table", log_level, design;
  bool optimum = false;
  std::function<int()> action;

  CLI::App* run = app.add_subcommand("run", "run or resume a DCA search into a run database");
  run->add_option("--config", config_file, "experiment config (JSON)")->required();
  run->add_option("--db", db_file, "run database (SQLite); an existing one is resumed")->required();
  run->add_option("--log-level", log_level, "trace, debug, info, warn or error (default: config)");
  run->callback([&] { action = [&] { return Run(config_file, db_file, log_level); }; });

  CLI::App* tests = app.add_subcommand("tests", "print the per-test table of a run");
  tests->add_option("--db", db_file, "run database")->required();
  tests->add_option("--format", format, "table, csv, json or markdown");
  tests->callback([&] { action = [&] { return Tests(db_file, format); }; });

  CLI::App* constraints =
      app.add_subcommand("constraints", "print the induced constraints rho(before) < rho(after)");
  constraints->add_option("--db", db_file, "run database")->required();
  constraints->add_option("--format", format, "table, csv, json or dot (transitively reduced)");
  constraints->callback([&] { action = [&] { return Constraints(db_file, format); }; });

  CLI::App* truth = app.add_subcommand(
      "truth",
      "print the surrogate's true expected fitness of a design point (exact, in closed form), "
      "or find the optimum by exhaustive search over all permutations");
  truth->add_option("--config", config_file, "experiment config (JSON)")->required();
  truth->add_option("--design", design, "design point, e.g. \"5 4 2 3 7 6 8 10 11 9\"");
  truth->add_flag("--optimum", optimum, "search all permutations for the best design point");
  truth->callback([&] { action = [&] { return Truth(config_file, design, optimum); }; });

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  try {
    SetUpLogging("info");
    return action();
  } catch (const UsageError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace dca
