#include "master/query/formats.h"

#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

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
            "note\n"
            "0,1,11 2 3 10 9 6 4 5 7 8,2000,-4.17144,0.04529,0.25,,,,initial\n"
            "3,1,2 3 10 11 9 6 4 5 7 8,1000,-3.89289,0.061798,0.3,,,*,insert 11 at rank 4\n"
            "39,2,2 5 3 4 7 8 6 10 11 9,16000,-3.05799,0.013767,0.4125,0.07,0.90833,a,"
            "\"annealing, \"\"neutral\"\" move\"\n");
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
            "0,1,11 2 3 10 9 6 4 5 7 8,2000,-4.17144,0.04529,0.25,,,,\"two\nlines\"\n");
  tests[0].note = "say \"hi\"";
  EXPECT_EQ(CsvRows(tests),
            "0,1,11 2 3 10 9 6 4 5 7 8,2000,-4.17144,0.04529,0.25,,,,\"say \"\"hi\"\"\"\n");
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
  EXPECT_EQ(FormatTests(FixtureTests(), Format::kJson),
            "[\n"
            "  {\"test\":0,\"phase\":1,\"assignment\":[11,2,3,10,9,6,4,5,7,8],\"games\":2000,"
            "\"goal_diff\":-4.17144,\"std_error\":0.04529,\"points\":0.25,\"temperature\":null,"
            "\"acceptance\":null,\"mark\":\"\",\"note\":\"initial\"},\n"
            "  {\"test\":3,\"phase\":1,\"assignment\":[2,3,10,11,9,6,4,5,7,8],\"games\":1000,"
            "\"goal_diff\":-3.89289,\"std_error\":0.061798,\"points\":0.3,\"temperature\":null,"
            "\"acceptance\":null,\"mark\":\"*\",\"note\":\"insert 11 at rank 4\"},\n"
            "  {\"test\":39,\"phase\":2,\"assignment\":[2,5,3,4,7,8,6,10,11,9],\"games\":16000,"
            "\"goal_diff\":-3.05799,\"std_error\":0.013767,\"points\":0.4125,\"temperature\":0.07,"
            "\"acceptance\":0.90833,\"mark\":\"a\",\"note\":\"annealing, \\\"neutral\\\" move\"}\n"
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

}  // namespace
}  // namespace dca
