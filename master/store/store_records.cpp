// What the search keeps in the store: its tests and induced constraints (master/search/records.h),
// and the run's event log.
#include "master/store/run_store.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "master/store/store_support.h"

namespace dca {

namespace {

using sqlite::Statement;
using sqlite::Transaction;
using store::ParseAssignment;
using store::PutMeta;
using store::Touch;

void RejectNaN(const std::filesystem::path& path, const std::string& what, double value) {
  if (std::isnan(value)) {
    sqlite::Throw(path, what + " is NaN, which SQLite cannot store");
  }
}

// Version 1 of the schema had no `stopped`: its tests all played their full game count.
std::string SelectTests(int schema_version) {
  return std::string(
             "SELECT test, phase, assignment, games, goal_diff, std_error, points, "
             "temperature, acceptance, mark, note, ") +
         (schema_version >= 2 ? "stopped" : "''") + " FROM tests";
}

TestRecord ReadTest(const std::filesystem::path& path, const Statement& row) {
  TestRecord test;
  test.index = static_cast<int>(row.Int(0));
  test.phase = static_cast<int>(row.Int(1));
  test.design = ParseAssignment(path, test.index, row.Text(2));
  test.fitness.games = row.Int(3);
  test.fitness.goal_diff = row.Real(4);
  test.fitness.std_error = row.Real(5);
  test.fitness.points = row.Real(6);
  test.temperature = row.OptionalReal(7);
  test.acceptance = row.OptionalReal(8);
  test.mark = row.Text(9);
  test.note = row.Text(10);
  test.stopped = row.Text(11);
  return test;
}

// The fields in which two records of the same test differ, for the conflict message.
std::string DifferingFields(const TestRecord& a, const TestRecord& b) {
  std::string fields;
  auto check = [&fields](bool same, const char* name) {
    if (!same) {
      fields += fields.empty() ? "" : ", ";
      fields += name;
    }
  };
  check(a.phase == b.phase, "phase");
  check(a.design == b.design, "assignment");
  check(a.fitness.games == b.fitness.games, "games");
  check(a.fitness.goal_diff == b.fitness.goal_diff, "goal_diff");
  check(a.fitness.std_error == b.fitness.std_error, "std_error");
  check(a.fitness.points == b.fitness.points, "points");
  check(a.temperature == b.temperature, "temperature");
  check(a.acceptance == b.acceptance, "acceptance");
  check(a.mark == b.mark, "mark");
  check(a.note == b.note, "note");
  check(a.stopped == b.stopped, "stopped");
  return fields;
}

}  // namespace

void RunStore::SaveTest(const TestRecord& test) {
  RequireWritable("save a test");
  Transaction transaction(*db_);
  WriteTest(test);
  transaction.Commit();
}

void RunStore::WriteTest(const TestRecord& test) {
  const std::string name = "test " + std::to_string(test.index);
  RejectNaN(path_, name + " goal_diff", test.fitness.goal_diff);
  RejectNaN(path_, name + " std_error", test.fitness.std_error);
  RejectNaN(path_, name + " points", test.fitness.points);
  RejectNaN(path_, name + " temperature", test.temperature.value_or(0.0));
  RejectNaN(path_, name + " acceptance", test.acceptance.value_or(0.0));
  {
    Statement select(*db_, (SelectTests(schema_version_) + " WHERE test = ?1").c_str());
    select.Bind(1, test.index);
    if (select.Step()) {
      const TestRecord stored = ReadTest(path_, select);
      const std::string differing = DifferingFields(stored, test);
      if (differing.empty()) {
        return;  // a replayed test: already stored as it is
      }
      const bool staged = !stored.stopped.empty() || !test.stopped.empty();
      const bool same_test =
          stored.phase == test.phase && stored.design == test.design && stored.note == test.note;
      if (!staged || !same_test) {
        sqlite::Throw(path_, name + " is stored already with a different " + differing);
      }
      if (test.fitness.games < stored.fitness.games) {
        return;  // a resumed search replaying an earlier stage of it
      }
    }
  }
  // A later stage of a staged test replaces its row (REPLACE keeps the primary key).
  Statement insert(*db_,
                   "INSERT OR REPLACE INTO tests(test, phase, assignment, games, goal_diff, "
                   "std_error, points, temperature, acceptance, mark, note, recorded_at, stopped) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)");
  const std::string now = db_->Now();
  insert.Bind(1, test.index)
      .Bind(2, test.phase)
      .Bind(3, test.design.ToString())
      .Bind(4, test.fitness.games)
      .Bind(5, test.fitness.goal_diff)
      .Bind(6, test.fitness.std_error)
      .Bind(7, test.fitness.points)
      .Bind(8, test.temperature)
      .Bind(9, test.acceptance)
      .Bind(10, test.mark)
      .Bind(11, test.note)
      .Bind(12, now)
      .Bind(13, test.stopped)
      .Run();
  PutMeta(*db_, "updated_at", now);
}

void RunStore::SaveConstraint(const InducedConstraint& constraint) {
  RequireWritable("save a constraint");
  RejectNaN(path_, "constraint difference", constraint.difference);
  RejectNaN(path_, "constraint threshold", constraint.threshold);
  Transaction transaction(*db_);
  Statement insert(*db_,
                   "INSERT INTO constraints(before, after, test_better, test_worse, difference, "
                   "threshold, added) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  insert.Bind(1, constraint.constraint.before)
      .Bind(2, constraint.constraint.after)
      .Bind(3, constraint.test_better)
      .Bind(4, constraint.test_worse)
      .Bind(5, constraint.difference)
      .Bind(6, constraint.threshold)
      .Bind(7, constraint.added ? 1 : 0)
      .Run();
  Touch(*db_);
  transaction.Commit();
}

void RunStore::LogEvent(std::string_view level, std::string_view message) {
  RequireWritable("log an event");
  Transaction transaction(*db_);
  Statement insert(*db_, "INSERT INTO events(at, level, message) VALUES (?1, ?2, ?3)");
  insert.Bind(1, db_->Now()).Bind(2, level).Bind(3, message).Run();
  transaction.Commit();
}

std::vector<TestRecord> RunStore::LoadTests() const {
  Statement select(*db_, (SelectTests(schema_version_) + " ORDER BY test").c_str());
  std::vector<TestRecord> tests;
  while (select.Step()) {
    tests.push_back(ReadTest(path_, select));
  }
  return tests;
}

std::vector<InducedConstraint> RunStore::LoadConstraints() const {
  Statement select(*db_,
                   "SELECT before, after, test_better, test_worse, difference, threshold, added "
                   "FROM constraints ORDER BY id");
  std::vector<InducedConstraint> constraints;
  while (select.Step()) {
    InducedConstraint constraint;
    constraint.constraint.before = static_cast<Element>(select.Int(0));
    constraint.constraint.after = static_cast<Element>(select.Int(1));
    constraint.test_better = static_cast<int>(select.Int(2));
    constraint.test_worse = static_cast<int>(select.Int(3));
    constraint.difference = select.Real(4);
    constraint.threshold = select.Real(5);
    constraint.added = select.Int(6) != 0;
    constraints.push_back(constraint);
  }
  return constraints;
}

std::vector<StoredEvent> RunStore::LoadEvents() const {
  Statement select(*db_, "SELECT id, at, level, message FROM events ORDER BY id");
  std::vector<StoredEvent> events;
  while (select.Step()) {
    events.push_back({select.Int(0), select.Text(1), select.Text(2), select.Text(3)});
  }
  return events;
}

namespace {

nlohmann::json WeightsJson(const WeightsRecord& w) {
  return {{"number", w.number},
          {"best", w.best},
          {"phase", w.phase},
          {"from_test", w.from_test},
          {"weights", w.weights},
          {"team_share", w.team_share},
          {"team_dominates", w.team_dominates}};
}

}  // namespace

void RunStore::SaveWeights(const WeightsRecord& weights, const std::vector<TestRecord>& rescored) {
  RequireWritable("save weights");
  Transaction transaction(*db_);
  nlohmann::json history = Info("weights").value_or(nlohmann::json::array());
  const size_t number = static_cast<size_t>(weights.number);
  if (!history.is_array() || number > history.size()) {
    throw std::logic_error("RunStore::SaveWeights: weights " + std::to_string(weights.number) +
                           " before weights " + std::to_string(history.size()));
  }
  if (number == history.size()) {
    history.push_back(WeightsJson(weights));
  } else {
    history[number] = WeightsJson(weights);
  }
  WriteInfo("weights", history);
  for (const TestRecord& test : rescored) {
    WriteTest(test);
  }
  transaction.Commit();
}

std::vector<WeightsRecord> RunStore::LoadWeights() const {
  std::vector<WeightsRecord> out;
  const std::optional<nlohmann::json> history = Info("weights");
  if (!history || !history->is_array()) {
    return out;
  }
  for (const nlohmann::json& item : *history) {
    WeightsRecord w;
    w.number = item.at("number").get<int>();
    w.best = item.at("best").get<int>();
    w.phase = item.at("phase").get<int>();
    w.from_test = item.at("from_test").get<int>();
    w.weights = item.at("weights").get<std::vector<double>>();
    w.team_share = item.at("team_share").get<double>();
    w.team_dominates = item.at("team_dominates").get<bool>();
    out.push_back(std::move(w));
  }
  return out;
}

}  // namespace dca
