// The report's plot of goal difference per test, drawn as an inline SVG element by hand so
// the page needs no plotting library, no script and no network.
#pragma once

#include <string>
#include <vector>

#include "master/search/records.h"

namespace dca::report {

// Evenly spaced "round" values (1, 2, 2.5 or 5 times a power of ten) covering [lo, hi] with
// at most `max_ticks` of them, as an axis wants them. `integral` keeps to whole steps of 1,
// 2, 5, 10, ... for axes of counts such as test indices.
struct Ticks {
  double lo = 0.0;  // the axis range: the round values just outside [lo, hi]
  double hi = 0.0;
  double step = 0.0;  // > 0
  int decimals = 0;   // digits a label needs to tell neighbouring ticks apart
  std::vector<double> values;
};
Ticks NiceTicks(double lo, double hi, int max_ticks, bool integral);

// After each test, the position in `tests` of the search's best so far: the best phase-1 test
// until phase 2 starts, then the best phase-2 test. Phase 2 begins by re-evaluating the
// phase-1 best with many more games and the search trusts that value over the noisier
// phase-1 ones, so the best restarts there. Ties keep the earlier test, as the search does.
std::vector<size_t> BestSoFar(const std::vector<TestRecord>& tests);

// One point per test at (index, goal difference) with a bar of +-1 standard error; phase 1
// as circles and phase 2 as squares on a shaded band; the mark ('*', 'a', 'r') above its bar;
// a step line of the search's best so far; axes with ticks and labels; a legend. Every test
// is a <g class="test"> holding one <line class="errorbar"> and a <title> tooltip, so the
// page (and its tests) can count them. `tests` must not be empty.
std::string GoalDiffPlotSvg(const std::vector<TestRecord>& tests);

// Phase 2's schedule as it went: the temperature T of every annealing test (a line, left axis)
// and the probability P of accepting its candidate (a point per test coloured by its mark,
// right axis, 0 to 1). Each test is a <g class="anneal"> with a <title>. Tests without a
// temperature are left out; nullopt-free `tests` without any gives an empty string.
std::string AnnealingPlotSvg(const std::vector<TestRecord>& tests);

// Dynamic Nash weights over the run: each opponent's weight (0 to 1) as a step line over the
// test index, from each weights' first test to the last of the run's `tests` tests. Each
// weights is a <g class="weights"> with a <title>. An empty history gives an empty string.
std::string WeightsPlotSvg(const std::vector<WeightsRecord>& weights,
                           const std::vector<std::string>& opponents, int tests);

}  // namespace dca::report
