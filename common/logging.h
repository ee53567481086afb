// Logging set-up for the binaries: spdlog to stderr, so stdout stays for data (CSV, JSON).
#pragma once

#include <string>

namespace dca {

// Level is one of trace, debug, info, warn, error. Throws std::invalid_argument otherwise.
void SetUpLogging(const std::string& level);

}  // namespace dca
