// Text renderings of a run's records for the query commands: aligned tables for people, CSV
// and JSON for programs, Markdown in the shape of the paper's tables, Graphviz DOT for the
// constraint partial order. Pure functions; the caller prints.
#pragma once

#include <string>

#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "master/search/records.h"

namespace dca {

enum class Format { kTable, kCsv, kJson, kMarkdown, kDot };

// The name users type after --format: "table", "csv", "json", "markdown", "dot".
std::string_view FormatName(Format format);

// Parses a --format value. Throws std::invalid_argument("--format: expected one of table,
// csv, json, got 'x'") unless `text` names one of `allowed`.
Format ParseFormat(std::string_view text, const std::vector<Format>& allowed);

// The formats each function below accepts, in the order to list them in --help.
std::vector<Format> TestFormats();        // table, csv, json, markdown
std::vector<Format> ConstraintFormats();  // table, csv, json, markdown, dot

// One line (or object, or row) per test, in the given order.
//   table     aligned columns; goal_diff, std_error and P with 5 decimals, T with 2, points
//             with 3; absent T and P are blank
//   csv       test,phase,assignment,games,goal_diff,std_error,points,temperature,acceptance,
//             mark,note,stopped with numbers in shortest round-trip form and absent values
//             empty
//   json      an array of objects with the csv keys, assignment as an array of elements, null
//             for absent values, numbers exact
//   markdown  | Test | Assignment | Goal diff. | Std. error | Games | T | P | Mark |
// The table and markdown add a `stopped` column when any test was played in stages. With the
// history of dynamic Nash weights, every format adds `weights`: the number of the weights each
// test was decided under (its fitness is under the latest). Throws std::invalid_argument for
// kDot.
std::string FormatTests(const std::vector<TestRecord>& tests, Format format,
                        const std::vector<WeightsRecord>& weights = {});

// The number of the weights test `test` was published, and so decided, under: the latest whose
// from_test is at most `test`; -1 without weights.
int WeightsOfTest(const std::vector<WeightsRecord>& weights, int test);
// "A 0.3333, B 0.5000": each opponent's weight, for a person.
std::string WeightsText(const std::vector<std::string>& opponents,
                        const std::vector<double>& weights);
// One line per weights of the history: "weights 2  from test 7 (phase 1, team share 0.214): A
// 0.3333, B ...", for the tests table's caption and the report.
std::vector<std::string> WeightsLines(const std::vector<WeightsRecord>& weights,
                                      const std::vector<std::string>& opponents);
// The weights of each phase, for `status`: "phase 1: weights 0-4, the last A 0.3333, ...", one
// entry per phase that brought weights into force.
std::vector<std::string> WeightsByPhase(const std::vector<WeightsRecord>& weights,
                                        const std::vector<std::string>& opponents);

// How the run's tests were played, from its effective config, for a person reading a table:
// "games per test: fixed, as in the paper; common random numbers: on", or the sequential
// test's parameters instead of "fixed".
std::string TestsCaption(const nlohmann::json& effective);

// Induced constraints, rho(before) < rho(after).
//   table     every record, with whether it was added to the set
//   json      every record, all fields
//   csv       before,after,test_a,test_b,difference,threshold of the added ones, where test_a
//             is the better test and test_b the worse
//   markdown  the added ones in the paper's notation, rho(10) < rho(11)
//   dot       the partial order of the added ones as a digraph, i -> j for rho(i) < rho(j),
//             transitively reduced; edges on a cycle (contradicting constraints) drawn red
std::string FormatConstraints(const std::vector<InducedConstraint>& constraints, Format format);

}  // namespace dca
