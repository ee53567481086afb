// Runs Graphviz to lay out the constraint graph as SVG for the report. Graphviz is optional:
// without it the page shows the DOT text, so everything here reports failure as a value.
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace dca::report {

// `program` itself if it names a path (contains '/') and is executable, else the first
// executable file of that name in a directory of $PATH; nullopt if there is none.
std::optional<std::filesystem::path> FindProgram(std::string_view program);

// What a filter program did with its input.
struct FilterResult {
  bool started = false;    // false: it could not be run at all (see `error`)
  bool timed_out = false;  // it was killed after the timeout
  int exit_code = -1;      // its exit status; 128 + n if a signal n ended it
  std::string out;
  std::string err;
  std::string error;  // why it could not be run
};

// Runs `program` with `args` (argv[1..]), writes `input` to its standard input, collects its
// standard output and error, and waits for it. A program that is not done after `timeout`
// is killed (SIGKILL), so a hung Graphviz cannot hang the report. Never throws for the
// program's sake; a program that stops reading its input early is not an error here.
FilterResult RunFilter(const std::filesystem::path& program, const std::vector<std::string>& args,
                       std::string_view input, std::chrono::milliseconds timeout);

// `svg` from its root <svg> element on: the XML declaration, DOCTYPE and comments that
// precede it are legal in an .svg file but not inside an HTML page.
std::string StripXmlProlog(std::string_view svg);

// The outcome of laying out a DOT graph.
struct GraphvizSvg {
  std::optional<std::string> svg;  // the <svg> element, ready to embed, when it worked
  std::string problem;             // otherwise why not, for the page ("Graphviz dot was not ...")
};

// Lays out `dot` with `dot_program` -Tsvg (found by FindProgram); `extra_args` go before
// -Tsvg, e.g. "-Nfontname=DejaVu Sans" for default attributes the DOT text does not set.
GraphvizSvg RenderDot(std::string_view dot, std::string_view dot_program,
                      const std::vector<std::string>& extra_args,
                      std::chrono::milliseconds timeout);

}  // namespace dca::report
