// Small helpers for writing HTML by hand: escaping text and attribute values, and the number
// formats the report uses. Everything the page shows that came from the run database or the
// config goes through HtmlEscape, so a team or opponent name cannot break the page.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace dca::html {

// `text` with &, <, >, " and ' replaced by entities: safe as element content and inside a
// double- or single-quoted attribute value, in HTML and in inline SVG alike.
std::string Escape(std::string_view text);

// `value` with `decimals` digits after the point ("-4.17144"); "nan" and "inf" spelled out.
std::string Fixed(double value, int decimals);

// Fixed with an explicit sign for positive values ("+0.12000"), for goal differences.
std::string Signed(double value, int decimals);

// Fixed, or "" when there is no value (T and P outside phase-2 annealing).
std::string FixedOrBlank(const std::optional<double>& value, int decimals);

// An integer with narrow spaces between groups of three digits from five digits on ("16 000",
// but "2000"); the separator is U+202F, which never breaks a number across lines.
std::string Grouped(long long value);

}  // namespace dca::html
