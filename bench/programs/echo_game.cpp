// The smallest game program of the process kind in C++, for dca-bench-process: goals from the
// seed. It reads only the two fields it needs, as a team's own quick model might.
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <string>

namespace {

// The value of "key": in a line of dca's request (compact JSON, so no spaces around ':').
std::string Field(const std::string& line, const std::string& key) {
  const std::string marker = "\"" + key + "\":";
  size_t at = line.find(marker);
  if (at == std::string::npos) {
    return "";
  }
  at += marker.size();
  if (line[at] == '"') {
    const size_t end = line.find('"', at + 1);
    return line.substr(at + 1, end - at - 1);
  }
  const size_t end = line.find_first_of(",}", at);
  return line.substr(at, end - at);
}

}  // namespace

int main() {
  std::ios::sync_with_stdio(false);
  std::string line;
  while (std::getline(std::cin, line)) {
    const uint64_t seed = std::stoull(Field(line, "seed"));
    std::cout << "{\"id\": \"" << Field(line, "id") << "\", \"goals_for\": " << seed % 3
              << ", \"goals_against\": " << seed / 3 % 3 << "}\n"
              << std::flush;
  }
  return 0;
}
