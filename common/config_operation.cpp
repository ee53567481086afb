// The sections about how a run operates rather than what it computes: transport, store and
// logging.
#include <string>

#include "common/config_fields.h"
#include "common/config_sections.h"

namespace dca::config_parsing {

TransportConfig ParseTransport(const json& value) {
  const Section transport(
      value, "transport",
      {"heartbeat_ms", "liveness", "max_attempts", "allow_failed_games", "quarantine_after"});
  TransportConfig out;
  out.heartbeat_ms = transport.IntOr("heartbeat_ms", 1000, 10);
  out.liveness = transport.IntOr("liveness", 5, 2);
  out.max_attempts = transport.IntOr("max_attempts", 3, 1);
  out.allow_failed_games = transport.BoolOr("allow_failed_games", false);
  out.quarantine_after = transport.IntOr("quarantine_after", 3, 0);
  return out;
}

std::string ParseLogging(const json& value) {
  const Section logging(value, "logging", {"level"});
  return OneOf(logging, "level", "info", {"trace", "debug", "info", "warn", "error"});
}

StoreConfig ParseStore(const json& value) {
  const Section store(value, "store", {"synchronous"});
  StoreConfig out;
  out.synchronous = OneOf(store, "synchronous", out.synchronous, {"normal", "full"});
  return out;
}

}  // namespace dca::config_parsing
