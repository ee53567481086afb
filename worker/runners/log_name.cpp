#include "worker/runners/log_name.h"

#include <regex>

namespace dca::worker {

namespace {

std::string Escape(const std::string& literal) {
  std::string out;
  for (char c : literal) {
    const bool plain =
        (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
    if (!plain) {
      out += '\\';
    }
    out += c;
  }
  return out;
}

// One side: the team, an optional coach name (lazy: preferably none), its score, and the
// shoot-out's goals with the winner's mark. Two groups: score, penalties.
std::string SidePattern(const std::optional<std::string>& team) {
  if (!team) {
    return "null()()";
  }
  return Escape(*team) + R"((?:_[^/]+?)??_(\d{1,6})(?:_(\d{1,6})w?)?)";
}

}  // namespace

std::optional<GameLogName> ParseGameLogName(std::string_view file_name,
                                            const std::optional<std::string>& left,
                                            const std::optional<std::string>& right) {
  const std::regex pattern("^.*?" + SidePattern(left) + "-vs-" + SidePattern(right) +
                           R"(\.rcg(?:\.gz)?$)");
  std::match_results<std::string_view::const_iterator> m;
  if (!std::regex_match(file_name.begin(), file_name.end(), m, pattern)) {
    return std::nullopt;
  }
  GameLogName out;
  // A null side matches empty groups: no score, no penalties.
  auto number = [&m](int group) { return m[group].length() > 0 ? std::stoi(m[group].str()) : 0; };
  out.left_score = number(1);
  out.right_score = number(3);
  if (m[2].length() > 0 && m[4].length() > 0) {
    out.penalties.emplace(std::stoi(m[2].str()), std::stoi(m[4].str()));
  }
  return out;
}

}  // namespace dca::worker
