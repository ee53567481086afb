#include "common/wire/messages.h"

#include <charconv>
#include <limits>

namespace dca::wire {

namespace {

using nlohmann::json;

// Field readers: each names the message type and field in its error.
class Reader {
 public:
  Reader(const json& object, std::string type) : object_(object), type_(std::move(type)) {}

  const json& Field(const char* name) const {
    auto it = object_.find(name);
    if (it == object_.end()) {
      throw WireError(type_ + "." + name + ": missing");
    }
    return *it;
  }
  bool Has(const char* name) const { return object_.contains(name); }

  int64_t Int(const char* name, int64_t min, int64_t max) const {
    const json& v = Field(name);
    if (!v.is_number_integer()) {
      throw WireError(type_ + "." + name + ": expected an integer");
    }
    // An unsigned value above INT64_MAX is out of every range we accept.
    if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(max)) {
      throw WireError(type_ + "." + name + ": out of range");
    }
    const int64_t x = v.get<int64_t>();
    if (x < min || x > max) {
      throw WireError(type_ + "." + name + ": out of range [" + std::to_string(min) + ", " +
                      std::to_string(max) + "]");
    }
    return x;
  }
  int SmallInt(const char* name, int min, int max = std::numeric_limits<int>::max()) const {
    return static_cast<int>(Int(name, min, max));
  }
  uint64_t Unsigned(const char* name) const {
    const json& v = Field(name);
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<int64_t>() >= 0)) {
      throw WireError(type_ + "." + name + ": expected an unsigned integer");
    }
    return v.get<uint64_t>();
  }
  double Number(const char* name) const {
    const json& v = Field(name);
    if (!v.is_number()) {
      throw WireError(type_ + "." + name + ": expected a number");
    }
    return v.get<double>();
  }
  std::string String(const char* name) const {
    const json& v = Field(name);
    if (!v.is_string()) {
      throw WireError(type_ + "." + name + ": expected a string");
    }
    return v.get<std::string>();
  }
  const json& Object(const char* name) const {
    const json& v = Field(name);
    if (!v.is_object()) {
      throw WireError(type_ + "." + name + ": expected an object");
    }
    return v;
  }
  const json& Array(const char* name) const {
    const json& v = Field(name);
    if (!v.is_array()) {
      throw WireError(type_ + "." + name + ": expected an array");
    }
    return v;
  }

 private:
  const json& object_;
  std::string type_;
};

json OutcomeJson(const GameOutcome& o) {
  return {
      {"goals_for", o.goals_for}, {"goals_against", o.goals_against}, {"duration_s", o.duration_s}};
}

struct EncodeVisitor {
  json operator()(const Hello& m) const {
    return {{"type", "hello"}, {"protocol", m.protocol}, {"worker", m.worker},
            {"host", m.host},  {"pid", m.pid},           {"runners", m.runners}};
  }
  json operator()(const Welcome& m) const {
    return {{"type", "welcome"},  {"protocol", m.protocol},         {"run", m.run},
            {"runner", m.runner}, {"heartbeat_ms", m.heartbeat_ms}, {"liveness", m.liveness}};
  }
  json operator()(const Refuse& m) const { return {{"type", "refuse"}, {"reason", m.reason}}; }
  json operator()(const Ready& m) const {
    json j = {{"type", "ready"}, {"slots", m.slots}};
    if (m.prefetch > 0) {
      j["prefetch"] = m.prefetch;  // absent for 0: what a worker before prefetch sent
    }
    return j;
  }
  json operator()(const Job& m) const {
    return {{"type", "job"},
            {"job", m.job},
            {"attempt", m.attempt},
            {"test", m.match.test},
            {"opponent", m.match.opponent},
            {"game", m.match.game_index},
            {"seed", m.match.seed},
            {"side", SideName(m.match.side)},
            {"design", m.match.design.order()}};
  }
  json operator()(const Result& m) const {
    json j = {{"type", "result"}, {"job", m.job}, {"attempt", m.attempt}};
    if (m.outcome) {
      j["outcome"] = OutcomeJson(*m.outcome);
    }
    if (m.failure) {
      j["failure"] = {{"kind", m.failure->kind}, {"detail", m.failure->detail}};
    }
    return j;
  }
  json operator()(const Ack& m) const { return {{"type", "ack"}, {"jobs", m.jobs}}; }
  json operator()(const Heartbeat&) const { return {{"type", "heartbeat"}}; }
  json operator()(const Stop& m) const { return {{"type", "stop"}, {"reason", m.reason}}; }
  json operator()(const Bye&) const { return {{"type", "bye"}}; }
  json operator()(const Cancel& m) const { return {{"type", "cancel"}, {"jobs", m.jobs}}; }
};

constexpr int64_t kMaxId = std::numeric_limits<int64_t>::max();
constexpr int kMaxDepth = 64;

// The "jobs" array of an ack or a cancel; `field` names it in errors.
std::vector<int64_t> JobIds(const Reader& r, const char* field) {
  std::vector<int64_t> ids;
  for (const json& id : r.Array("jobs")) {
    if (!id.is_number_integer() || id.get<int64_t>() < 0) {
      throw WireError(std::string(field) + ": expected job ids");
    }
    ids.push_back(id.get<int64_t>());
  }
  return ids;
}

Message DecodeObject(const json& j) {
  if (!j.is_object()) {
    throw WireError("message: expected a JSON object");
  }
  auto type_it = j.find("type");
  if (type_it == j.end() || !type_it->is_string()) {
    throw WireError("message: missing string field \"type\"");
  }
  const std::string type = type_it->get<std::string>();
  const Reader r(j, type);
  if (type == "hello") {
    Hello m;
    m.protocol = r.SmallInt("protocol", 0);
    m.worker = r.String("worker");
    m.host = r.String("host");
    m.pid = r.Int("pid", 0, kMaxId);
    for (const json& kind : r.Array("runners")) {
      if (!kind.is_string()) {
        throw WireError("hello.runners: expected strings");
      }
      m.runners.push_back(kind.get<std::string>());
    }
    return m;
  }
  if (type == "welcome") {
    Welcome m;
    m.protocol = r.SmallInt("protocol", 0);
    m.run = r.String("run");
    m.runner = r.Object("runner");
    m.heartbeat_ms = r.SmallInt("heartbeat_ms", 1);
    m.liveness = r.SmallInt("liveness", 1);
    return m;
  }
  if (type == "refuse") {
    return Refuse{r.String("reason")};
  }
  if (type == "ready") {
    return Ready{r.SmallInt("slots", 1, 100000),
                 r.Has("prefetch") ? r.SmallInt("prefetch", 0, 100000) : 0};
  }
  if (type == "job") {
    Job m;
    m.job = r.Int("job", 0, kMaxId);
    m.attempt = r.SmallInt("attempt", 1);
    m.match.test = r.Int("test", 0, kMaxId);
    m.match.opponent = r.SmallInt("opponent", 0);
    m.match.game_index = r.SmallInt("game", 0);
    m.match.seed = r.Unsigned("seed");
    const std::string side = r.String("side");
    if (side != "left" && side != "right") {
      throw WireError("job.side: expected \"left\" or \"right\"");
    }
    m.match.side = side == "left" ? Side::kLeft : Side::kRight;
    std::vector<Element> order;
    for (const json& e : r.Array("design")) {
      // get<Element>() would silently truncate 4294967298 to 2, a different design point.
      if (!e.is_number_integer() ||
          (e.is_number_unsigned() ? e.get<uint64_t>() > std::numeric_limits<Element>::max()
                                  : e.get<int64_t>() < std::numeric_limits<Element>::min() ||
                                        e.get<int64_t>() > std::numeric_limits<Element>::max())) {
        throw WireError("job.design: expected integers");
      }
      order.push_back(e.get<Element>());
    }
    m.match.design = DesignPoint(std::move(order));
    return m;
  }
  if (type == "result") {
    Result m;
    m.job = r.Int("job", 0, kMaxId);
    m.attempt = r.SmallInt("attempt", 1);
    if (r.Has("outcome") == r.Has("failure")) {
      throw WireError("result: expected exactly one of \"outcome\" and \"failure\"");
    }
    if (r.Has("outcome")) {
      const Reader o(r.Object("outcome"), "result.outcome");
      GameOutcome outcome;
      outcome.goals_for = o.SmallInt("goals_for", 0, 1000);
      outcome.goals_against = o.SmallInt("goals_against", 0, 1000);
      outcome.duration_s = o.Number("duration_s");
      if (!(outcome.duration_s >= 0.0)) {
        throw WireError("result.outcome.duration_s: expected a number >= 0");
      }
      m.outcome = outcome;
    } else {
      const Reader f(r.Object("failure"), "result.failure");
      m.failure = Failure{f.String("kind"), f.String("detail")};
    }
    return m;
  }
  if (type == "ack") {
    return Ack{JobIds(r, "ack.jobs")};
  }
  if (type == "cancel") {
    return Cancel{JobIds(r, "cancel.jobs")};
  }
  if (type == "heartbeat") {
    return Heartbeat{};
  }
  if (type == "stop") {
    return Stop{r.String("reason")};
  }
  if (type == "bye") {
    return Bye{};
  }
  throw WireError("message: unknown type \"" + type.substr(0, 40) + "\"");
}

}  // namespace

std::string_view SideName(Side side) {
  return side == Side::kLeft ? "left" : "right";
}

namespace {

template <typename Int>
void AppendInt(std::string& out, Int value) {
  char digits[24];
  const auto [end, ec] = std::to_chars(digits, digits + sizeof digits, value);
  out.append(digits, end);
}

// The job message written directly, byte for byte what EncodeVisitor's JSON would dump (keys in
// nlohmann's sorted order; the test in tests/unit/wire_test.cpp holds it to that). The master
// sends one per game, and building a JSON tree for it cost more than the rest of sending it.
std::string EncodeJob(const Job& m) {
  std::string out;
  out.reserve(160);
  out += "{\"attempt\":";
  AppendInt(out, m.attempt);
  out += ",\"design\":[";
  bool first = true;
  for (const Element e : m.match.design.order()) {
    if (!first) {
      out += ',';
    }
    first = false;
    AppendInt(out, e);
  }
  out += "],\"game\":";
  AppendInt(out, m.match.game_index);
  out += ",\"job\":";
  AppendInt(out, m.job);
  out += ",\"opponent\":";
  AppendInt(out, m.match.opponent);
  out += ",\"seed\":";
  AppendInt(out, m.match.seed);
  out += ",\"side\":\"";
  out += SideName(m.match.side);
  out += "\",\"test\":";
  AppendInt(out, m.match.test);
  out += ",\"type\":\"job\"}";
  return out;
}

}  // namespace

std::string Encode(const Message& message) {
  if (const auto* job = std::get_if<Job>(&message)) {
    return EncodeJob(*job);
  }
  return std::visit(EncodeVisitor{}, message).dump();
}

std::string EncodeAsJson(const Message& message) {
  return std::visit(EncodeVisitor{}, message).dump();
}

Message Decode(std::string_view frame) {
  try {
    // nlohmann parses iteratively but copies and dumps recursively, so a deeply nested value
    // (a welcome's "runner") would overflow the stack later. Real messages nest a few levels.
    const json::parser_callback_t limit_depth = [](int depth, json::parse_event_t, json&) {
      if (depth > kMaxDepth) {
        throw WireError("message: nested deeper than " + std::to_string(kMaxDepth) + " levels");
      }
      return true;
    };
    return DecodeObject(json::parse(frame.begin(), frame.end(), limit_depth));
  } catch (const WireError&) {
    throw;
  } catch (const json::exception& e) {
    throw WireError(std::string("not JSON: ") + e.what());
  } catch (const std::exception& e) {
    throw WireError(std::string("malformed: ") + e.what());
  }
}

std::string_view TypeName(const Message& message) {
  static constexpr std::string_view kNames[] = {"hello", "welcome", "refuse", "ready",
                                                "job",   "result",  "ack",    "heartbeat",
                                                "stop",  "bye",     "cancel"};
  return kNames[message.index()];
}

}  // namespace dca::wire
