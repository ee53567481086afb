#include "master/query/formats.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "master/query/matches.h"
#include "master/query/text.h"

namespace dca {
namespace {

// Tests 0 and 3 of the paper's Table 1 and test 39 of its Table 3, with made-up points.
std::vector<TestRecord> FixtureTests() {
  std::vector<TestRecord> tests(3);
  tests[0].index = 0;
  tests[0].phase = 1;
  tests[0].design = DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8});
  tests[0].fitness = {-4.17144, 0.04529, 0.25, 2000};
  tests[0].note = "initial";

  tests[1].index = 3;
  tests[1].phase = 1;
  tests[1].design = DesignPoint({2, 3, 10, 11, 9, 6, 4, 5, 7, 8});
  tests[1].fitness = {-3.89289, 0.061798, 0.3, 1000};
  tests[1].mark = "*";
  tests[1].note = "insert 11 at rank 4";

  tests[2].index = 39;
  tests[2].phase = 2;
  tests[2].design = DesignPoint({2, 5, 3, 4, 7, 8, 6, 10, 11, 9});
  tests[2].fitness = {-3.05799, 0.013767, 0.4125, 16000};
  tests[2].temperature = 0.07;
  tests[2].acceptance = 0.90833;
  tests[2].mark = "a";
  tests[2].note = "annealing, \"neutral\" move";
  return tests;
}

// The first two constraints of the paper's Table 1, a duplicate, and one implied by them.
std::vector<InducedConstraint> FixtureConstraints() {
  return {{{10, 11}, 3, 2, 0.14811, 0.061798, true},
          {{11, 9}, 3, 4, 0.17639, 0.061798, true},
          {{11, 9}, 3, 4, 0.17639, 0.061798, false},
          {{10, 9}, 12, 13, 0.2, 0.1, true}};
}

InducedConstraint Edge(Element before, Element after) {
  return {{before, after}, 1, 2, 1.0, 0.5, true};
}

TEST(FormatTestsTest, Table) {
  EXPECT_EQ(FormatTests(FixtureTests(), Format::kTable),
            "test  phase  assignment             games  goal_diff  std_error  points     T"
            "        P  mark  note\n"
            "   0      1  11 2 3 10 9 6 4 5 7 8   2000   -4.17144    0.04529   0.250      "
            "                 initial\n"
            "   3      1  2 3 10 11 9 6 4 5 7 8   1000   -3.89289    0.06180   0.300      "
            "           *     insert 11 at rank 4\n"
            "  39      2  2 5 3 4 7 8 6 10 11 9  16000   -3.05799    0.01377   0.412  0.07"
            "  0.90833  a     annealing, \"neutral\" move\n");
}

TEST(FormatTestsTest, TableOfNoTestsIsTheHeader) {
  EXPECT_EQ(FormatTests({}, Format::kTable),
            "test  phase  assignment  games  goal_diff  std_error  points  T  P  mark  note\n");
}

TEST(FormatTestsTest, Csv) {
  EXPECT_EQ(FormatTests(FixtureTests(), Format::kCsv),
            "test,phase,assignment,games,goal_diff,std_error,points,temperature,acceptance,mark,"
            "note,stopped\n"
            "0,1,11 2 3 10 9 6 4 5 7 8,2000,-4.17144,0.04529,0.25,,,,initial,\n"
            "3,1,2 3 10 11 9 6 4 5 7 8,1000,-3.89289,0.061798,0.3,,,*,insert 11 at rank 4,\n"
            "39,2,2 5 3 4 7 8 6 10 11 9,16000,-3.05799,0.013767,0.4125,0.07,0.90833,a,"
            "\"annealing, \"\"neutral\"\" move\",\n");
}

// The CSV without its header line.
std::string CsvRows(const std::vector<TestRecord>& tests) {
  const std::string csv = FormatTests(tests, Format::kCsv);
  return csv.substr(csv.find('\n') + 1);
}

TEST(FormatTestsTest, CsvQuotesOnlyWhereNeeded) {
  std::vector<TestRecord> tests = FixtureTests();
  tests.resize(1);
  tests[0].note = "two\nlines";
  EXPECT_EQ(CsvRows(tests),
            "0,1,11 2 3 10 9 6 4 5 7 8,2000,-4.17144,0.04529,0.25,,,,\"two\nlines\",\n");
  tests[0].note = "say \"hi\"";
  EXPECT_EQ(CsvRows(tests),
            "0,1,11 2 3 10 9 6 4 5 7 8,2000,-4.17144,0.04529,0.25,,,,\"say \"\"hi\"\"\",\n");
}

TEST(FormatTestsTest, CsvNumbersRoundTrip) {
  std::vector<TestRecord> tests = FixtureTests();
  tests.resize(1);
  tests[0].fitness.goal_diff = 0.1 + 0.2;  // 0.30000000000000004
  tests[0].fitness.std_error = 1e-300;
  const std::string csv = FormatTests(tests, Format::kCsv);
  EXPECT_NE(csv.find(",0.30000000000000004,1e-300,"), std::string::npos) << csv;
}

TEST(FormatTestsTest, Json) {
  EXPECT_EQ(
      FormatTests(FixtureTests(), Format::kJson),
      "[\n"
      "  {\"test\":0,\"phase\":1,\"assignment\":[11,2,3,10,9,6,4,5,7,8],\"games\":2000,"
      "\"goal_diff\":-4.17144,\"std_error\":0.04529,\"points\":0.25,\"temperature\":null,"
      "\"acceptance\":null,\"mark\":\"\",\"note\":\"initial\",\"stopped\":\"\"},\n"
      "  {\"test\":3,\"phase\":1,\"assignment\":[2,3,10,11,9,6,4,5,7,8],\"games\":1000,"
      "\"goal_diff\":-3.89289,\"std_error\":0.061798,\"points\":0.3,\"temperature\":null,"
      "\"acceptance\":null,\"mark\":\"*\",\"note\":\"insert 11 at rank 4\",\"stopped\":\"\"},\n"
      "  {\"test\":39,\"phase\":2,\"assignment\":[2,5,3,4,7,8,6,10,11,9],\"games\":16000,"
      "\"goal_diff\":-3.05799,\"std_error\":0.013767,\"points\":0.4125,\"temperature\":0.07,"
      "\"acceptance\":0.90833,\"mark\":\"a\",\"note\":\"annealing, \\\"neutral\\\" "
      "move\",\"stopped\":\"\"}\n"
      "]\n");
  EXPECT_EQ(FormatTests({}, Format::kJson), "[]\n");
}

TEST(FormatTestsTest, JsonNumbersRoundTripBitExact) {
  std::vector<TestRecord> tests = FixtureTests();
  tests.resize(1);
  tests[0].fitness.goal_diff = 0.1 + 0.2;
  tests[0].fitness.std_error = 5e-324;  // the smallest subnormal
  const nlohmann::json parsed = nlohmann::json::parse(FormatTests(tests, Format::kJson));
  const double goal_diff = parsed[0]["goal_diff"].get<double>();
  const double std_error = parsed[0]["std_error"].get<double>();
  EXPECT_EQ(std::memcmp(&goal_diff, &tests[0].fitness.goal_diff, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&std_error, &tests[0].fitness.std_error, sizeof(double)), 0);
}

TEST(FormatTestsTest, Markdown) {
  EXPECT_EQ(FormatTests(FixtureTests(), Format::kMarkdown),
            "| Test | Assignment | Goal diff. | Std. error | Games | T | P | Mark |\n"
            "|---:|:---|---:|---:|---:|---:|---:|:---:|\n"
            "| 0 | 11 2 3 10 9 6 4 5 7 8 | -4.17144 | 0.04529 | 2000 |  |  |  |\n"
            "| 3 | 2 3 10 11 9 6 4 5 7 8 | -3.89289 | 0.06180 | 1000 |  |  | * |\n"
            "| 39 | 2 5 3 4 7 8 6 10 11 9 | -3.05799 | 0.01377 | 16000 | 0.07 | 0.90833 | a |\n");
}

TEST(FormatTestsTest, DotIsNotATestFormat) {
  EXPECT_THROW(FormatTests(FixtureTests(), Format::kDot), std::invalid_argument);
}

TEST(FormatConstraintsTest, Table) {
  EXPECT_EQ(FormatConstraints(FixtureConstraints(), Format::kTable),
            "#  constraint         better  worse  difference  threshold  added\n"
            "1  rho(10) < rho(11)       3      2     0.14811    0.06180  yes\n"
            "2  rho(11) < rho(9)        3      4     0.17639    0.06180  yes\n"
            "3  rho(11) < rho(9)        3      4     0.17639    0.06180  no\n"
            "4  rho(10) < rho(9)       12     13     0.20000    0.10000  yes\n");
}

TEST(FormatConstraintsTest, CsvHasTheAddedOnes) {
  EXPECT_EQ(FormatConstraints(FixtureConstraints(), Format::kCsv),
            "before,after,test_a,test_b,difference,threshold\n"
            "10,11,3,2,0.14811,0.061798\n"
            "11,9,3,4,0.17639,0.061798\n"
            "10,9,12,13,0.2,0.1\n");
}

TEST(FormatConstraintsTest, Json) {
  EXPECT_EQ(FormatConstraints(FixtureConstraints(), Format::kJson),
            "[\n"
            "  {\"before\":10,\"after\":11,\"test_better\":3,\"test_worse\":2,"
            "\"difference\":0.14811,\"threshold\":0.061798,\"added\":true},\n"
            "  {\"before\":11,\"after\":9,\"test_better\":3,\"test_worse\":4,"
            "\"difference\":0.17639,\"threshold\":0.061798,\"added\":true},\n"
            "  {\"before\":11,\"after\":9,\"test_better\":3,\"test_worse\":4,"
            "\"difference\":0.17639,\"threshold\":0.061798,\"added\":false},\n"
            "  {\"before\":10,\"after\":9,\"test_better\":12,\"test_worse\":13,"
            "\"difference\":0.2,\"threshold\":0.1,\"added\":true}\n"
            "]\n");
}

TEST(FormatConstraintsTest, Markdown) {
  EXPECT_EQ(FormatConstraints(FixtureConstraints(), Format::kMarkdown),
            "| # | Induced constraint | Better test | Worse test | Difference | Threshold |\n"
            "|---:|:---|---:|---:|---:|---:|\n"
            "| 1 | rho(10) < rho(11) | 3 | 2 | 0.14811 | 0.06180 |\n"
            "| 2 | rho(11) < rho(9) | 3 | 4 | 0.17639 | 0.06180 |\n"
            "| 3 | rho(10) < rho(9) | 12 | 13 | 0.20000 | 0.10000 |\n");
}

TEST(FormatConstraintsTest, DotIsTransitivelyReducedWithSortedNodes) {
  // 10 -> 9 follows from 10 -> 11 -> 9 and is dropped.
  EXPECT_EQ(FormatConstraints(FixtureConstraints(), Format::kDot),
            "digraph constraints {\n"
            "  // i -> j: rho(i) < rho(j), i gets the better player type\n"
            "  node [shape=circle];\n"
            "  9;\n"
            "  10;\n"
            "  11;\n"
            "  10 -> 11;\n"
            "  11 -> 9;\n"
            "}\n");
}

TEST(FormatConstraintsTest, DotDropsTheShortcutOfAChain) {
  const std::string expected =
      "digraph constraints {\n"
      "  // i -> j: rho(i) < rho(j), i gets the better player type\n"
      "  node [shape=circle];\n"
      "  1;\n"
      "  2;\n"
      "  3;\n"
      "  1 -> 2;\n"
      "  2 -> 3;\n"
      "}\n";
  // Whatever order the constraints came in.
  EXPECT_EQ(FormatConstraints({Edge(1, 2), Edge(2, 3), Edge(1, 3)}, Format::kDot), expected);
  EXPECT_EQ(FormatConstraints({Edge(1, 3), Edge(2, 3), Edge(1, 2)}, Format::kDot), expected);
}

TEST(FormatConstraintsTest, DotKeepsADiamondAndDropsLongShortcuts) {
  // 1 -> {2, 3} -> 4 -> 5; 1 -> 4 and 1 -> 5 and 2 -> 5 are implied.
  EXPECT_EQ(FormatConstraints({Edge(1, 5), Edge(2, 4), Edge(1, 4), Edge(3, 4), Edge(1, 2),
                               Edge(4, 5), Edge(2, 5), Edge(1, 3)},
                              Format::kDot),
            "digraph constraints {\n"
            "  // i -> j: rho(i) < rho(j), i gets the better player type\n"
            "  node [shape=circle];\n"
            "  1;\n"
            "  2;\n"
            "  3;\n"
            "  4;\n"
            "  5;\n"
            "  1 -> 2;\n"
            "  1 -> 3;\n"
            "  2 -> 4;\n"
            "  3 -> 4;\n"
            "  4 -> 5;\n"
            "}\n");
}

TEST(FormatConstraintsTest, DotMarksContradictingConstraintsRed) {
  InducedConstraint not_added = Edge(4, 1);
  not_added.added = false;
  EXPECT_EQ(
      FormatConstraints({Edge(1, 2), Edge(2, 3), Edge(3, 1), Edge(3, 4), not_added}, Format::kDot),
      "digraph constraints {\n"
      "  // i -> j: rho(i) < rho(j), i gets the better player type\n"
      "  node [shape=circle];\n"
      "  1;\n"
      "  2;\n"
      "  3;\n"
      "  4;\n"
      "  1 -> 2 [color=red];\n"
      "  2 -> 3 [color=red];\n"
      "  3 -> 1 [color=red];\n"
      "  3 -> 4;\n"
      "}\n");
}

TEST(FormatConstraintsTest, DotOfNoConstraints) {
  EXPECT_EQ(FormatConstraints({}, Format::kDot),
            "digraph constraints {\n"
            "  // i -> j: rho(i) < rho(j), i gets the better player type\n"
            "  node [shape=circle];\n"
            "}\n");
}

TEST(ParseFormatTest, AcceptsTheAllowedNames) {
  EXPECT_EQ(ParseFormat("table", TestFormats()), Format::kTable);
  EXPECT_EQ(ParseFormat("csv", TestFormats()), Format::kCsv);
  EXPECT_EQ(ParseFormat("json", TestFormats()), Format::kJson);
  EXPECT_EQ(ParseFormat("markdown", TestFormats()), Format::kMarkdown);
  EXPECT_EQ(ParseFormat("dot", ConstraintFormats()), Format::kDot);
  for (Format format : ConstraintFormats()) {
    EXPECT_EQ(ParseFormat(FormatName(format), ConstraintFormats()), format);
  }
}

std::string ParseFormatError(std::string_view text, const std::vector<Format>& allowed) {
  try {
    ParseFormat(text, allowed);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(ParseFormatTest, NamesTheChoicesWhenWrong) {
  EXPECT_EQ(ParseFormatError("xml", TestFormats()),
            "--format: expected one of table, csv, json, markdown, got 'xml'");
  // A real format that this command does not offer.
  EXPECT_EQ(ParseFormatError("dot", TestFormats()),
            "--format: expected one of table, csv, json, markdown, got 'dot'");
  EXPECT_EQ(ParseFormatError("CSV", {Format::kCsv, Format::kJson}),
            "--format: expected one of csv, json, got 'CSV'");
  EXPECT_EQ(ParseFormatError("", {Format::kTable}), "--format: expected one of table, got ''");
}

TEST(TextTest, HumanDurations) {
  using Seconds = std::chrono::duration<double>;
  EXPECT_EQ(HumanDuration(Seconds(0.4)), "0s");
  EXPECT_EQ(HumanDuration(Seconds(-5)), "0s");
  EXPECT_EQ(HumanDuration(Seconds(45)), "45s");
  EXPECT_EQ(HumanDuration(Seconds(59.7)), "1m 00s");
  EXPECT_EQ(HumanDuration(Seconds(725)), "12m 05s");
  EXPECT_EQ(HumanDuration(Seconds(3 * 3600 + 7 * 60 + 20)), "3h 07m");
  EXPECT_EQ(HumanDuration(Seconds(2 * 86400 + 4 * 3600)), "2d 04h");
}

TEST(TextTest, AlignedColumnsMeasureFirstThenWrite) {
  AlignedColumns table({{"name", false}, {"n", true}, {"note", false}});
  table.Measure({"alpha", "1", ""});
  table.Measure({"b", "12345", "x"});
  EXPECT_EQ(table.Header(), "name       n  note\n");
  EXPECT_EQ(table.Line({"alpha", "1", ""}), "alpha      1\n");  // no trailing blanks
  EXPECT_EQ(table.Line({"b", "12345", "x"}), "b      12345  x\n");
  EXPECT_EQ(AlignedTable({{"a", true}}, {{"10"}, {"2"}}), " a\n10\n 2\n");
}

TEST(TextTest, CellsAndFields) {
  EXPECT_EQ(OneLine("a\nb\r\nc\td"), "a b  c d");
  EXPECT_EQ(CsvLine({"a", "b,c", "d\"e", "", "f\ng"}), "a,\"b,c\",\"d\"\"e\",,\"f\ng\"\n");
  EXPECT_EQ(MarkdownLine({"a|b", ""}), "| a\\|b |  |\n");
  EXPECT_EQ(Shortest(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(Shortest(600.0), "600");
  EXPECT_EQ(Shortest(std::optional<double>()), "");
  EXPECT_EQ(Fixed(598.25, 1), "598.2");  // the nearest double is 598.25 exactly: to even
}

TEST(TextTest, JsonArraysStayValidWithInvalidUtf8) {
  std::ostringstream out;
  JsonArrayWriter writer(out);
  writer.Add({{"worker", std::string("w\xff")}});
  writer.Add({{"n", 1}});
  writer.Finish();
  EXPECT_EQ(out.str(), "[\n  {\"worker\":\"w\xEF\xBF\xBD\"},\n  {\"n\":1}\n]\n");
  EXPECT_NO_THROW(nlohmann::json::parse(out.str()));
  EXPECT_EQ(JsonLines(nlohmann::ordered_json::array()), "[]\n");
}

JobRecord DoneJob() {
  JobRecord job;
  job.id = 7;
  job.match.test = 3;
  job.match.opponent = 1;
  job.match.game_index = 4;
  job.match.seed = 4294967295u;
  job.match.side = Side::kRight;
  job.state = "done";
  job.attempts = 2;
  job.outcome = GameOutcome{2, 5, 0.1 + 0.2};
  job.worker = "node\n7";
  job.finished_at = "2019-07-02T08:15:30.125Z";
  job.last_failure = AttemptRecord{7, 1, "w2", "runner_error", "two\nlines", "", true};
  return job;
}

std::string Matches(const std::vector<JobRecord>& jobs, Format format) {
  std::ostringstream out;
  WriteMatches(
      [&](const std::function<void(const JobRecord&)>& visit) {
        for (const JobRecord& job : jobs) {
          visit(job);
        }
      },
      {"HELIOS2018"}, format, out);
  return out.str();
}

TEST(MatchesTest, ProgramsGetValuesExactlyPeopleGetOneTidyLine) {
  const std::vector<JobRecord> jobs = {DoneJob()};
  EXPECT_EQ(Matches(jobs, Format::kCsv),
            "job,test,opponent,game,seed,side,worker,attempts,status,goals_for,goals_against,"
            "goal_diff,duration_s,finished_at,failure,failure_detail\n"
            "7,3,#1,4,4294967295,right,\"node\n7\",2,done,2,5,-3,0.30000000000000004,"
            "2019-07-02T08:15:30.125Z,runner_error,\"two\nlines\"\n");
  EXPECT_EQ(Matches(jobs, Format::kJson),
            "[\n  {\"job\":7,\"test\":3,\"opponent\":\"#1\",\"game\":4,\"seed\":4294967295,"
            "\"side\":\"right\",\"worker\":\"node\\n7\",\"attempts\":2,\"status\":\"done\","
            "\"goals_for\":2,\"goals_against\":5,\"goal_diff\":-3,"
            "\"duration_s\":0.30000000000000004,\"finished_at\":\"2019-07-02T08:15:30.125Z\","
            "\"failure\":\"runner_error\",\"failure_detail\":\"two\\nlines\"}\n]\n");
  EXPECT_EQ(Matches(jobs, Format::kTable),
            "job  test  opponent  game        seed  side   worker  attempts  status  for  against  "
            "diff  duration_s  finished_at           last_failure\n"
            "  7     3  #1           4  4294967295  right  node 7         2  done      2        5  "
            "  -3         0.3  2019-07-02T08:15:30Z  runner_error: two lines\n");
  EXPECT_EQ(Matches({}, Format::kTable),
            "job  test  opponent  game  seed  side  worker  attempts  status  for  against  diff  "
            "duration_s  finished_at  last_failure\n");
  EXPECT_EQ(Matches({}, Format::kMarkdown),
            "| job | test | opponent | game | seed | side | worker | attempts | status | for | "
            "against | diff | duration_s | finished_at | last_failure |\n"
            "|---:|---:|:---|---:|---:|:---|:---|---:|:---|---:|---:|---:|---:|:---|:---|\n");
  EXPECT_THROW(Matches(jobs, Format::kDot), std::invalid_argument);
}

TEST(MatchesTest, FailureReasonsReadAsOneSentence) {
  EXPECT_EQ(FailureReason({1, 1, "w", "lost", "lost: worker w went silent", "", true}),
            "lost: worker w went silent");
  EXPECT_EQ(FailureReason({1, 1, "w", "runner_error", "player 7 died", "", true}),
            "runner_error: player 7 died");
  EXPECT_EQ(FailureReason({1, 1, "w", "timeout", "", "", true}), "timeout");
}

TEST(MatchesTest, OpponentNamesComeFromTheStoredConfig) {
  EXPECT_EQ(OpponentNames(nlohmann::json::parse(
                R"({"opponents": [{"name": "HELIOS2018"}, {"weight": 1}, {"name": "MT2018"}]})")),
            (std::vector<std::string>{"HELIOS2018", "", "MT2018"}));
  EXPECT_TRUE(OpponentNames(nlohmann::json::object()).empty());
}

}  // namespace
}  // namespace dca
