// LoadConfig and ParseConfig: the config as a whole, parsed section by section in the order the
// sections depend on each other (the sections' parsers: common/config_sections.h).
#include "common/config.h"

#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca {

using config_parsing::CheckGoalLines;
using config_parsing::EffectiveJson;
using config_parsing::Fail;
using config_parsing::IndexPath;
using config_parsing::KeyPath;
using config_parsing::ParseDesign;
using config_parsing::ParseEvaluate;
using config_parsing::ParseEvaluation;
using config_parsing::ParseFitness;
using config_parsing::ParseLogging;
using config_parsing::ParseOpponents;
using config_parsing::ParseProcess;
using config_parsing::ParseRcss;
using config_parsing::ParseRun;
using config_parsing::ParseSearch;
using config_parsing::ParseStore;
using config_parsing::ParseSurrogate;
using config_parsing::ParseTournament;
using config_parsing::ParseTransport;
using config_parsing::Section;

namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Duplicate keys

// nlohmann keeps the last of two equal keys without a word. A config that says "games" twice
// is almost certainly a mistake, so LoadConfig rejects it and names where it happened. The
// parser reports events in document order; the stack mirrors the nesting to build the path.
class DuplicateKeyCheck {
 public:
  void OnEvent(json::parse_event_t event, const json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start: {
        Frame frame;
        frame.path = NextValuePath();
        frame.is_array = event == json::parse_event_t::array_start;
        frames_.push_back(std::move(frame));
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames_.pop_back();
        break;
      case json::parse_event_t::key:
        OnKey(parsed.get<std::string>());
        break;
      case json::parse_event_t::value:
        NextValuePath();
        break;
    }
  }

 private:
  struct Frame {
    std::string path;
    bool is_array = false;
    size_t next_index = 0;
    std::string key;
    std::set<std::string> keys;
  };

  // The path of the value that starts now; advances the enclosing array's index.
  std::string NextValuePath() {
    if (frames_.empty()) {
      return "";
    }
    Frame& parent = frames_.back();
    return parent.is_array ? IndexPath(parent.path, parent.next_index++)
                           : KeyPath(parent.path, parent.key);
  }

  void OnKey(const std::string& key) {
    Frame& object = frames_.back();
    if (!object.keys.insert(key).second) {
      Fail(KeyPath(object.path, key), "duplicate key; each key may appear only once per object");
    }
    object.key = key;
  }

  std::vector<Frame> frames_;
};

}  // namespace

std::vector<double> Config::OpponentWeights() const {
  std::vector<double> weights;
  for (const OpponentConfig& o : opponents) {
    weights.push_back(o.weight);
  }
  return weights;
}

Config ParseConfig(const nlohmann::json& document, const std::filesystem::path& base_dir) {
  const Section root(
      document, "",
      {"run", "design", "opponents", "evaluation", "surrogate", "rcss", "process", "fitness",
       "search", "transport", "store", "logging", "evaluate", "tournament"});
  const json empty = json::object();
  const json* surrogate = root.Find("surrogate");
  const json* search = root.Find("search");
  const json* transport = root.Find("transport");
  const json* logging = root.Find("logging");
  const json* store = root.Find("store");

  // Order matters: opponents and the surrogate depend on the kind, the surrogate and the
  // search on the elements.
  Config config;
  ParseRun(root.Get("run", "an object {\"name\": ...}"), &config);
  ParseDesign(root.Get("design", "an object {\"initial\": [...]}"), &config);
  const std::string table = ParseEvaluation(
      root.Get("evaluation",
               "an object {\"kind\": \"surrogate\", \"table\", \"rcss\" or \"process\"}"),
      base_dir, &config);
  ParseOpponents(root.Get("opponents", "a non-empty array of opponents"), &config);
  config.surrogate = ParseSurrogate(surrogate ? *surrogate : empty, config);
  if (config.evaluation_kind == "surrogate") {
    CheckGoalLines(config);
  }
  const json* rcss = root.Find("rcss");
  if (config.evaluation_kind == "rcss") {
    if (rcss == nullptr) {
      Fail("rcss",
           "missing; expected an object {\"server\", \"team\", \"opponents\"} "
           "(required when evaluation.kind is \"rcss\")");
    }
    config.rcss = ParseRcss(*rcss, config);
  } else if (rcss != nullptr) {
    Fail("rcss", "only allowed when evaluation.kind is \"rcss\"");
  }
  const json* process = root.Find("process");
  if (config.evaluation_kind == "process") {
    if (process == nullptr) {
      Fail("process",
           "missing; expected an object {\"command\": [\"program\", \"argument\", ...]} "
           "(required when evaluation.kind is \"process\")");
    }
    config.process = ParseProcess(*process);
  } else if (process != nullptr) {
    Fail("process", "only allowed when evaluation.kind is \"process\"");
  }
  ParseSearch(search ? *search : empty, &config);
  const json* fitness = root.Find("fitness");
  config.fitness = ParseFitness(fitness ? *fitness : empty, base_dir, config);
  config.transport = ParseTransport(transport ? *transport : empty);
  config.store = ParseStore(store ? *store : empty);
  config.log_level = ParseLogging(logging ? *logging : empty);
  if (const json* evaluate = root.Find("evaluate")) {
    config.evaluate = ParseEvaluate(*evaluate, config);
  }
  if (const json* tournament = root.Find("tournament")) {
    config.tournament = ParseTournament(*tournament);
    CheckTournament(config);
  }
  config.effective = EffectiveJson(config, table);
  return config;
}

Config LoadConfig(const std::filesystem::path& file) {
  std::error_code error;
  if (std::filesystem::is_directory(file, error)) {
    Fail(file.string(), "cannot read the config file: it is a directory");
  }
  std::ifstream in(file, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) {
    Fail(file.string(), "cannot read the config file (missing or not readable)");
  }

  DuplicateKeyCheck duplicates;
  json document;
  try {
    document = json::parse(text, [&duplicates](int, json::parse_event_t event, json& parsed) {
      duplicates.OnEvent(event, parsed);
      return true;
    });
  } catch (const json::parse_error& e) {
    Fail("(file)", "invalid JSON in " + file.string() + " at byte " + std::to_string(e.byte) +
                       ": " + e.what());
  }
  return ParseConfig(document, file.parent_path());
}

}  // namespace dca
