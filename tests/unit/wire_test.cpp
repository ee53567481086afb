#include "common/wire/messages.h"

#include <gtest/gtest.h>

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
      Job{42, 2, match},
      Result{42, 2, GameOutcome{1, 4, 61.5}, std::nullopt},
      Result{43, 1, std::nullopt, Failure{"timeout", "no end after 900 s"}},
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
  const Job job = std::get<Job>(Decode(Encode(Job{42, 2, match})));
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
      const Job job{id, static_cast<int>(id % 7) + 1, match};
      EXPECT_EQ(Encode(job), EncodeAsJson(job));
    }
  }
  match.design = DesignPoint({-1, 0, 2147483647});
  EXPECT_EQ(Encode(Job{5, 1, match}), EncodeAsJson(Job{5, 1, match}));
  match.design = DesignPoint();
  EXPECT_EQ(Encode(Job{5, 1, match}), EncodeAsJson(Job{5, 1, match}));
}

TEST(Wire, ReadyCarriesPrefetchOnlyWhenThereIsOne) {
  // A worker without prefetch sends what workers before it did, and their frames mean 0.
  EXPECT_EQ(Encode(Ready{4}), R"({"slots":4,"type":"ready"})");
  EXPECT_EQ(std::get<Ready>(Decode(R"({"type": "ready", "slots": 4})")).prefetch, 0);
  const Ready ready = std::get<Ready>(Decode(Encode(Ready{4, 12})));
  EXPECT_EQ(ready.slots, 4);
  EXPECT_EQ(ready.prefetch, 12);
}

void ExpectError(const std::string& frame, const std::string& fragment) {
  try {
    Decode(frame);
    ADD_FAILURE() << "decoded " << frame;
  } catch (const WireError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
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
  ExpectError(R"({"type": "result", "job": 1, "attempt": 1})", "exactly one of");
  ExpectError(R"({"type": "result", "job": 1, "attempt": 1, "outcome": {"goals_for": -1,
              "goals_against": 0, "duration_s": 1}})",
              "result.outcome.goals_for");
  ExpectError(R"({"type": "job", "job": 1, "attempt": 1, "test": 0, "opponent": 0, "game": 0,
              "seed": -5, "side": "left", "design": [2]})",
              "job.seed");
  ExpectError(R"({"type": "job", "job": 1, "attempt": 1, "test": 0, "opponent": 0, "game": 0,
              "seed": 5, "side": "up", "design": [2]})",
              "job.side");
  ExpectError(R"({"type": "ack", "jobs": [1, "x"]})", "ack.jobs");
  ExpectError(R"({"type": "result", "job": 18446744073709551615, "attempt": 1,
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
