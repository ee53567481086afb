// Config parsing's own, for common/config*.cpp only (callers use common/config.h): the readers
// of JSON fields that throw a ConfigError naming the field's JSON path and what was expected.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config.h"

namespace dca::config_parsing {

using nlohmann::json;

constexpr int kIntMax = std::numeric_limits<int>::max();

// ---------------------------------------------------------------------------------------------
// Paths and messages

std::string KeyPath(const std::string& parent, std::string_view key);
std::string IndexPath(const std::string& parent, size_t index);
// The root has no key of its own; errors about it still need a non-empty path to read well.
std::string DisplayPath(const std::string& path);
[[noreturn]] void Fail(const std::string& path, const std::string& message);
// Short and always recognisably real ("1.0", not "1"), so messages about numbers that were
// written as 0.1 or 1 read naturally.
std::string FormatNumber(double x);
std::string Join(const std::vector<std::string>& items);
std::string ElementList(const std::vector<Element>& elements);
[[noreturn]] void FailType(const std::string& path, std::string_view expected, const json& got);

// ---------------------------------------------------------------------------------------------
// Scalars

std::string ReadString(const json& value, const std::string& path);
bool ReadBool(const json& value, const std::string& path);
enum class Sign { kAny, kNonNegative, kPositive };
double ReadNumber(const json& value, const std::string& path, Sign sign = Sign::kAny);
// JSON integers only: 2.0 or 2.5 for a count is a mistake worth reporting, not rounding.
// Values that do not fit int64 arrive as unsigned and are compared before any conversion.
int64_t ReadInteger(const json& value, const std::string& path, int64_t min, int64_t max);
int ReadInt(const json& value, const std::string& path, int min, int max = kIntMax);
uint64_t ReadUnsigned64(const json& value, const std::string& path);
bool IsNameCharacter(char c, std::string_view extra);
// Names end up in file names, database rows and log lines, hence the small alphabet.
std::string ReadName(const json& value, const std::string& path, std::string_view extra);

// ---------------------------------------------------------------------------------------------
// Objects

// One object of the config. Checks the type and rejects every key it does not know, so a
// misspelt "initial_game" fails loudly instead of silently keeping the default.
class Section {
 public:
  Section(const json& value, std::string path, std::initializer_list<std::string_view> keys)
      : value_(value), path_(std::move(path)) {
    if (!value_.is_object()) {
      FailType(DisplayPath(path_), "an object", value_);
    }
    for (const auto& item : value_.items()) {
      if (std::find(keys.begin(), keys.end(), item.key()) == keys.end()) {
        std::vector<std::string> names(keys.begin(), keys.end());
        Fail(PathOf(item.key()), "unknown key (expected one of: " + Join(names) + ")");
      }
    }
  }

  std::string PathOf(std::string_view key) const { return KeyPath(path_, key); }

  // Null when the key is absent.
  const json* Find(std::string_view key) const {
    auto it = value_.find(std::string(key));
    return it == value_.end() ? nullptr : &*it;
  }

  // `expected` describes the value for the error when the key is missing.
  const json& Get(std::string_view key, std::string_view expected) const {
    const json* value = Find(key);
    if (value == nullptr) {
      Fail(PathOf(key), "missing; expected " + std::string(expected));
    }
    return *value;
  }

  int IntOr(std::string_view key, int fallback, int min, int max = kIntMax) const {
    const json* value = Find(key);
    return value ? ReadInt(*value, PathOf(key), min, max) : fallback;
  }

  double NumberOr(std::string_view key, double fallback, Sign sign) const {
    const json* value = Find(key);
    return value ? ReadNumber(*value, PathOf(key), sign) : fallback;
  }

  bool BoolOr(std::string_view key, bool fallback) const {
    const json* value = Find(key);
    return value ? ReadBool(*value, PathOf(key)) : fallback;
  }

 private:
  const json& value_;
  std::string path_;
};

const json& ArrayAt(const json& value, const std::string& path);
std::vector<Element> ReadElementArray(const json& value, const std::string& path);
// The value of `key`, one of `allowed`; `fallback` when the key is absent.
std::string OneOf(const Section& section, std::string_view key, const std::string& fallback,
                  std::initializer_list<std::string_view> allowed);

}  // namespace dca::config_parsing
