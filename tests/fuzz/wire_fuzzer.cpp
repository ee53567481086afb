// libFuzzer target for the wire decoder (tests/fuzz/README.md). DecodeFrame faces bytes from any
// peer that completed the handshake, so it must never crash, hang or throw anything but WireError,
// and what it accepts must survive a round trip: a message re-encoded and decoded again must
// encode to the same bytes, or sender and receiver could disagree about what was said.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "common/wire/messages.h"

namespace {

// Prints both encodings so a reproducer shows what drifted, then aborts so libFuzzer saves
// the input.
[[noreturn]] void RoundTripFailure(const std::string& first, const std::string& second,
                                   const char* why) {
  std::fprintf(stderr, "wire round trip: %s\n  first:  %s\n  second: %s\n", why, first.c_str(),
               second.c_str());
  std::abort();
}

}  // namespace

// What a decoder makes of the frame: each message as the JSON tree writes it, or the error.
template <typename DecodeFunction>
std::string Outcome(DecodeFunction decode, std::string_view frame) {
  try {
    std::string out = "ok";
    for (const dca::wire::Message& message : decode(frame)) {
      out += " " + dca::wire::EncodeAsJson(message);
    }
    return out;
  } catch (const dca::wire::WireError& e) {
    return std::string("error ") + e.what();
  }
}

std::vector<dca::wire::Message> One(const dca::wire::Message& message) {
  return {message};
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view frame(reinterpret_cast<const char*>(data), size);
  // The decoders read the hot frames (result, job, ack, and batches of them) directly and leave
  // everything else to the JSON tree; the two must agree on every frame, messages or error.
  const auto decode = [](std::string_view f) { return One(dca::wire::Decode(f)); };
  const auto decode_as_json = [](std::string_view f) { return One(dca::wire::DecodeAsJson(f)); };
  const std::string direct = Outcome(decode, frame);
  const std::string tree = Outcome(decode_as_json, frame);
  if (direct != tree) {
    RoundTripFailure(direct, tree, "the direct reader and the JSON tree disagree");
  }
  const std::string frame_direct = Outcome(dca::wire::DecodeFrame, frame);
  const std::string frame_tree = Outcome(dca::wire::DecodeFrameAsJson, frame);
  if (frame_direct != frame_tree) {
    RoundTripFailure(frame_direct, frame_tree, "the frame readers disagree");
  }
  std::vector<dca::wire::Message> messages;
  try {
    messages = dca::wire::DecodeFrame(frame);
  } catch (const dca::wire::WireError&) {
    // Rejected input is the expected outcome for most bytes. Any other exception escapes and
    // libFuzzer reports it as a crash, since the decoders promise to throw nothing else.
    return 0;
  }

  const std::string first = dca::wire::EncodeFrame(messages);
  std::vector<dca::wire::Message> again;
  try {
    again = dca::wire::DecodeFrame(first);
  } catch (const dca::wire::WireError& e) {
    RoundTripFailure(first, e.what(), "re-encoded frame no longer decodes");
  }
  if (again.size() != messages.size()) {
    RoundTripFailure(first, dca::wire::EncodeFrame(again), "number of messages changed");
  }
  for (size_t i = 0; i < messages.size(); ++i) {
    if (again[i].index() != messages[i].index()) {
      RoundTripFailure(first, dca::wire::EncodeFrame(again), "message type changed");
    }
  }
  const std::string second = dca::wire::EncodeFrame(again);
  if (second != first) {
    RoundTripFailure(first, second, "encoding changed");
  }
  return 0;
}
