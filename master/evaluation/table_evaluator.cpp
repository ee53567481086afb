#include "master/evaluation/table_evaluator.h"

#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace dca {

namespace {

void ReadEntries(const nlohmann::json& tests, const std::string& where,
                 std::map<std::vector<Element>, std::vector<Fitness>>& entries) {
  if (!tests.is_array()) {
    throw std::runtime_error(where + ": expected an array of tests");
  }
  for (size_t i = 0; i < tests.size(); ++i) {
    const nlohmann::json& t = tests[i];
    const std::string path = where + "[" + std::to_string(i) + "]";
    try {
      Fitness f;
      f.goal_diff = t.at("goal_diff").get<double>();
      f.std_error = t.at("std_error").get<double>();
      f.games = t.at("games").get<int64_t>();
      f.points = t.value("points", 0.0);
      entries[t.at("assignment").get<std::vector<Element>>()].push_back(f);
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(path + ": " + e.what());
    }
  }
}

}  // namespace

TableEvaluator::TableEvaluator(const std::filesystem::path& file) : file_(file) {
  std::ifstream in(file);
  if (!in) {
    throw std::runtime_error("table " + file.string() + ": cannot be read");
  }
  nlohmann::json document;
  try {
    document = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error("table " + file.string() + ": " + e.what());
  }
  const std::string name = "table " + file.string();
  if (document.contains("tests")) {
    ReadEntries(document["tests"], name + ": tests", entries_);
  }
  for (const char* phase : {"phase1", "phase2"}) {
    if (document.contains(phase) && document[phase].contains("tests")) {
      ReadEntries(document[phase]["tests"], name + ": " + phase + ".tests", entries_);
    }
  }
  if (entries_.empty()) {
    throw std::runtime_error(name + ": no tests (expected \"tests\" or \"phase1.tests\")");
  }
}

Evaluation TableEvaluator::Evaluate(const EvaluationRequest& request) {
  auto it = entries_.find(request.design.order());
  if (it == entries_.end()) {
    throw std::runtime_error("table " + file_.string() + " has no result for design point " +
                             request.design.ToString() + " (test " + std::to_string(request.test) +
                             ")");
  }
  const Fitness* nearest = &it->second.front();
  for (const Fitness& f : it->second) {
    if (std::llabs(f.games - request.games) < std::llabs(nearest->games - request.games)) {
      nearest = &f;
    }
  }
  return {*nearest, {}, {}, {}};
}

}  // namespace dca
