// The whole codec in one file, over 700 lines on purpose: the direct writers and reader of the
// hot path must give byte for byte what the JSON tree gives (tests/unit/wire_test.cpp holds them
// to it), so each message's fields are read and written side by side here, and a change to a
// message is made to both at once.
#include "common/wire/messages.h"

#include <algorithm>
#include <charconv>
#include <cmath>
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
  bool Bool(const char* name) const {
    const json& v = Field(name);
    if (!v.is_boolean()) {
      throw WireError(type_ + "." + name + ": expected true or false");
    }
    return v.get<bool>();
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
    json j = {{"type", "hello"}, {"protocol", m.protocol}, {"worker", m.worker},
              {"host", m.host},  {"pid", m.pid},           {"runners", m.runners}};
    if (m.batches) {
      j["batches"] = true;  // absent for false: what a worker before batches sent
    }
    return j;
  }
  json operator()(const Welcome& m) const {
    json j = {{"type", "welcome"},  {"protocol", m.protocol},         {"run", m.run},
              {"runner", m.runner}, {"heartbeat_ms", m.heartbeat_ms}, {"liveness", m.liveness}};
    if (m.batches) {
      j["batches"] = true;
    }
    return j;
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
            {"lease", m.lease},
            {"test", m.match.test},
            {"opponent", m.match.opponent},
            {"game", m.match.game_index},
            {"seed", m.match.seed},
            {"side", SideName(m.match.side)},
            {"design", m.match.design.order()}};
  }
  json operator()(const Result& m) const {
    json j = {{"type", "result"}, {"job", m.job}, {"attempt", m.attempt}, {"lease", m.lease}};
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

// A lease token as the messages carry it: a string of 1 to kMaxLeaseLength bytes.
bool IsLeaseToken(std::string_view text) {
  return !text.empty() && text.size() <= kMaxLeaseLength;
}

std::string LeaseToken(const Reader& r, const std::string& type) {
  std::string lease = r.String("lease");
  if (!IsLeaseToken(lease)) {
    throw WireError(type + ".lease: expected a token of 1 to " + std::to_string(kMaxLeaseLength) +
                    " characters");
  }
  return lease;
}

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
    m.batches = r.Has("batches") && r.Bool("batches");
    return m;
  }
  if (type == "welcome") {
    Welcome m;
    m.protocol = r.SmallInt("protocol", 0);
    m.run = r.String("run");
    m.runner = r.Object("runner");
    m.heartbeat_ms = r.SmallInt("heartbeat_ms", 1);
    m.liveness = r.SmallInt("liveness", 1);
    m.batches = r.Has("batches") && r.Bool("batches");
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
    m.lease = LeaseToken(r, "job");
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
    m.lease = LeaseToken(r, "result");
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

Result ResultFor(const Job& job) {
  Result result;
  result.job = job.job;
  result.attempt = job.attempt;
  result.lease = job.lease;
  return result;
}

namespace {

// A token the direct writers copy as it is: letters and digits only, which JSON never escapes
// (the master's tokens are hex). Anything else goes through the tree, which escapes it.
bool IsPlainToken(std::string_view text) {
  return std::all_of(text.begin(), text.end(), [](char c) {
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
  });
}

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
  out += ",\"lease\":\"";
  out += m.lease;
  out += "\",\"opponent\":";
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

// A result with an outcome, written directly like the job: the worker sends one per game. The
// duration is formatted by the function nlohmann's dump uses for every double, so the bytes are
// the tree's (a non-finite one, which the tree writes as null, never comes here).
std::string EncodeOutcomeResult(const Result& m) {
  std::string out;
  out.reserve(112);
  out += "{\"attempt\":";
  AppendInt(out, m.attempt);
  out += ",\"job\":";
  AppendInt(out, m.job);
  out += ",\"lease\":\"";
  out += m.lease;
  out += "\",\"outcome\":{\"duration_s\":";
  char number[64];
  out.append(number,
             nlohmann::detail::to_chars(number, number + sizeof number, m.outcome->duration_s));
  out += ",\"goals_against\":";
  AppendInt(out, m.outcome->goals_against);
  out += ",\"goals_for\":";
  AppendInt(out, m.outcome->goals_for);
  out += "},\"type\":\"result\"}";
  return out;
}

// An ack or a cancel: {"jobs":[...],"type":"..."}, sent once per commit to each worker.
std::string EncodeJobIds(const std::vector<int64_t>& jobs, std::string_view type) {
  std::string out;
  out.reserve(32 + 8 * jobs.size());
  out += "{\"jobs\":[";
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (i > 0) {
      out += ',';
    }
    AppendInt(out, jobs[i]);
  }
  out += "],\"type\":\"";
  out += type;
  out += "\"}";
  return out;
}

}  // namespace

std::string Encode(const Message& message) {
  if (const auto* job = std::get_if<Job>(&message); job != nullptr && IsPlainToken(job->lease)) {
    return EncodeJob(*job);
  }
  if (const auto* result = std::get_if<Result>(&message);
      result != nullptr && result->outcome && !result->failure &&
      std::isfinite(result->outcome->duration_s) && IsPlainToken(result->lease)) {
    return EncodeOutcomeResult(*result);
  }
  if (const auto* ack = std::get_if<Ack>(&message)) {
    return EncodeJobIds(ack->jobs, "ack");
  }
  if (const auto* cancel = std::get_if<Cancel>(&message)) {
    return EncodeJobIds(cancel->jobs, "cancel");
  }
  if (std::holds_alternative<Heartbeat>(message)) {
    return R"({"type":"heartbeat"})";
  }
  return std::visit(EncodeVisitor{}, message).dump();
}

std::string EncodeAsJson(const Message& message) {
  return std::visit(EncodeVisitor{}, message).dump();
}

namespace {

// The frames the hot path carries (a result with an outcome, a job, an ack) read without a JSON
// tree: the master decodes a result per game and the worker a job per game, and nlohmann's
// parse (a std::map per object, a string per key) cost more than everything else of handling
// them. The reader accepts only a plain subset of JSON: an object of known keys, each once,
// with integers, numbers, arrays of integers, one nested outcome object and strings without
// escapes, or a batch array of such objects, whitespace anywhere JSON allows it. Whatever it
// does not recognise, and every frame that fails a check, is left to the tree (the TryDecode
// functions return false), so what a frame decodes to and every error message stay the
// tree's; tests/unit/wire_test.cpp holds the two to that on many frames.
class DirectReader {
 public:
  explicit DirectReader(std::string_view frame)
      : at_(frame.data()), end_(frame.data() + frame.size()) {}

  void SkipSpace() {
    while (at_ != end_ && (*at_ == ' ' || *at_ == '\n' || *at_ == '\r' || *at_ == '\t')) {
      ++at_;
    }
  }
  // Skips whitespace, then takes `c` if it comes next.
  bool Take(char c) {
    SkipSpace();
    if (at_ != end_ && *at_ == c) {
      ++at_;
      return true;
    }
    return false;
  }
  bool AtEnd() {
    SkipSpace();
    return at_ == end_;
  }
  // A string without escapes, as its raw bytes (only ever compared with known ASCII names).
  bool String(std::string_view& text) {
    if (!Take('"')) {
      return false;
    }
    const char* start = at_;
    while (at_ != end_ && *at_ != '"') {
      if (*at_ == '\\' || static_cast<unsigned char>(*at_) < 0x20) {
        return false;
      }
      ++at_;
    }
    if (at_ == end_) {
      return false;
    }
    text = std::string_view(start, static_cast<size_t>(at_ - start));
    ++at_;
    return true;
  }
  // An object key and its colon.
  bool Key(std::string_view& key) { return String(key) && Take(':'); }
  // A JSON integer, -?(0|[1-9][0-9]*), that fits an int64_t and ends where a value ends (a
  // fraction or exponent makes it a float, which the tree rejects or converts).
  bool Int(int64_t& value) {
    SkipSpace();
    const bool negative = at_ != end_ && *at_ == '-';
    if (negative) {
      ++at_;
    }
    uint64_t magnitude = 0;
    if (!Digits(magnitude) || !AtValueEnd()) {
      return false;
    }
    const uint64_t limit = negative ? uint64_t{1} << 63 : uint64_t{INT64_MAX};
    if (magnitude > limit) {
      return false;
    }
    value = negative ? static_cast<int64_t>(0 - magnitude) : static_cast<int64_t>(magnitude);
    return true;
  }
  // A JSON integer without a sign that fits a uint64_t.
  bool Unsigned(uint64_t& value) {
    SkipSpace();
    return Digits(value) && AtValueEnd();
  }
  // A JSON number: an integer as the tree converts it (to double from int64_t), a fraction or
  // exponent through from_chars, which rounds correctly like the strtod nlohmann uses.
  bool Number(double& value) {
    SkipSpace();
    const char* start = at_;
    if (at_ != end_ && *at_ == '-') {
      ++at_;
    }
    const char* integer_start = at_;
    if (!SkipDigits() || (*integer_start == '0' && at_ - integer_start > 1)) {
      return false;
    }
    bool is_float = false;
    if (at_ != end_ && *at_ == '.') {
      ++at_;
      if (!SkipDigits()) {
        return false;
      }
      is_float = true;
    }
    if (at_ != end_ && (*at_ == 'e' || *at_ == 'E')) {
      ++at_;
      if (at_ != end_ && (*at_ == '+' || *at_ == '-')) {
        ++at_;
      }
      if (!SkipDigits()) {
        return false;
      }
      is_float = true;
    }
    if (!AtValueEnd()) {
      return false;
    }
    if (!is_float) {
      at_ = start;
      int64_t integer = 0;
      if (!Int(integer)) {
        return false;  // beyond int64_t: an unsigned or a float in the tree
      }
      value = static_cast<double>(integer);
      return true;
    }
    const auto [end, ec] = std::from_chars(start, at_, value, std::chars_format::general);
    return ec == std::errc() && end == at_ && std::isfinite(value);
  }

 private:
  // Decimal digits without a leading zero (a lone 0 is fine), at most what a uint64_t holds.
  bool Digits(uint64_t& value) {
    const char* start = at_;
    value = 0;
    while (at_ != end_ && *at_ >= '0' && *at_ <= '9') {
      const auto digit = static_cast<uint64_t>(*at_ - '0');
      if (value > (UINT64_MAX - digit) / 10) {
        return false;
      }
      value = value * 10 + digit;
      ++at_;
    }
    return at_ != start && !(*start == '0' && at_ - start > 1);
  }
  bool SkipDigits() {
    const char* start = at_;
    while (at_ != end_ && *at_ >= '0' && *at_ <= '9') {
      ++at_;
    }
    return at_ != start;
  }
  // What may follow a number in JSON: whitespace, a separator, the end of a container.
  bool AtValueEnd() const {
    if (at_ == end_) {
      return true;
    }
    const char c = *at_;
    return c == ',' || c == '}' || c == ']' || c == ' ' || c == '\n' || c == '\r' || c == '\t';
  }

  const char* at_;
  const char* end_;
};

// The members the direct reader knows, as bits of a mask of those seen.
enum Member : unsigned {
  kType = 1u << 0,
  kJob = 1u << 1,
  kAttempt = 1u << 2,
  kTest = 1u << 3,
  kOpponent = 1u << 4,
  kGame = 1u << 5,
  kSeed = 1u << 6,
  kSide = 1u << 7,
  kDesign = 1u << 8,
  kOutcome = 1u << 9,
  kJobs = 1u << 10,
  kLease = 1u << 11,
};

struct DirectFields {
  unsigned seen = 0;
  std::string_view type, side, lease;
  int64_t job = 0, attempt = 0, test = 0, opponent = 0, game = 0;
  uint64_t seed = 0;
  std::vector<int64_t> integers;  // design or jobs
  int64_t goals_for = 0, goals_against = 0;
  double duration_s = 0;
};

bool InRange(int64_t value, int64_t min, int64_t max) {
  return value >= min && value <= max;
}

bool ReadIntegers(DirectReader& in, std::vector<int64_t>& values) {
  if (!in.Take('[')) {
    return false;
  }
  if (in.Take(']')) {
    return true;
  }
  do {
    int64_t value = 0;
    if (!in.Int(value)) {
      return false;
    }
    values.push_back(value);
  } while (in.Take(','));
  return in.Take(']');
}

bool ReadOutcome(DirectReader& in, DirectFields& f) {
  if (!in.Take('{')) {
    return false;
  }
  unsigned seen = 0;
  do {
    std::string_view key;
    if (!in.Key(key)) {
      return false;
    }
    unsigned bit = 0;
    bool ok = false;
    if (key == "goals_for") {
      bit = 1;
      ok = in.Int(f.goals_for);
    } else if (key == "goals_against") {
      bit = 2;
      ok = in.Int(f.goals_against);
    } else if (key == "duration_s") {
      bit = 4;
      ok = in.Number(f.duration_s);
    }
    if (!ok || (seen & bit) != 0) {
      return false;
    }
    seen |= bit;
  } while (in.Take(','));
  return seen == 7 && in.Take('}');
}

bool ReadMember(DirectReader& in, std::string_view key, DirectFields& f) {
  unsigned bit = 0;
  bool ok = false;
  if (key == "type") {
    bit = kType;
    ok = in.String(f.type);
  } else if (key == "job") {
    bit = kJob;
    ok = in.Int(f.job);
  } else if (key == "attempt") {
    bit = kAttempt;
    ok = in.Int(f.attempt);
  } else if (key == "outcome") {
    bit = kOutcome;
    ok = ReadOutcome(in, f);
  } else if (key == "test") {
    bit = kTest;
    ok = in.Int(f.test);
  } else if (key == "opponent") {
    bit = kOpponent;
    ok = in.Int(f.opponent);
  } else if (key == "game") {
    bit = kGame;
    ok = in.Int(f.game);
  } else if (key == "seed") {
    bit = kSeed;
    ok = in.Unsigned(f.seed);
  } else if (key == "side") {
    bit = kSide;
    ok = in.String(f.side);
  } else if (key == "lease") {
    bit = kLease;
    ok = in.String(f.lease);
  } else if (key == "design" || key == "jobs") {
    bit = key == "design" ? kDesign : kJobs;
    ok = (f.seen & (kDesign | kJobs)) == 0 && ReadIntegers(in, f.integers);
  }
  if (!ok || (f.seen & bit) != 0) {
    return false;  // an unknown key, a value out of the subset, or a key seen twice
  }
  f.seen |= bit;
  return true;
}

constexpr int kMaxInt = std::numeric_limits<int>::max();

// One message object from where `in` stands, leaving it after the closing brace.
bool ReadDirect(DirectReader& in, Message& message) {
  DirectFields f;
  if (!in.Take('{')) {
    return false;
  }
  do {
    std::string_view key;
    if (!in.Key(key) || !ReadMember(in, key, f)) {
      return false;
    }
  } while (in.Take(','));
  if (!in.Take('}')) {
    return false;
  }
  // A token with other bytes than letters and digits is the tree's to check (UTF-8 and all).
  if ((f.seen & kLease) != 0 && !IsPlainToken(f.lease)) {
    return false;
  }
  if (f.type == "result") {
    if (f.seen != (kType | kJob | kAttempt | kLease | kOutcome) || !IsLeaseToken(f.lease) ||
        !InRange(f.job, 0, kMaxId) || !InRange(f.attempt, 1, kMaxInt) ||
        !InRange(f.goals_for, 0, 1000) || !InRange(f.goals_against, 0, 1000) ||
        !(f.duration_s >= 0.0)) {
      return false;
    }
    message = Result{
        f.job, static_cast<int>(f.attempt), std::string(f.lease),
        GameOutcome{static_cast<int>(f.goals_for), static_cast<int>(f.goals_against), f.duration_s},
        std::nullopt};
    return true;
  }
  if (f.type == "job") {
    if (f.seen != (kType | kJob | kAttempt | kLease | kTest | kOpponent | kGame | kSeed | kSide |
                   kDesign) ||
        !IsLeaseToken(f.lease) || !InRange(f.job, 0, kMaxId) || !InRange(f.attempt, 1, kMaxInt) ||
        !InRange(f.test, 0, kMaxId) || !InRange(f.opponent, 0, kMaxInt) ||
        !InRange(f.game, 0, kMaxInt) || (f.side != "left" && f.side != "right")) {
      return false;
    }
    std::vector<Element> order;
    order.reserve(f.integers.size());
    for (const int64_t e : f.integers) {
      if (!InRange(e, std::numeric_limits<Element>::min(), std::numeric_limits<Element>::max())) {
        return false;
      }
      order.push_back(static_cast<Element>(e));
    }
    Job m;
    m.job = f.job;
    m.attempt = static_cast<int>(f.attempt);
    m.lease = std::string(f.lease);
    m.match.test = f.test;
    m.match.opponent = static_cast<int>(f.opponent);
    m.match.game_index = static_cast<int>(f.game);
    m.match.seed = f.seed;
    m.match.side = f.side == "left" ? Side::kLeft : Side::kRight;
    m.match.design = DesignPoint(std::move(order));
    message = std::move(m);
    return true;
  }
  if (f.type == "ack") {
    if (f.seen != (kType | kJobs) ||
        std::any_of(f.integers.begin(), f.integers.end(), [](int64_t id) { return id < 0; })) {
      return false;
    }
    message = Ack{std::move(f.integers)};
    return true;
  }
  return false;
}

bool TryDecodeDirect(std::string_view frame, Message& message) {
  DirectReader in(frame);
  return ReadDirect(in, message) && in.AtEnd();
}

// A frame of one message or a batch of them, all of the direct reader's subset.
bool TryDecodeFrameDirect(std::string_view frame, std::vector<Message>& messages) {
  DirectReader in(frame);
  const bool batch = in.Take('[');
  do {
    Message message;
    if (!ReadDirect(in, message)) {
      return false;
    }
    messages.push_back(std::move(message));
  } while (batch && in.Take(','));
  return (!batch || in.Take(']')) && in.AtEnd();
}

// Parses a frame into a tree and decodes it with `decode`; every failure is a WireError.
template <typename DecodeFunction>
auto DecodeTree(std::string_view frame, const DecodeFunction& decode) {
  try {
    // nlohmann parses iteratively but copies and dumps recursively, so a deeply nested value
    // (a welcome's "runner") would overflow the stack later. Real messages nest a few levels.
    const json::parser_callback_t limit_depth = [](int depth, json::parse_event_t, json&) {
      if (depth > kMaxDepth) {
        throw WireError("message: nested deeper than " + std::to_string(kMaxDepth) + " levels");
      }
      return true;
    };
    return decode(json::parse(frame.begin(), frame.end(), limit_depth));
  } catch (const WireError&) {
    throw;
  } catch (const json::exception& e) {
    throw WireError(std::string("not JSON: ") + e.what());
  } catch (const std::exception& e) {
    throw WireError(std::string("malformed: ") + e.what());
  }
}

std::vector<Message> DecodeBatchObject(const json& j) {
  if (!j.is_array()) {
    return {DecodeObject(j)};
  }
  if (j.empty()) {
    throw WireError("batch: empty");
  }
  std::vector<Message> messages;
  messages.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    try {
      messages.push_back(DecodeObject(j[i]));
    } catch (const WireError& e) {
      throw WireError("batch[" + std::to_string(i) + "]: " + e.what());
    }
  }
  return messages;
}

}  // namespace

Message Decode(std::string_view frame) {
  try {
    Message message;
    if (TryDecodeDirect(frame, message)) {
      return message;
    }
  } catch (const std::exception&) {
    // Only allocation can fail here; the tree fails the same way, as a WireError.
  }
  return DecodeAsJson(frame);
}

Message DecodeAsJson(std::string_view frame) {
  return DecodeTree(frame, DecodeObject);
}

std::string EncodeFrame(const std::vector<Message>& messages) {
  if (messages.size() == 1) {
    return Encode(messages.front());
  }
  if (messages.empty()) {
    throw std::invalid_argument("EncodeFrame: no messages");
  }
  std::string out = "[";
  for (const Message& message : messages) {
    if (out.size() > 1) {
      out += ',';
    }
    out += Encode(message);
  }
  out += ']';
  return out;
}

std::vector<std::string> EncodeFrames(const std::vector<Message>& messages,
                                      bool peer_reads_batches) {
  if (messages.empty()) {
    return {};
  }
  if (peer_reads_batches) {
    return {EncodeFrame(messages)};
  }
  std::vector<std::string> frames;
  frames.reserve(messages.size());
  for (const Message& message : messages) {
    frames.push_back(Encode(message));
  }
  return frames;
}

std::vector<Message> DecodeFrame(std::string_view frame) {
  try {
    std::vector<Message> messages;
    if (TryDecodeFrameDirect(frame, messages)) {
      return messages;
    }
  } catch (const std::exception&) {
    // Only allocation can fail here, as in Decode.
  }
  return DecodeFrameAsJson(frame);
}

std::vector<Message> DecodeFrameAsJson(std::string_view frame) {
  return DecodeTree(frame, DecodeBatchObject);
}

std::string_view TypeName(const Message& message) {
  static constexpr std::string_view kNames[] = {"hello", "welcome", "refuse", "ready",
                                                "job",   "result",  "ack",    "heartbeat",
                                                "stop",  "bye",     "cancel"};
  return kNames[message.index()];
}

}  // namespace dca::wire
