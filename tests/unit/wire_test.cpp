#include "common/wire/messages.h"

#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <limits>
#include <random>

namespace dca::wire {
namespace {

TEST(Wire, RoundTripsEveryMessage) {
  MatchJob match;
  match.test = 12;
  match.opponent = 1;
  match.game_index = 77;
  match.seed = 2147483647;
  match.side = Side::kRight;
  match.design = DesignPoint({2, 3, 5, 4, 8, 10, 11, 9, 6, 7});
  const std::vector<Message> messages = {
      Hello{1, "node7:123", "node7", 123, {"surrogate"}},
      Welcome{1, "demo", {{"kind", "surrogate"}}, 1000, 5},
      Refuse{"worker speaks protocol 2, this master speaks protocol 1"},
      Ready{4},
      Ready{4, 8},
      Job{42, 2, "3f2a9c", match},
      Result{42, 2, "3f2a9c", GameOutcome{1, 4, 61.5}, std::nullopt},
      Result{43, 1, "3f2a9c", std::nullopt, Failure{"timeout", "no end after 900 s"}},
      Ack{{42, 43}},
      Heartbeat{},
      Stop{"the search is finished"},
      Bye{},
      Cancel{{7, 9}}};
  for (const Message& m : messages) {
    const std::string frame = Encode(m);
    const Message back = Decode(frame);
    EXPECT_EQ(back.index(), m.index()) << frame;
    EXPECT_EQ(Encode(back), frame);
  }
  const Job job = std::get<Job>(Decode(Encode(Job{42, 2, "3f2a9c", match})));
  EXPECT_EQ(job.match.design, match.design);
  EXPECT_EQ(job.match.seed, match.seed);
  EXPECT_EQ(job.match.side, Side::kRight);
}

TEST(Wire, TheDirectJobEncoderWritesWhatTheJsonTreeWould) {
  MatchJob match;
  match.design = DesignPoint({11, 2, 3, 10, 9, 6, 4, 5, 7, 8});
  for (const int64_t id : {int64_t{0}, int64_t{1}, int64_t{657000}, INT64_MAX}) {
    for (const uint64_t seed : {uint64_t{0}, uint64_t{2147483647}, UINT64_MAX}) {
      match.test = id / 2;
      match.opponent = static_cast<int>(id % 3);
      match.game_index = static_cast<int>(id % 100000);
      match.seed = seed;
      match.side = seed % 2 == 0 ? Side::kLeft : Side::kRight;
      const Job job{id, static_cast<int>(id % 7) + 1, "0123456789abcdef0123456789ABCDEF", match};
      EXPECT_EQ(Encode(job), EncodeAsJson(job));
    }
  }
  match.design = DesignPoint({-1, 0, 2147483647});
  EXPECT_EQ(Encode(Job{5, 1, "3f2a9c", match}), EncodeAsJson(Job{5, 1, "3f2a9c", match}));
  match.design = DesignPoint();
  EXPECT_EQ(Encode(Job{5, 1, "3f2a9c", match}), EncodeAsJson(Job{5, 1, "3f2a9c", match}));
}

TEST(Wire, ReadyCarriesPrefetchOnlyWhenThereIsOne) {
  // A worker without prefetch sends what workers before it did, and their frames mean 0.
  EXPECT_EQ(Encode(Ready{4}), R"({"slots":4,"type":"ready"})");
  EXPECT_EQ(std::get<Ready>(Decode(R"({"type": "ready", "slots": 4})")).prefetch, 0);
  const Ready ready = std::get<Ready>(Decode(Encode(Ready{4, 12})));
  EXPECT_EQ(ready.slots, 4);
  EXPECT_EQ(ready.prefetch, 12);
}

// `decode` (Decode or DecodeFrame) rejects the frame with an error that says `fragment`.
template <typename DecodeFunction>
void ExpectErrorOf(DecodeFunction decode, const std::string& frame, const std::string& fragment) {
  try {
    decode(frame);
    ADD_FAILURE() << "decoded " << frame;
  } catch (const WireError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

void ExpectError(const std::string& frame, const std::string& fragment) {
  ExpectErrorOf(Decode, frame, fragment);
}

TEST(Wire, RejectsMalformedMessagesWithTheField) {
  ExpectError("not json", "not JSON");
  ExpectError(R"({"type": "cancel", "jobs": [3, -1]})", "cancel.jobs: expected job ids");
  ExpectError(R"({"type": "cancel"})", "jobs");
  ExpectError("[1,2]", "expected a JSON object");
  ExpectError(R"({"x": 1})", "\"type\"");
  ExpectError(R"({"type": "launch"})", "unknown type");
  ExpectError(R"({"type": "ready"})", "ready.slots: missing");
  ExpectError(R"({"type": "ready", "slots": "4"})", "ready.slots: expected an integer");
  ExpectError(R"({"type": "ready", "slots": 0})", "ready.slots: out of range");
  ExpectError(R"({"type": "ready", "slots": 1, "prefetch": -1})", "ready.prefetch: out of range");
  ExpectError(R"({"type": "ready", "slots": 1, "prefetch": "2"})",
              "ready.prefetch: expected an integer");
  ExpectError(R"({"type": "result", "job": 1, "attempt": 1, "lease": "ab", "lease": "ab"})",
              "exactly one of");
  ExpectError(
      R"({"type": "result", "job": 1, "attempt": 1, "lease": "ab", "outcome": {"goals_for": -1,
              "goals_against": 0, "duration_s": 1}})",
      "result.outcome.goals_for");
  ExpectError(
      R"({"type": "job", "job": 1, "attempt": 1, "lease": "ab", "test": 0, "opponent": 0, "game": 0,
              "seed": -5, "side": "left", "design": [2]})",
      "job.seed");
  ExpectError(
      R"({"type": "job", "job": 1, "attempt": 1, "lease": "ab", "test": 0, "opponent": 0, "game": 0,
              "seed": 5, "side": "up", "design": [2]})",
      "job.side");
  ExpectError(R"({"type": "ack", "jobs": [1, "x"]})", "ack.jobs");
  ExpectError(R"({"type": "result", "job": 18446744073709551615, "attempt": 1, "lease": "ab",
              "failure": {"kind": "x", "detail": ""}})",
              "result.job");
}

}  // namespace
}  // namespace dca::wire

namespace dca::wire {
namespace {

TEST(Wire, RejectsDeepNestingAndOutOfRangeElements) {
  const int depth = 200000;
  const std::string deep = R"({"type":"welcome","protocol":1,"run":"r","runner":{"a":)" +
                           std::string(depth, '[') + std::string(depth, ']') +
                           R"(},"heartbeat_ms":1,"liveness":1})";
  EXPECT_THROW(Decode(deep), WireError);
  EXPECT_THROW(Decode(R"({"type": "job", "job": 1, "attempt": 1, "test": 0, "opponent": 0,
               "game": 0, "seed": 5, "side": "left", "design": [4294967298]})"),
               WireError);
}

}  // namespace
}  // namespace dca::wire

namespace dca::wire {
namespace {

// Doubles of every kind a duration could be written as: zeros, subnormals, integers, the
// largest finite, and random ones over 40 orders of magnitude.
std::vector<double> SomeDoubles() {
  std::vector<double> values = {0.0,
                                -0.0,
                                0.1,
                                61.5,
                                1.0 / 3.0,
                                1e15,
                                1e16,
                                123456789012345678.0,
                                1e21,
                                1e-5,
                                5e-324,
                                2.2250738585072014e-308,
                                std::numeric_limits<double>::max()};
  std::mt19937_64 random(8);
  std::uniform_real_distribution<double> mantissa(0.0, 10.0);
  for (int i = 0; i < 2000; ++i) {
    values.push_back(mantissa(random) * std::pow(10.0, i % 40 - 20));
  }
  return values;
}

TEST(Wire, TheDirectEncodersWriteWhatTheJsonTreeWould) {
  for (const double duration : SomeDoubles()) {
    for (const Result& result :
         {Result{0, 1, "3f2a9c", GameOutcome{0, 0, duration}, std::nullopt},
          Result{INT64_MAX, INT_MAX, "3f2a9c", GameOutcome{1000, 7, duration}, std::nullopt},
          Result{-3, -1, "3f2a9c", GameOutcome{-2, 3, -duration}, std::nullopt}}) {
      EXPECT_EQ(Encode(result), EncodeAsJson(result)) << duration;
    }
  }
  for (const double odd :
       {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN()}) {
    const Result result{5, 1, "3f2a9c", GameOutcome{1, 2, odd}, std::nullopt};
    EXPECT_EQ(Encode(result), EncodeAsJson(result));
  }
  const Result both{5, 1, "3f2a9c", GameOutcome{1, 2, 3.0}, Failure{"x", "y"}};
  EXPECT_EQ(Encode(both), EncodeAsJson(both));
  for (const std::vector<int64_t>& ids :
       std::vector<std::vector<int64_t>>{{}, {0}, {1, 2, 3}, {INT64_MAX, -1, INT64_MIN, 657000}}) {
    EXPECT_EQ(Encode(Ack{ids}), EncodeAsJson(Ack{ids}));
    EXPECT_EQ(Encode(Cancel{ids}), EncodeAsJson(Cancel{ids}));
  }
  EXPECT_EQ(Encode(Heartbeat{}), EncodeAsJson(Heartbeat{}));
}

// What a decoder makes of a frame: the message as the tree writes it (every field, doubles to
// the bit), or the error.
template <typename DecodeFunction>
std::string Outcome(DecodeFunction decode, const std::string& frame) {
  try {
    const Message message = decode(frame);
    return std::string(TypeName(message)) + " " + EncodeAsJson(message);
  } catch (const WireError& e) {
    return std::string("error: ") + e.what();
  }
}

void ExpectDecodersAgree(const std::string& frame) {
  EXPECT_EQ(Outcome(Decode, frame), Outcome(DecodeAsJson, frame)) << "frame: " << frame;
}

// Frames of the hot path as the encoders write them.
std::vector<std::string> CanonicalFrames() {
  std::vector<std::string> frames;
  std::mt19937_64 random(3);
  const std::vector<double> durations = SomeDoubles();
  for (size_t i = 0; i < durations.size(); i += 7) {
    const int64_t id = static_cast<int64_t>(random() >> (i % 64));
    frames.push_back(
        Encode(Result{id, static_cast<int>(random() % INT_MAX) + 1, std::to_string(random()),
                      GameOutcome{static_cast<int>(random() % 1001),
                                  static_cast<int>(random() % 1001), durations[i]},
                      std::nullopt}));
  }
  MatchJob match;
  for (int i = 0; i < 200; ++i) {
    match.test = static_cast<int64_t>(random() >> (i % 64));
    match.opponent = static_cast<int>(random() % 4);
    match.game_index = static_cast<int>(random() % INT_MAX);
    match.seed = random() >> (i % 64);
    match.side = i % 2 == 0 ? Side::kLeft : Side::kRight;
    std::vector<Element> order;
    for (int e = 0; e < i % 12; ++e) {
      order.push_back(static_cast<Element>(static_cast<int64_t>(random() % 4294967296) - INT_MAX));
    }
    match.design = DesignPoint(order);
    frames.push_back(Encode(Job{i * 1000003LL, i + 1, "3f2a9c", match}));
    std::vector<int64_t> ids(static_cast<size_t>(i % 20));
    for (int64_t& id : ids) {
      id = static_cast<int64_t>(random() >> 1);
    }
    frames.push_back(Encode(Ack{ids}));
  }
  return frames;
}

TEST(Wire, TheDirectDecodersAgreeWithTheJsonTreeOnCanonicalFrames) {
  for (const std::string& frame : CanonicalFrames()) {
    ExpectDecodersAgree(frame);
  }
}

TEST(Wire, TheDirectDecodersAgreeWithTheJsonTreeOnUnusualFrames) {
  const std::string result = R"({"attempt":2,"job":42,"lease":"ab12","outcome":{"duration_s":61.5,)"
                             R"("goals_against":4,"goals_for":1},"type":"result"})";
  const std::vector<std::string> frames = {
      result,
      // Layout: whitespace, key order, a byte order mark, trailing bytes.
      " \t\r\n" + result + " \n",
      R"({ "type" : "result" , "outcome" : { "goals_for" : 1 , "goals_against" : 4 ,
          "duration_s" : 61.5 } , "job" : 42 , "attempt" : 2 , "lease" : "ab12" })",
      "\xEF\xBB\xBF" + result,
      result + "x",
      result + "{}",
      result + std::string(1, '\0'),
      // Numbers: every JSON form, and forms JSON does not have.
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":61}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":-0}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":-0.0}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":6.15E+1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":615e-1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1e400}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1e-400}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":4.9e-324}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":18446744073709551615}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":123456789012345678901234567890}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":0.10000000000000000555111512312578270211815834045410156250000001}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":-1.5}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":.5}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":5.}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":05}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":+5}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1e}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":NaN}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":"1"}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1.0,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1e0,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":-0,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1001,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":01,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":-1,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":9223372036854775807,"attempt":2147483647,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":9223372036854775808,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":99999999999999999999999,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2147483648,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":0,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":true,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":null,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      // Members: missing, extra, repeated, escaped, of another type, nested.
      R"({"type":"result","job":42,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1,"x":2}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_for":2,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"job":43,"attempt":2,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1},"extra":[1,{"a":null}]})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1},"failure":{"kind":"x","detail":""}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","failure":{"kind":"timeout","detail":"no end"}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":[1,4,1]})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1})",
      R"({"type":"res\u0075lt","job":42,"attempt":2,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"\u0074ype":"result","job":42,"attempt":2,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"Result","job":42,"attempt":2,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":5,"job":42,"attempt":2,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","type":"job","job":42,"attempt":2,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1},})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12",,"outcome":{"goals_for":1,"goals_against":4,"duration_s":1}})",
      R"({"type":"result" "job":42})",
      R"({"type":"result","job":42,"attempt":2,"lease":"ab12","outcome":{"goals_for":1,"goals_against":4,"duration_s":1}}})",
      "{\"type\":\"result\",\"job\":42,\"attempt\":2,\"lease\":\"ab12\",\"outcome\":{\"goals_for\":"
      "1,\"goals_"
      "against\":4,\"duration_s\":1},\"x\":\"\x01\"}",
      "{\"type\":\"result\",\"job\":42,\"attempt\":2,\"lease\":\"ab12\",\"outcome\":{\"goals_for\":"
      "1,\"goals_"
      "against\":4,\"duration_s\":1},\"x\":\"\xff\"}",
      R"({})",
      R"([])",
      "",
      // Jobs and acks.
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2,-3]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":18446744073709551615,"side":"right","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":18446744073709551616,"side":"right","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":-0,"side":"right","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":-5,"side":"right","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"up","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[4294967298]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2147483647,-2147483648]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2147483648]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[-2147483649]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2,]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2.0]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":-1,"game":0,"seed":5,"side":"left","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":2147483648,"seed":5,"side":"left","design":[2]})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left"})",
      R"({"type":"job","job":1,"attempt":1,"lease":"ab12","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2],"jobs":[1]})",
      R"({"type":"ack","jobs":[]})",
      R"({"type":"ack","jobs":[1, 2 ,3]})",
      R"({"type":"ack","jobs":[1,-2]})",
      R"({"type":"ack","jobs":[9223372036854775807]})",
      R"({"type":"ack","jobs":[9223372036854775808]})",
      R"({"type":"ack","jobs":[1,"x"]})",
      R"({"type":"ack","jobs":[[1]]})",
      R"({"type":"ack","jobs":{}})",
      R"({"type":"ack"})",
      R"({"type":"ack","jobs":[1],"design":[2]})",
      R"({"type":"cancel","jobs":[1,2]})",
      R"({"type":"heartbeat"})",
  };
  for (const std::string& frame : frames) {
    ExpectDecodersAgree(frame);
  }
  // The fast path takes the frames it should, and they decode as the tree does.
  EXPECT_EQ(std::get<Result>(Decode(frames[1])).outcome->duration_s, 61.5);
}

// Calls `check` on every one-byte deletion of `frame`, and every replacement and insertion of
// one of `bytes`; returns how many frames that was.
int ForEachMutation(const std::string& frame, const std::string& bytes,
                    void (*check)(const std::string&)) {
  int mutations = 0;
  for (size_t at = 0; at <= frame.size(); ++at) {
    if (at < frame.size()) {
      check(frame.substr(0, at) + frame.substr(at + 1));
      ++mutations;
    }
    for (const char byte : bytes) {
      if (at < frame.size()) {
        std::string replaced = frame;
        replaced[at] = byte;
        check(replaced);
        ++mutations;
      }
      check(frame.substr(0, at) + byte + frame.substr(at));
      ++mutations;
    }
  }
  return mutations;
}

TEST(Wire, TheDirectDecodersAgreeWithTheJsonTreeOnMutatedFrames) {
  // Every one-byte deletion, replacement and insertion of bytes that matter to the readers, in
  // one frame of each kind the direct readers take.
  MatchJob match;
  match.test = 52;
  match.opponent = 2;
  match.game_index = 2999;
  match.seed = 1234567890123;
  match.design = DesignPoint({2, 3, 5, 4, 8, 10, 11, 9, 6, 7});
  const std::vector<std::string> frames = {
      Encode(Result{657000, 1, "3f2a9c", GameOutcome{3, 1, 0.0}, std::nullopt}),
      Encode(Result{12, 2, "3f2a9c", GameOutcome{0, 10, 61.25}, std::nullopt}),
      Encode(Job{657000, 1, "3f2a9c", match}), Encode(Ack{{657000, 657001, 9}})};
  const std::string bytes = std::string("09-+.eE\"\\,:}]{[ \tx") + '\0';
  int mutations = 0;
  for (const std::string& frame : frames) {
    mutations += ForEachMutation(frame, bytes, ExpectDecodersAgree);
  }
  EXPECT_GT(mutations, 10000);
}

TEST(Wire, JobsAndResultsCarryTheirLeaseTokenAndNeedOne) {
  EXPECT_EQ(kProtocolVersion, 2);
  MatchJob match;
  match.design = DesignPoint({2, 3});
  const Job job = std::get<Job>(Decode(Encode(Job{7, 3, "9f86d081884c7d65", match})));
  EXPECT_EQ(job.lease, "9f86d081884c7d65");
  const Result result = ResultFor(job);
  EXPECT_EQ(result.job, 7);
  EXPECT_EQ(result.attempt, 3);
  EXPECT_EQ(result.lease, "9f86d081884c7d65");
  EXPECT_FALSE(result.outcome || result.failure);
  // A token the direct writer cannot copy as it is goes through the tree, escaped.
  const Result escaped{7, 3, "a\"b\\c\u00e9", GameOutcome{1, 0, 2.5}, std::nullopt};
  EXPECT_EQ(Encode(escaped), EncodeAsJson(escaped));
  EXPECT_EQ(std::get<Result>(Decode(Encode(escaped))).lease, escaped.lease);

  ExpectError(
      R"({"type":"result","job":1,"attempt":1,"outcome":{"goals_for":1,"goals_against":0,"duration_s":1}})",
      "result.lease: missing");
  ExpectError(
      R"({"type":"job","job":1,"attempt":1,"test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2]})",
      "job.lease: missing");
  ExpectError(
      R"({"type":"result","job":1,"attempt":1,"lease":"","failure":{"kind":"x","detail":""}})",
      "result.lease: expected a token of 1 to 64 characters");
  ExpectError(R"({"type":"result","job":1,"attempt":1,"lease":")" + std::string(65, 'a') +
                  R"(","failure":{"kind":"x","detail":""}})",
              "result.lease: expected a token of 1 to 64 characters");
  ExpectError(
      R"({"type":"result","job":1,"attempt":1,"lease":5,"failure":{"kind":"x","detail":""}})",
      "result.lease: expected a string");
  for (const std::string& lease :
       {std::string(64, 'f'), std::string(65, 'f'), std::string("\\u0041"), std::string("\xc3\xa9"),
        std::string("\xff"), std::string("a b")}) {
    ExpectDecodersAgree(R"({"type":"result","job":1,"attempt":1,"lease":")" + lease +
                        R"(","outcome":{"goals_for":1,"goals_against":0,"duration_s":1}})");
    ExpectDecodersAgree(R"({"type":"job","job":1,"attempt":1,"lease":")" + lease +
                        R"(","test":0,"opponent":0,"game":0,"seed":5,"side":"left","design":[2]})");
  }
}

TEST(Wire, HelloAndWelcomeSayTheyReadBatchesOnlyWhenTheyDo) {
  // A peer that reads no batches sends what peers before batches did, and their frames mean no.
  Hello hello{1, "w", "h", 1, {"surrogate"}};
  EXPECT_EQ(Encode(hello).find("batches"), std::string::npos);
  EXPECT_FALSE(std::get<Hello>(Decode(Encode(hello))).batches);
  hello.batches = true;
  EXPECT_NE(Encode(hello).find(R"("batches":true)"), std::string::npos);
  EXPECT_TRUE(std::get<Hello>(Decode(Encode(hello))).batches);
  Welcome welcome{1, "demo", {{"kind", "surrogate"}}, 1000, 5};
  EXPECT_EQ(Encode(welcome).find("batches"), std::string::npos);
  welcome.batches = true;
  EXPECT_TRUE(std::get<Welcome>(Decode(Encode(welcome))).batches);
  ExpectError(R"({"type": "hello", "protocol": 1, "worker": "w", "host": "h", "pid": 1,
              "runners": [], "batches": 1})",
              "hello.batches: expected true or false");
}

TEST(Wire, ABatchFrameCarriesItsMessagesInOrder) {
  MatchJob match;
  match.design = DesignPoint({2, 3, 5, 4});
  const std::vector<Message> messages = {
      Ack{{41}},
      Job{42, 1, "3f2a9c", match},
      Job{43, 2, "3f2a9c", match},
      Result{42, 1, "3f2a9c", GameOutcome{1, 4, 61.5}, std::nullopt},
      Result{43, 2, "3f2a9c", std::nullopt, Failure{"timeout", "no end after 900 s"}},
      Heartbeat{},
      Welcome{1, "demo", {{"kind", "surrogate"}}, 1000, 5, true}};
  const std::string frame = EncodeFrame(messages);
  ASSERT_EQ(frame.front(), '[');
  const std::vector<Message> back = DecodeFrame(frame);
  ASSERT_EQ(back.size(), messages.size());
  for (size_t i = 0; i < messages.size(); ++i) {
    EXPECT_EQ(Encode(back[i]), Encode(messages[i])) << i;
  }
  // One message is a frame of its own, which a peer from before batches reads.
  EXPECT_EQ(EncodeFrame({messages[1]}), Encode(messages[1]));
  ASSERT_EQ(DecodeFrame(Encode(messages[1])).size(), 1u);
  EXPECT_THROW(EncodeFrame({}), std::invalid_argument);
  // What each side sends: one batch to a peer that reads them, one frame per message otherwise.
  EXPECT_EQ(EncodeFrames(messages, true), std::vector<std::string>{frame});
  const std::vector<std::string> singles = EncodeFrames(messages, false);
  ASSERT_EQ(singles.size(), messages.size());
  for (size_t i = 0; i < messages.size(); ++i) {
    EXPECT_EQ(singles[i], Encode(messages[i])) << i;
  }
  EXPECT_TRUE(EncodeFrames({}, true).empty());
}

TEST(Wire, RejectsMalformedBatchesNamingTheMessage) {
  const std::string ack = R"({"type":"ack","jobs":[1]})";
  ExpectErrorOf(DecodeFrame, "[]", "batch: empty");
  ExpectErrorOf(DecodeFrame, "[1]", "batch[0]: message: expected a JSON object");
  ExpectErrorOf(DecodeFrame, "[[" + ack + "]]", "batch[0]: message: expected a JSON object");
  ExpectErrorOf(DecodeFrame, "[" + ack + "," + ack + R"(,{"type":"ready"}])",
                "batch[2]: ready.slots: missing");
  ExpectErrorOf(DecodeFrame, "[" + ack + "," + ack, "not JSON");
  ExpectErrorOf(DecodeFrame, "[" + ack + "],", "not JSON");
  // A single message decodes as it always did, errors too; Decode reads no batches.
  ExpectErrorOf(DecodeFrame, R"({"type": "ready"})", "ready.slots: missing");
  ExpectError("[" + ack + "]", "expected a JSON object");
}

// What a frame decoder makes of a frame: each message as the tree writes it, or the error.
template <typename DecodeFunction>
std::string FrameOutcome(DecodeFunction decode, const std::string& frame) {
  try {
    std::string out;
    for (const Message& message : decode(frame)) {
      out += std::string(TypeName(message)) + " " + EncodeAsJson(message) + "\n";
    }
    return out;
  } catch (const WireError& e) {
    return std::string("error: ") + e.what();
  }
}

void ExpectFrameDecodersAgree(const std::string& frame) {
  EXPECT_EQ(FrameOutcome(DecodeFrame, frame), FrameOutcome(DecodeFrameAsJson, frame))
      << "frame: " << frame;
}

TEST(Wire, TheDirectFrameDecoderAgreesWithTheJsonTreeOnBatches) {
  const std::vector<std::string> canonical = CanonicalFrames();
  for (size_t i = 0; i + 3 <= canonical.size(); i += 3) {
    ExpectFrameDecodersAgree(canonical[i]);
    ExpectFrameDecodersAgree("[" + canonical[i] + "," + canonical[i + 1] + "," + canonical[i + 2] +
                             "]");
  }
  // A batch of one message of each kind the direct reader takes, and of one it leaves to the
  // tree, mutated byte by byte around and between the messages.
  MatchJob match;
  match.design = DesignPoint({2, 3, 5});
  const std::string batch =
      EncodeFrame({Result{12, 2, "3f2a9c", GameOutcome{0, 10, 61.25}, std::nullopt},
                   Job{657000, 1, "3f2a9c", match}, Ack{{657000, 9}}, Stop{"done"}});
  EXPECT_GT(ForEachMutation(batch, ",:}]{[ \"x", ExpectFrameDecodersAgree), 3000);
}

}  // namespace
}  // namespace dca::wire
