// The HTML pages of `dca-master serve`: the runs (`/`), one run (`/runs/NAME`) and one test's
// games (`/runs/NAME/tests/N`). A page is a list of sections, each one element with an id;
// Document() writes the whole page, LiveJson() the sections for the page's script, which swaps
// those that changed. Pure functions of what was read; docs/serve.md describes every page.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "master/query/status.h"
#include "master/report/graphviz.h"
#include "master/serve/catalog.h"
#include "master/serve/snapshot.h"

namespace dca::serve {

struct Page {
  std::string title;
  std::vector<std::string> crumbs;  // HTML of the navigation bar after "dca"
  // id, HTML of the element with that id.
  std::vector<std::pair<std::string, std::string>> sections;
};

// One line of the runs page: the run's status, or why its database could not be read.
struct RunLine {
  ServedRun run;
  std::optional<RunStatus> status;
  std::string error;
};

// The constraint graph laid out as SVG (`dot` in, the pages' look), which a server caches.
using GraphLayout = std::function<report::GraphvizSvg(const std::string& dot)>;

// /runs/NAME as a link, the name percent-encoded.
std::string RunPath(const std::string& name);

Page RunsPage(const std::vector<RunLine>& runs, const std::string& source);
Page RunPage(const std::string& name, const RunSnapshot& run, const GraphLayout& layout);

// A page of one test's games: `jobs` are the page `filter` asked for, `matching` how many jobs
// match the filter in all.
struct GamesView {
  std::string name;
  const RunSnapshot* run = nullptr;
  int64_t test = 0;
  JobFilter filter;
  int64_t matching = 0;
  std::vector<JobRecord> jobs;
};
Page TestPage(const GamesView& view);

// An error as a page: its status code and what went wrong, with a way back.
Page ErrorPage(int status, const std::string& message);

// The page as an HTML document; with `live_url` its script refreshes the sections from there.
std::string Document(const Page& page, const std::string& live_url = "");
// {"title": ..., "sections": {id: html, ...}}
std::string LiveJson(const Page& page);

}  // namespace dca::serve
