#include "master/report/plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include <spdlog/fmt/fmt.h>

#include "master/report/html.h"

namespace dca::report {

namespace {

// The plot's geometry in SVG user units; the page scales the whole drawing to its width.
constexpr double kWidth = 1160;
constexpr double kHeight = 440;
constexpr double kLeft = 78;  // room for the y tick labels and the axis title
constexpr double kRight = 24;
constexpr double kTop = 46;  // room for the legend
constexpr double kBottom = 58;

// Colours of the phases and marks; the same values are in the page's CSS legend.
constexpr const char* kPhase1Colour = "#1f5fa8";
constexpr const char* kPhase2Colour = "#c45a00";
constexpr const char* kBetterColour = "#1a7f37";
constexpr const char* kAcceptedColour = "#8a6100";
constexpr const char* kRejectedColour = "#c62828";

std::string Num(double value) {
  return fmt::format("{:.1f}", value);
}

// Maps data values linearly onto a pixel interval.
class Scale {
 public:
  Scale(double lo, double hi, double from, double to) : lo_(lo), hi_(hi), from_(from), to_(to) {}
  double operator()(double value) const {
    return from_ + (value - lo_) / (hi_ - lo_) * (to_ - from_);
  }

 private:
  double lo_, hi_, from_, to_;
};

const char* MarkColour(const std::string& mark) {
  if (mark == "*") {
    return kBetterColour;
  }
  return mark == "a" ? kAcceptedColour : kRejectedColour;
}

std::string TickLabel(double value, int decimals) {
  return html::Fixed(value, decimals);
}

// A circle for phase 1, a square for phase 2: shape and colour both tell the phases apart,
// so the plot still reads in grey print. A rejected candidate is hollow.
std::string Marker(const TestRecord& test, double x, double y, double size) {
  const char* colour = test.phase == 1 ? kPhase1Colour : kPhase2Colour;
  const std::string fill = test.mark == "r" ? "#ffffff" : colour;
  if (test.phase == 1) {
    return fmt::format(
        R"(<circle class="marker" cx="{}" cy="{}" r="{}" fill="{}" stroke="{}" stroke-width="1.5"/>)",
        Num(x), Num(y), Num(size), fill, colour);
  }
  return fmt::format(
      R"(<rect class="marker" x="{}" y="{}" width="{}" height="{}" fill="{}" stroke="{}" stroke-width="1.5"/>)",
      Num(x - size), Num(y - size), Num(2 * size), Num(2 * size), fill, colour);
}

std::string Tooltip(const TestRecord& test) {
  std::string text = fmt::format("test {} (phase {}): {} ± {}, {} games", test.index, test.phase,
                                 html::Signed(test.fitness.goal_diff, 5),
                                 html::Fixed(test.fitness.std_error, 5), test.fitness.games);
  if (test.temperature) {
    text += ", T " + html::Fixed(*test.temperature, 2);
  }
  if (test.acceptance) {
    text += ", P " + html::Fixed(*test.acceptance, 5);
  }
  if (!test.mark.empty()) {
    text += ", mark " + test.mark;
  }
  text += "\n" + test.design.ToString();
  if (!test.note.empty()) {
    text += "\n" + test.note;
  }
  return html::Escape(text);
}

std::string Legend(bool has_phase2, const std::string& marks_present) {
  // Items laid out left to right along the top margin, each a small glyph and its label;
  // label widths are estimated from an average glyph width, as SVG cannot measure text.
  std::string svg = R"(<g class="legend" font-size="13">)";
  double x = kLeft;
  const double y = 20;
  auto label = [&](const std::string& text) {
    svg += fmt::format(R"(<text x="{}" y="{}" dominant-baseline="middle">{}</text>)", Num(x + 12),
                       Num(y), html::Escape(text));
    x += 12 + 6.6 * static_cast<double>(text.size()) + 22;
  };
  svg += fmt::format(R"(<circle cx="{}" cy="{}" r="4.5" fill="{}"/>)", Num(x + 4), Num(y),
                     kPhase1Colour);
  label("phase 1 (hill climbing)");
  if (has_phase2) {
    svg += fmt::format(R"(<rect x="{}" y="{}" width="9" height="9" fill="{}"/>)", Num(x),
                       Num(y - 4.5), kPhase2Colour);
    label("phase 2 (annealing)");
  }
  svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#444" stroke-width="1.2"/>)",
                     Num(x + 4), Num(y - 7), Num(x + 4), Num(y + 7));
  label("±1 standard error");
  svg += fmt::format(
      R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#777" stroke-width="1.5" stroke-dasharray="5 3"/>)",
      Num(x - 6), Num(y), Num(x + 10), Num(y));
  x += 6;
  label("best so far");
  const std::pair<const char*, const char*> marks[] = {
      {"*", "better"}, {"a", "accepted, worse"}, {"r", "rejected (hollow)"}};
  for (const auto& [mark, meaning] : marks) {
    if (marks_present.find(mark) == std::string::npos) {
      continue;  // a legend of phase 1 alone need not explain annealing's marks
    }
    svg += fmt::format(
        R"(<text x="{}" y="{}" dominant-baseline="middle" font-weight="bold" fill="{}">{}</text>)",
        Num(x), Num(y + 1), MarkColour(mark), mark);
    label(meaning);
  }
  return svg + "</g>";
}

}  // namespace

Ticks NiceTicks(double lo, double hi, int max_ticks, bool integral) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || max_ticks < 2) {
    throw std::invalid_argument("NiceTicks: need a finite range and at least two ticks");
  }
  if (lo > hi) {
    std::swap(lo, hi);
  }
  if (hi - lo < 1e-12) {  // one value: give it some room around it
    const double pad = std::max(std::abs(lo) * 0.05, 0.5);
    lo -= pad;
    hi += pad;
  }
  // The smallest round step that needs no more than max_ticks ticks. Ten times the magnitude
  // always does, since (hi - lo) / magnitude < 10 * (max_ticks - 1).
  const double raw = (hi - lo) / (max_ticks - 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  Ticks ticks;
  for (const double mantissa : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    ticks.step = mantissa * magnitude;
    if (integral && (ticks.step < 1.0 || mantissa == 2.5)) {
      continue;
    }
    if (std::ceil(hi / ticks.step) - std::floor(lo / ticks.step) + 1 <= max_ticks) {
      break;
    }
  }
  if (integral) {
    ticks.step = std::max(ticks.step, 1.0);
  }
  const double first = std::floor(lo / ticks.step);
  const double last = std::ceil(hi / ticks.step);
  ticks.lo = first * ticks.step;
  ticks.hi = last * ticks.step;
  for (double k = first; k <= last + 0.5; k += 1.0) {
    ticks.values.push_back(k * ticks.step);
  }
  // 2.5 needs one digit more than its power of ten.
  const double digits = -std::floor(std::log10(ticks.step) + 1e-9);
  const bool quarter = std::abs(ticks.step / std::pow(10.0, -digits) - 2.5) < 1e-6;
  ticks.decimals = std::max(0, static_cast<int>(digits) + (quarter ? 1 : 0));
  return ticks;
}

std::vector<size_t> BestSoFar(const std::vector<TestRecord>& tests) {
  std::vector<size_t> best;
  for (size_t i = 0; i < tests.size(); ++i) {
    const bool phase_starts = i == 0 || tests[i].phase != tests[i - 1].phase;
    if (phase_starts || tests[i].fitness.BetterThan(tests[best.back()].fitness)) {
      best.push_back(i);
    } else {
      best.push_back(best.back());
    }
  }
  return best;
}

std::string GoalDiffPlotSvg(const std::vector<TestRecord>& tests) {
  if (tests.empty()) {
    throw std::invalid_argument("GoalDiffPlotSvg: no tests");
  }
  double y_lo = tests.front().fitness.goal_diff, y_hi = y_lo;
  int x_lo = tests.front().index, x_hi = x_lo;
  bool has_phase2 = false;
  std::string marks;
  for (const TestRecord& test : tests) {
    marks += test.mark;
    y_lo = std::min(y_lo, test.fitness.goal_diff - test.fitness.std_error);
    y_hi = std::max(y_hi, test.fitness.goal_diff + test.fitness.std_error);
    x_lo = std::min(x_lo, test.index);
    x_hi = std::max(x_hi, test.index);
    has_phase2 = has_phase2 || test.phase == 2;
  }
  // A little headroom so the marks above the highest bars stay inside the frame.
  const Ticks y_ticks = NiceTicks(y_lo, y_hi + (y_hi - y_lo) * 0.06, 9, /*integral=*/false);
  const Ticks x_ticks = NiceTicks(x_lo, std::max(x_hi, x_lo + 1), 24, /*integral=*/true);
  const double x_step = x_ticks.step;
  const Scale x(x_lo - 0.8, x_hi + 0.8, kLeft, kWidth - kRight);
  const Scale y(y_ticks.lo, y_ticks.hi, kHeight - kBottom, kTop);
  const double plot_bottom = kHeight - kBottom;

  // Bars, caps and markers shrink when there are many tests so they do not overlap.
  const double spacing = (kWidth - kLeft - kRight) / (x_hi - x_lo + 1.6);
  const double marker = std::clamp(spacing * 0.22, 2.0, 4.5);
  const double cap = std::clamp(spacing * 0.28, 1.5, 5.0);

  std::string svg = fmt::format(
      R"(<svg class="plot" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {} {}" role="img" aria-labelledby="plot-title" font-family="system-ui, -apple-system, 'Segoe UI', Roboto, 'DejaVu Sans', sans-serif">)",
      Num(kWidth), Num(kHeight));
  svg += R"(<title id="plot-title">Goal difference per test with ±1 standard error</title>)";
  svg += fmt::format(R"(<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>)", Num(kWidth),
                     Num(kHeight));

  // Phase 2 on a shaded band, labelled, so the phases separate at a glance.
  for (size_t i = 0; i < tests.size(); ++i) {
    if (tests[i].phase == 2 && (i == 0 || tests[i - 1].phase != 2)) {
      size_t end = i;
      while (end + 1 < tests.size() && tests[end + 1].phase == 2) {
        ++end;
      }
      const double left = x(tests[i].index - 0.5), right = x(tests[end].index + 0.5);
      svg += fmt::format(
          R"(<rect class="phase2-band" x="{}" y="{}" width="{}" height="{}" fill="#fbf1e6"/>)",
          Num(left), Num(kTop), Num(right - left), Num(plot_bottom - kTop));
      svg += fmt::format(
          R"(<text x="{}" y="{}" font-size="12" fill="{}" text-anchor="end">phase 2</text>)",
          Num(right - 6), Num(kTop + 14), kPhase2Colour);
    }
  }

  // Grid and y axis.
  svg += R"(<g class="y-axis" font-size="12" fill="#333">)";
  for (const double value : y_ticks.values) {
    const double py = y(value);
    svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#e3e3e3"/>)", Num(kLeft),
                       Num(py), Num(kWidth - kRight), Num(py));
    svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333"/>)", Num(kLeft - 5),
                       Num(py), Num(kLeft), Num(py));
    svg += fmt::format(
        R"(<text class="tick" x="{}" y="{}" text-anchor="end" dominant-baseline="middle">{}</text>)",
        Num(kLeft - 8), Num(py), TickLabel(value, y_ticks.decimals));
  }
  if (y_ticks.lo < 0 && y_ticks.hi > 0) {
    svg += fmt::format(
        R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#999" stroke-dasharray="4 3"/>)",
        Num(kLeft), Num(y(0)), Num(kWidth - kRight), Num(y(0)));
  }
  svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333"/>)", Num(kLeft),
                     Num(kTop), Num(kLeft), Num(plot_bottom));
  svg += fmt::format(
      R"svg(<text class="axis-title" x="{}" y="{}" font-size="13" text-anchor="middle" transform="rotate(-90 {} {})">Goal difference (±1 std. error)</text>)svg",
      Num(18), Num((kTop + plot_bottom) / 2), Num(18), Num((kTop + plot_bottom) / 2));
  svg += "</g>";

  // x axis: test indices.
  svg += R"(<g class="x-axis" font-size="12" fill="#333">)";
  svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333"/>)", Num(kLeft),
                     Num(plot_bottom), Num(kWidth - kRight), Num(plot_bottom));
  for (double value = std::ceil(x_lo / x_step) * x_step; value <= x_hi + 1e-9; value += x_step) {
    const double px = x(value);
    svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333"/>)", Num(px),
                       Num(plot_bottom), Num(px), Num(plot_bottom + 5));
    svg += fmt::format(R"(<text class="tick" x="{}" y="{}" text-anchor="middle">{}</text>)",
                       Num(px), Num(plot_bottom + 19), html::Fixed(value, 0));
  }
  svg += fmt::format(
      R"(<text class="axis-title" x="{}" y="{}" font-size="13" text-anchor="middle">Test</text>)",
      Num((kLeft + kWidth - kRight) / 2), Num(kHeight - 12));
  svg += "</g>";

  // The search's best so far, as a step line through the tests.
  const std::vector<size_t> best = BestSoFar(tests);
  std::string path;
  for (size_t i = 0; i < tests.size(); ++i) {
    const double value = tests[best[i]].fitness.goal_diff;
    const bool restart = i == 0 || tests[i].phase != tests[i - 1].phase;
    // A new phase starts a new line: its best is not comparable with the last phase's.
    path += restart ? fmt::format("M{} {} ", Num(x(tests[i].index - 0.5)), Num(y(value)))
                    : fmt::format("V{} ", Num(y(value)));
    path += fmt::format("H{} ", Num(x(tests[i].index + 0.5)));
  }
  svg += fmt::format(
      R"(<path class="best-so-far" d="{}" fill="none" stroke="#777" stroke-width="1.5" stroke-dasharray="5 3"/>)",
      path);

  // The tests: bar, caps, marker, mark.
  svg += R"(<g class="tests">)";
  for (const TestRecord& test : tests) {
    const double px = x(test.index);
    const double top = y(test.fitness.goal_diff + test.fitness.std_error);
    const double bottom = y(test.fitness.goal_diff - test.fitness.std_error);
    const char* colour = test.phase == 1 ? kPhase1Colour : kPhase2Colour;
    svg += fmt::format(R"(<g class="test phase{}" data-test="{}"><title>{}</title>)", test.phase,
                       test.index, Tooltip(test));
    svg += fmt::format(
        R"(<line class="errorbar" x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="{3}" stroke-width="1.3"/>)",
        Num(px), Num(top), Num(bottom), colour);
    for (const double end : {top, bottom}) {
      svg +=
          fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="1.3"/>)",
                      Num(px - cap), Num(end), Num(px + cap), Num(end), colour);
    }
    svg += Marker(test, px, y(test.fitness.goal_diff), marker);
    if (!test.mark.empty()) {
      svg += fmt::format(
          R"(<text class="mark" x="{}" y="{}" font-size="{}" font-weight="bold" text-anchor="middle" fill="{}">{}</text>)",
          Num(px), Num(top - 5), test.mark == "*" ? 16 : 12, MarkColour(test.mark),
          html::Escape(test.mark));
    }
    svg += "</g>";
  }
  svg += "</g>";
  svg += Legend(has_phase2, marks);
  return svg + "</svg>";
}

std::string AnnealingPlotSvg(const std::vector<TestRecord>& tests) {
  std::vector<const TestRecord*> annealing;
  double t_hi = 0.0;
  for (const TestRecord& test : tests) {
    if (test.temperature) {
      annealing.push_back(&test);
      t_hi = std::max(t_hi, *test.temperature);
    }
  }
  if (annealing.empty()) {
    return "";
  }
  constexpr double kAnnealHeight = 300;
  const double plot_bottom = kAnnealHeight - kBottom;
  const double right = kWidth - kLeft;  // room for the right axis as for the left one
  const int x_lo = annealing.front()->index, x_hi = annealing.back()->index;
  const Ticks x_ticks = NiceTicks(x_lo, std::max(x_hi, x_lo + 1), 24, /*integral=*/true);
  const Ticks t_ticks = NiceTicks(0.0, std::max(t_hi, 1e-6), 6, /*integral=*/false);
  const Scale x(x_lo - 0.8, x_hi + 0.8, kLeft, right);
  const Scale t(t_ticks.lo, t_ticks.hi, plot_bottom, kTop);
  const Scale p(0.0, 1.0, plot_bottom, kTop);

  std::string svg = fmt::format(
      R"(<svg class="plot annealing" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {} {}" role="img" aria-labelledby="annealing-title" font-family="system-ui, -apple-system, 'Segoe UI', Roboto, 'DejaVu Sans', sans-serif">)",
      Num(kWidth), Num(kAnnealHeight));
  svg +=
      R"(<title id="annealing-title">Temperature and acceptance probability per annealing test</title>)";
  svg += fmt::format(R"(<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>)", Num(kWidth),
                     Num(kAnnealHeight));
  svg += R"(<g font-size="12" fill="#333">)";
  for (const double value : t_ticks.values) {
    svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#e3e3e3"/>)", Num(kLeft),
                       Num(t(value)), Num(right), Num(t(value)));
    svg += fmt::format(
        R"(<text class="tick" x="{}" y="{}" text-anchor="end" dominant-baseline="middle" fill="{}">{}</text>)",
        Num(kLeft - 8), Num(t(value)), kPhase2Colour, TickLabel(value, t_ticks.decimals));
  }
  for (const double value : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    svg += fmt::format(R"(<text class="tick" x="{}" y="{}" dominant-baseline="middle">{}</text>)",
                       Num(right + 8), Num(p(value)), html::Fixed(value, 2));
  }
  svg += fmt::format(R"(<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="#333"/>)", Num(kLeft),
                     Num(kTop), Num(plot_bottom));
  svg += fmt::format(R"(<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="#333"/>)", Num(right),
                     Num(kTop), Num(plot_bottom));
  svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333"/>)", Num(kLeft),
                     Num(plot_bottom), Num(right), Num(plot_bottom));
  for (double value = std::ceil(x_lo / x_ticks.step) * x_ticks.step; value <= x_hi + 1e-9;
       value += x_ticks.step) {
    svg += fmt::format(R"(<text class="tick" x="{}" y="{}" text-anchor="middle">{}</text>)",
                       Num(x(value)), Num(plot_bottom + 19), html::Fixed(value, 0));
  }
  const double middle = (kTop + plot_bottom) / 2;
  svg += fmt::format(
      R"svg(<text x="18" y="{0}" font-size="13" text-anchor="middle" fill="{1}" transform="rotate(-90 18 {0})">Temperature T</text>)svg",
      Num(middle), kPhase2Colour);
  svg += fmt::format(
      R"svg(<text x="{0}" y="{1}" font-size="13" text-anchor="middle" transform="rotate(90 {0} {1})">Acceptance probability P</text>)svg",
      Num(kWidth - 18), Num(middle));
  svg += fmt::format(R"(<text x="{}" y="{}" font-size="13" text-anchor="middle">Test</text>)",
                     Num((kLeft + right) / 2), Num(kAnnealHeight - 12));
  svg += "</g>";

  std::string line;
  for (const TestRecord* test : annealing) {
    line += fmt::format("{}{} {} ", line.empty() ? "M" : "L", Num(x(test->index)),
                        Num(t(*test->temperature)));
  }
  svg +=
      fmt::format(R"(<path class="temperature" d="{}" fill="none" stroke="{}" stroke-width="2"/>)",
                  line, kPhase2Colour);
  svg += R"(<g class="tests">)";
  for (const TestRecord* test : annealing) {
    const double px = x(test->index);
    svg += fmt::format(R"(<g class="anneal" data-test="{}"><title>{}</title>)", test->index,
                       Tooltip(*test));
    if (test->acceptance) {
      const char* colour = test->mark.empty() ? "#444" : MarkColour(test->mark);
      svg += fmt::format(
          R"(<circle cx="{}" cy="{}" r="4" fill="{}" stroke="{}" stroke-width="1.5"/>)", Num(px),
          Num(p(*test->acceptance)), test->mark == "r" ? "#ffffff" : colour, colour);
    }
    svg += "</g>";
  }
  svg += "</g>";
  // The legend: the line, then the points by mark.
  svg += R"(<g class="legend" font-size="13">)";
  svg += fmt::format(
      R"(<line x1="{0}" y1="20" x2="{1}" y2="20" stroke="{2}" stroke-width="2"/><text x="{3}" y="20" dominant-baseline="middle">temperature</text>)",
      Num(kLeft), Num(kLeft + 18), kPhase2Colour, Num(kLeft + 24));
  double lx = kLeft + 130;
  for (const auto& [mark, meaning] : {std::pair{"*", "P, accepted and better"},
                                      {"a", "P, accepted though worse"},
                                      {"r", "P, rejected"}}) {
    const char* colour = MarkColour(mark);
    svg += fmt::format(
        R"(<circle cx="{}" cy="20" r="4" fill="{}" stroke="{}" stroke-width="1.5"/><text x="{}" y="20" dominant-baseline="middle">{}</text>)",
        Num(lx), std::string(mark) == "r" ? "#ffffff" : colour, colour, Num(lx + 10), meaning);
    lx += 10 + 6.6 * static_cast<double>(std::string_view(meaning).size()) + 26;
  }
  svg += "</g>";
  return svg + "</svg>";
}

std::string WeightsPlotSvg(const std::vector<WeightsRecord>& weights,
                           const std::vector<std::string>& opponents, int tests) {
  if (weights.empty()) {
    return "";
  }
  // Colour-blind-safe (Okabe and Ito), repeated past eight opponents.
  constexpr std::array<const char*, 8> kColours = {"#0072b2", "#d55e00", "#009e73", "#cc79a7",
                                                   "#e69f00", "#56b4e9", "#000000", "#f0e442"};
  constexpr double kWeightsHeight = 300;
  const double plot_bottom = kWeightsHeight - kBottom;
  const double right = kWidth - kRight;
  const int x_hi = std::max(tests, weights.back().from_test + 1);
  const Ticks x_ticks = NiceTicks(0, x_hi, 24, /*integral=*/true);
  const Scale x(-0.5, x_hi + 0.5, kLeft, right);
  const Scale y(0.0, 1.0, plot_bottom, kTop);

  std::string svg = fmt::format(
      R"(<svg class="plot weights" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {} {}" role="img" aria-labelledby="weights-title" font-family="system-ui, -apple-system, 'Segoe UI', Roboto, 'DejaVu Sans', sans-serif">)",
      Num(kWidth), Num(kWeightsHeight));
  svg += R"(<title id="weights-title">Each opponent's dynamic Nash weight over the tests</title>)";
  svg += fmt::format(R"(<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>)", Num(kWidth),
                     Num(kWeightsHeight));
  svg += R"(<g font-size="12" fill="#333">)";
  for (const double value : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#e3e3e3"/>)", Num(kLeft),
                       Num(y(value)), Num(right), Num(y(value)));
    svg += fmt::format(
        R"(<text class="tick" x="{}" y="{}" text-anchor="end" dominant-baseline="middle">{}</text>)",
        Num(kLeft - 8), Num(y(value)), html::Fixed(value, 2));
  }
  svg += fmt::format(R"(<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="#333"/>)", Num(kLeft),
                     Num(kTop), Num(plot_bottom));
  svg += fmt::format(R"(<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333"/>)", Num(kLeft),
                     Num(plot_bottom), Num(right), Num(plot_bottom));
  for (const double value : x_ticks.values) {
    if (value <= x_hi) {
      svg += fmt::format(R"(<text class="tick" x="{}" y="{}" text-anchor="middle">{}</text>)",
                         Num(x(value)), Num(plot_bottom + 19), html::Fixed(value, 0));
    }
  }
  const double middle = (kTop + plot_bottom) / 2;
  svg += fmt::format(
      R"svg(<text x="18" y="{0}" font-size="13" text-anchor="middle" transform="rotate(-90 18 {0})">Weight</text>)svg",
      Num(middle));
  svg += fmt::format(R"(<text x="{}" y="{}" font-size="13" text-anchor="middle">Test</text>)",
                     Num((kLeft + right) / 2), Num(kWeightsHeight - 12));
  svg += "</g>";

  const size_t n = weights.front().weights.size();
  for (size_t o = 0; o < n; ++o) {
    std::string path;
    for (size_t i = 0; i < weights.size(); ++i) {
      const double from = x(weights[i].from_test - 0.5);
      const double to = x((i + 1 < weights.size() ? weights[i + 1].from_test : x_hi) - 0.5);
      const double at = y(o < weights[i].weights.size() ? weights[i].weights[o] : 0.0);
      path += fmt::format("{}{} {} L{} {} ", path.empty() ? "M" : "L", Num(from), Num(at), Num(to),
                          Num(at));
    }
    svg += fmt::format(
        R"(<path class="opponent-weight" d="{}" fill="none" stroke="{}" stroke-width="2"/>)", path,
        kColours[o % kColours.size()]);
  }
  svg += R"(<g class="changes">)";
  for (const WeightsRecord& w : weights) {
    std::string title = "weights " + std::to_string(w.number) +
                        (w.best < 0 ? ", the round robin alone"
                                    : ", from test " + std::to_string(w.best) + "'s row") +
                        ", from test " + std::to_string(w.from_test) + ":";
    for (size_t o = 0; o < w.weights.size(); ++o) {
      title += "\n" + (o < opponents.size() ? opponents[o] : "#" + std::to_string(o)) + " " +
               html::Fixed(w.weights[o], 4);
    }
    svg += fmt::format(
        R"(<g class="weights" data-number="{0}"><title>{1}</title><line x1="{2}" y1="{3}" x2="{2}" y2="{4}" stroke="#999" stroke-dasharray="3 3"/></g>)",
        w.number, html::Escape(title), Num(x(w.from_test - 0.5)), Num(kTop), Num(plot_bottom));
  }
  svg += "</g>";
  svg += R"(<g class="legend" font-size="13">)";
  double lx = kLeft;
  for (size_t o = 0; o < n; ++o) {
    const std::string name = o < opponents.size() ? opponents[o] : "#" + std::to_string(o);
    svg += fmt::format(
        R"(<line x1="{0}" y1="20" x2="{1}" y2="20" stroke="{2}" stroke-width="2"/><text x="{3}" y="20" dominant-baseline="middle">{4}</text>)",
        Num(lx), Num(lx + 18), kColours[o % kColours.size()], Num(lx + 24), html::Escape(name));
    lx += 24 + 6.6 * static_cast<double>(name.size()) + 22;
  }
  svg += "</g>";
  return svg + "</svg>";
}

}  // namespace dca::report
