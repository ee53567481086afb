// libFuzzer target for the wire decoder (tests/fuzz/README.md). Decode faces bytes from any peer
// that completed the handshake, so it must never crash, hang or throw anything but WireError,
// and what it accepts must survive a round trip: a message re-encoded and decoded again must
// encode to the same bytes, or sender and receiver could disagree about what was said.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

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

// What a decoder makes of the frame: the message as the JSON tree writes it, or the error.
template <typename DecodeFunction>
std::string Outcome(DecodeFunction decode, std::string_view frame) {
  try {
    return "ok " + dca::wire::EncodeAsJson(decode(frame));
  } catch (const dca::wire::WireError& e) {
    return std::string("error ") + e.what();
  }
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view frame(reinterpret_cast<const char*>(data), size);
  // Decode reads the hot frames (result, job, ack) directly and leaves everything else to the
  // JSON tree (DecodeAsJson); the two must agree on every frame, message or error.
  const std::string direct = Outcome(dca::wire::Decode, frame);
  const std::string tree = Outcome(dca::wire::DecodeAsJson, frame);
  if (direct != tree) {
    RoundTripFailure(direct, tree, "the direct reader and the JSON tree disagree");
  }
  dca::wire::Message message;
  try {
    message = dca::wire::Decode(frame);
  } catch (const dca::wire::WireError&) {
    // Rejected input is the expected outcome for most bytes. Any other exception escapes and
    // libFuzzer reports it as a crash, since Decode promises to throw nothing else.
    return 0;
  }

  const std::string first = dca::wire::Encode(message);
  dca::wire::Message again;
  try {
    again = dca::wire::Decode(first);
  } catch (const dca::wire::WireError& e) {
    RoundTripFailure(first, e.what(), "re-encoded message no longer decodes");
  }
  if (again.index() != message.index()) {
    RoundTripFailure(first, dca::wire::Encode(again), "message type changed");
  }
  const std::string second = dca::wire::Encode(again);
  if (second != first) {
    RoundTripFailure(first, second, "encoding changed");
  }
  return 0;
}
