#include "master/report/html.h"

#include <cmath>
#include <cstdlib>

#include <spdlog/fmt/fmt.h>

namespace dca::html {

std::string Escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Fixed(double value, int decimals) {
  if (std::isnan(value)) {
    return "nan";
  }
  if (std::isinf(value)) {
    return value > 0 ? "inf" : "-inf";
  }
  std::string text = fmt::format("{:.{}f}", value, decimals);
  // "-0.00000" reads as a sign where there is none.
  if (text.find_first_not_of("-0.") == std::string::npos && text.front() == '-') {
    text.erase(0, 1);
  }
  return text;
}

std::string Signed(double value, int decimals) {
  const std::string text = Fixed(value, decimals);
  const bool shows_a_digit = text.find_first_not_of("0.") != std::string::npos;
  return std::string(value > 0 && shows_a_digit ? "+" : "") + text;
}

std::string FixedOrBlank(const std::optional<double>& value, int decimals) {
  return value ? Fixed(*value, decimals) : "";
}

std::string Grouped(long long value) {
  // Negated as unsigned so that the most negative value has a magnitude too.
  const unsigned long long magnitude = value < 0 ? 0ULL - static_cast<unsigned long long>(value)
                                                 : static_cast<unsigned long long>(value);
  const std::string digits = std::to_string(magnitude);
  std::string out(value < 0 ? "-" : "");
  for (size_t i = 0; i < digits.size(); ++i) {
    // 2000 reads better than 2 000: groups only from five digits on.
    if (digits.size() > 4 && i > 0 && (digits.size() - i) % 3 == 0) {
      out += "\u202f";
    }
    out += digits[i];
  }
  return out;
}

}  // namespace dca::html
