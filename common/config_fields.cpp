// The readers of JSON fields declared in common/config_fields.h: each throws a ConfigError
// naming the field's JSON path and what was expected.
#include "common/config_fields.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string_view>

namespace dca::config_parsing {

namespace {

constexpr size_t kMaxNameLength = 64;

// A field with a lower bound only reads best as ">= min" (or "<= max" when `x` overflowed);
// the rest as "between min and max".
std::string RangeText(int64_t min, int64_t max, int64_t x) {
  if (min != std::numeric_limits<int>::min() && max == kIntMax) {
    return x < min ? "must be >= " + std::to_string(min) : "must be <= " + std::to_string(max);
  }
  return "must be between " + std::to_string(min) + " and " + std::to_string(max);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Paths and messages

std::string KeyPath(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string IndexPath(const std::string& parent, size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

std::string DisplayPath(const std::string& path) {
  return path.empty() ? "(root)" : path;
}

[[noreturn]] void Fail(const std::string& path, const std::string& message) {
  throw ConfigError(path, message);
}

std::string FormatNumber(double x) {
  std::ostringstream out;
  out << x;
  std::string text = out.str();
  if (text.find_first_of(".en") == std::string::npos) {  // 'e' exponent, 'n' inf and nan
    text += ".0";
  }
  return text;
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) {
    out += (out.empty() ? "" : ", ") + item;
  }
  return out;
}

std::string ElementList(const std::vector<Element>& elements) {
  std::vector<std::string> items;
  for (Element e : elements) {
    items.push_back(std::to_string(e));
  }
  return Join(items);
}

[[noreturn]] void FailType(const std::string& path, std::string_view expected, const json& got) {
  Fail(path, "expected " + std::string(expected) + ", got " + got.type_name());
}

// ---------------------------------------------------------------------------------------------
// Scalars

std::string ReadString(const json& value, const std::string& path) {
  if (!value.is_string()) {
    FailType(path, "a string", value);
  }
  return value.get<std::string>();
}

bool ReadBool(const json& value, const std::string& path) {
  if (!value.is_boolean()) {
    FailType(path, "a boolean (true or false)", value);
  }
  return value.get<bool>();
}

double ReadNumber(const json& value, const std::string& path, Sign sign) {
  if (!value.is_number()) {
    FailType(path, "a number", value);
  }
  const double x = value.get<double>();
  if (!std::isfinite(x)) {
    Fail(path, "must be a finite number");
  }
  if (sign == Sign::kNonNegative && x < 0.0) {
    Fail(path, "must be >= 0, got " + FormatNumber(x));
  }
  if (sign == Sign::kPositive && x <= 0.0) {
    Fail(path, "must be > 0, got " + FormatNumber(x));
  }
  return x;
}

int64_t ReadInteger(const json& value, const std::string& path, int64_t min, int64_t max) {
  if (value.is_number_float()) {
    Fail(path, "expected an integer, got " + FormatNumber(value.get<double>()));
  }
  if (!value.is_number_integer()) {
    FailType(path, "an integer", value);
  }
  if (value.is_number_unsigned() &&
      value.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
    Fail(path, RangeText(min, max, max) + ", got " + std::to_string(value.get<uint64_t>()));
  }
  const int64_t x = value.get<int64_t>();
  if (x < min || x > max) {
    Fail(path, RangeText(min, max, x) + ", got " + std::to_string(x));
  }
  return x;
}

int ReadInt(const json& value, const std::string& path, int min, int max) {
  return static_cast<int>(ReadInteger(value, path, min, max));
}

uint64_t ReadUnsigned64(const json& value, const std::string& path) {
  if (value.is_number_unsigned()) {
    return value.get<uint64_t>();
  }
  if (value.is_number_integer()) {  // signed: only from a document built in code, or < 0
    const int64_t x = value.get<int64_t>();
    if (x < 0) {
      Fail(path, "must be >= 0, got " + std::to_string(x));
    }
    return static_cast<uint64_t>(x);
  }
  if (value.is_number_float()) {
    Fail(path, "expected an unsigned integer, got " + FormatNumber(value.get<double>()));
  }
  FailType(path, "an unsigned integer", value);
}

bool IsNameCharacter(char c, std::string_view extra) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
         extra.find(c) != std::string_view::npos;
}

std::string ReadName(const json& value, const std::string& path, std::string_view extra) {
  const std::string name = ReadString(value, path);
  const bool valid =
      !name.empty() && name.size() <= kMaxNameLength &&
      std::all_of(name.begin(), name.end(), [extra](char c) { return IsNameCharacter(c, extra); });
  if (!valid) {
    Fail(path, "must be 1.." + std::to_string(kMaxNameLength) + " characters of [A-Za-z0-9" +
                   std::string(extra) + "], got \"" + name + "\"");
  }
  return name;
}

// ---------------------------------------------------------------------------------------------
// Objects

const json& ArrayAt(const json& value, const std::string& path) {
  if (!value.is_array()) {
    FailType(path, "an array", value);
  }
  return value;
}

std::vector<Element> ReadElementArray(const json& value, const std::string& path) {
  std::vector<Element> out;
  const json& array = ArrayAt(value, path);
  for (size_t i = 0; i < array.size(); ++i) {
    out.push_back(ReadInt(array[i], IndexPath(path, i), std::numeric_limits<int>::min()));
  }
  return out;
}

std::string OneOf(const Section& section, std::string_view key, const std::string& fallback,
                  std::initializer_list<std::string_view> allowed) {
  const json* value = section.Find(key);
  if (value == nullptr) {
    return fallback;
  }
  const std::string path = section.PathOf(key);
  const std::string text = ReadString(*value, path);
  if (std::find(allowed.begin(), allowed.end(), text) == allowed.end()) {
    std::vector<std::string> names;
    for (std::string_view a : allowed) {
      names.push_back("\"" + std::string(a) + "\"");
    }
    Fail(path, "expected one of " + Join(names) + ", got \"" + text + "\"");
  }
  return text;
}

}  // namespace dca::config_parsing
