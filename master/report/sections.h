// The sections of a page about a run, shared by the written report (`dca-master report`) and
// the live pages of `dca-master serve`: the configuration, the plot of goal difference per test,
// the per-test table, the results per opponent and the constraint graph. Each is one
// <section> element with a fixed id, built from a RunView the caller reads from the store, and
// styled by StyleSheet().
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "master/query/model.h"
#include "master/report/graphviz.h"
#include "master/report/opponents.h"
#include "master/search/records.h"

namespace dca::report {

// What the sections show of a run.
struct RunView {
  std::string db;
  std::string state;
  std::optional<nlohmann::json> config;
  std::optional<nlohmann::json> progress;
  std::optional<nlohmann::json> broker;
  std::vector<TestRecord> tests;
  std::vector<InducedConstraint> constraints;
  std::vector<WeightsRecord> weights;  // dynamic Nash weights as they came into force
  int64_t jobs_done = 0, jobs_queued = 0, jobs_failed = 0;
  // The results per opponent of each test, in the order of `tests`.
  std::vector<TestBreakdown> breakdowns;
  // The fitness model of the run's stored games, or why there is none.
  std::optional<RunModel> model;
  std::string no_model;
};

// The pages' style sheet (CSS).
std::string_view StyleSheet();

// The value at a path of object keys, or nullptr if any step is missing: a stored config
// comes from some dca version and the page must show what is there.
const nlohmann::json* Find(const std::optional<nlohmann::json>& root,
                           std::initializer_list<const char*> path);
// A config value as the page prints it: text as is, numbers as JSON writes them, arrays
// space-separated (design points), booleans as yes/no. Not escaped.
std::string Plain(const nlohmann::json* value);
// Plain, with game counts grouped as the tables print them ("16 000"); seeds and other
// identifiers stay as they were written.
std::string Count(const nlohmann::json* value);

// The link of a test's number in the tests table ("" for none).
using TestLink = std::function<std::string(int test)>;

std::string ConfigSection(const RunView& run);  // id "config"
std::string PlotSection(const RunView& run);    // id "plot"
std::string TestsSection(const RunView& run,    // id "tests"
                         const TestLink& link = {});
std::string OpponentsSection(const RunView& run);  // id "per-opponent"
// id "model": a heat map of the model's element x rank effects, its best design point, and
// each test's measured mean beside the model's prediction of it.
std::string ModelSection(const RunView& run);
// id "constraints": `graph` is ConstraintDot(run) laid out (LayOutConstraints).
std::string ConstraintsSection(const RunView& run, const GraphvizSvg& graph);

// The constraint partial order as DOT, and its layout with the pages' look.
std::string ConstraintDot(const RunView& run);
GraphvizSvg LayOutConstraints(std::string_view dot, std::string_view dot_program,
                              std::chrono::milliseconds timeout);

}  // namespace dca::report
