// The build's rooms (cmake/rooms.cmake) are the architecture's arrows: every file of common/,
// master/ and worker/ is in one room, and includes only its own room and the rooms it links.
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/process.h"

namespace dca {
namespace {

namespace fs = std::filesystem;

struct Room {
  std::vector<std::string> files;
  std::set<std::string> rooms;  // the rooms it may include
};

// Reads the table cmake writes: "<room>: <files> | <rooms>", a line each.
std::map<std::string, Room> ParseRooms(const std::string& table) {
  std::map<std::string, Room> rooms;
  std::istringstream lines(table);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t colon = line.find(':');
    const size_t bar = line.find('|');
    if (colon == std::string::npos || bar == std::string::npos) {
      continue;
    }
    Room& room = rooms[line.substr(0, colon)];
    std::istringstream files(line.substr(colon + 1, bar - colon - 1));
    for (std::string file; files >> file;) {
      room.files.push_back(file);
    }
    std::istringstream linked(line.substr(bar + 1));
    for (std::string name; linked >> name;) {
      room.rooms.insert(name);
    }
  }
  return rooms;
}

std::string Join(const std::set<std::string>& names) {
  std::string text;
  for (const std::string& name : names) {
    text += (text.empty() ? "" : " ") + name;
  }
  return text.empty() ? "nothing" : text;
}

// Everything that breaks the rooms in the tree at source_dir, one line each, naming the file
// (and line) and what it should have been.
std::vector<std::string> RoomViolations(const fs::path& source_dir, const std::string& table) {
  const std::map<std::string, Room> rooms = ParseRooms(table);
  std::vector<std::string> violations;
  std::map<std::string, std::string> room_of;
  for (const auto& [name, room] : rooms) {
    for (const std::string& file : room.files) {
      const auto [it, inserted] = room_of.emplace(file, name);
      if (!inserted) {
        violations.push_back(file + " is in two rooms: " + it->second + " and " + name);
      }
    }
  }

  std::map<std::string, std::set<std::string>> included;  // room -> rooms it includes
  for (const char* top : {"common", "master", "worker"}) {
    if (!fs::exists(source_dir / top)) {
      continue;
    }
    for (const auto& entry : fs::recursive_directory_iterator(source_dir / top)) {
      const std::string extension = entry.path().extension().string();
      if (!entry.is_regular_file() || (extension != ".h" && extension != ".cpp")) {
        continue;
      }
      const std::string file = fs::relative(entry.path(), source_dir).generic_string();
      const auto room = room_of.find(file);
      if (room == room_of.end()) {
        violations.push_back(file + " is in no room: list it in a dca_room's FILES");
        continue;
      }
      std::ifstream in(entry.path());
      std::string line;
      for (int number = 1; std::getline(in, line); ++number) {
        const std::string directive = "#include \"";
        if (line.rfind(directive, 0) != 0) {
          continue;
        }
        const std::string target =
            line.substr(directive.size(), line.find('"', directive.size()) - directive.size());
        const auto target_room = room_of.find(target);
        if (target_room == room_of.end() || target_room->second == room->second) {
          continue;  // the room's own file, or not one of common/, master/, worker/
        }
        included[room->second].insert(target_room->second);
        const std::set<std::string>& allowed = rooms.at(room->second).rooms;
        if (!allowed.contains(target_room->second)) {
          violations.push_back(file + ":" + std::to_string(number) + " includes " + target +
                               " of " + target_room->second + ", but " + room->second +
                               " may include only " + Join(allowed) +
                               ": move the code, or add the arrow to the room's ROOMS where "
                               "docs/architecture.md allows it");
        }
      }
    }
  }

  for (const auto& [name, room] : rooms) {
    for (const std::string& linked : room.rooms) {
      if (rooms.contains(linked) && !included[name].contains(linked)) {
        violations.push_back(name + " links " + linked +
                             " but includes nothing of it: drop it from the room's ROOMS");
      }
    }
  }
  return violations;
}

void Write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

TEST(Rooms, EveryIncludeOfTheTreeFollowsTheArrowsOfTheBuild) {
  std::ifstream in(DCA_ROOMS_FILE);
  ASSERT_TRUE(in) << "cmake writes " << DCA_ROOMS_FILE;
  std::stringstream table;
  table << in.rdbuf();
  ASSERT_GT(ParseRooms(table.str()).size(), 10u);
  for (const std::string& violation : RoomViolations(DCA_SOURCE_DIR, table.str())) {
    ADD_FAILURE() << violation;
  }
}

TEST(Rooms, AnIncludeAcrossAForbiddenArrowIsNamedWithItsLine) {
  const testing::TempDir scratch;
  const fs::path tree = scratch.path();
  Write(tree / "master/search/phase.cpp",
        "#include \"master/search/phase.h\"\n\n#include \"master/store/store.h\"\n");
  Write(tree / "master/search/phase.h", "#include \"common/config.h\"\n");
  Write(tree / "master/store/store.h", "#include \"common/config.h\"\n");
  Write(tree / "common/config.h", "#pragma once\n");
  const std::string table =
      "dca_common: common/config.h | \n"
      "dca_store: master/store/store.h | dca_common\n"
      "dca_search: master/search/phase.cpp master/search/phase.h | dca_common\n";
  EXPECT_EQ(RoomViolations(tree, table),
            std::vector<std::string>{
                "master/search/phase.cpp:3 includes master/store/store.h of dca_store, but "
                "dca_search may include only dca_common: move the code, or add the arrow to the "
                "room's ROOMS where docs/architecture.md allows it"});
}

TEST(Rooms, AFileInNoRoomAndAnArrowNothingUsesAreNamed) {
  const testing::TempDir scratch;
  const fs::path tree = scratch.path();
  Write(tree / "common/config.h", "#pragma once\n");
  Write(tree / "worker/session.cpp", "#include <vector>\n");
  Write(tree / "worker/stray.h", "#pragma once\n");
  const std::string table =
      "dca_common: common/config.h | \n"
      "dca_worker_lib: worker/session.cpp | dca_common\n";
  EXPECT_EQ(RoomViolations(tree, table),
            (std::vector<std::string>{"worker/stray.h is in no room: list it in a dca_room's FILES",
                                      "dca_worker_lib links dca_common but includes nothing of "
                                      "it: drop it from the room's ROOMS"}));
}

}  // namespace
}  // namespace dca
