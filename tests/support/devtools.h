// Headless Chromium for the tests of web pages: found on the machine, and driven over the
// DevTools protocol through a pipe (--remote-debugging-pipe), so a page stays open while a test
// reads its DOM again and again and can watch it change without a reload.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

namespace dca::testing {

// $DCA_CHROMIUM if set (a path or a name on PATH), else the Debian package's chromium;
// `looked_for` says where it looked, for a skip message.
std::optional<std::string> FindChromium(std::string& looked_for);

class DevToolsBrowser {
 public:
  // Starts `binary` headless with a fresh profile and a window of `width` x `height`. Throws
  // std::runtime_error if it does not answer.
  DevToolsBrowser(const std::string& binary, int width, int height);
  // Closes the browser; kills it if it does not go.
  ~DevToolsBrowser();
  DevToolsBrowser(const DevToolsBrowser&) = delete;
  DevToolsBrowser& operator=(const DevToolsBrowser&) = delete;

  // Opens `url` in the tab and waits for its load event. Throws std::runtime_error on a timeout
  // or when the page cannot be loaded.
  void Open(const std::string& url, std::chrono::milliseconds timeout = std::chrono::seconds(30));
  // The value of a JavaScript expression in the page: strings, numbers, booleans, arrays,
  // objects. Throws std::runtime_error when it throws.
  nlohmann::json Evaluate(const std::string& expression);
  // Evaluates `expression` every 200 ms until it is true; false if `timeout` passes first.
  bool WaitFor(const std::string& expression, std::chrono::milliseconds timeout);
  // A PNG of the whole page at the window's width, as tall as the page is.
  void Screenshot(const std::string& png_file);

 private:
  // Sends a command (to the tab unless `to_browser`) and returns its result; events that arrive
  // meanwhile are kept in `events_` for WaitForEvent.
  nlohmann::json Call(const std::string& method,
                      const nlohmann::json& params = nlohmann::json::object(),
                      bool to_browser = false,
                      std::chrono::milliseconds timeout = std::chrono::seconds(30));
  void WaitForEvent(const std::string& method, std::chrono::milliseconds timeout);
  // The next message, or nullopt after `timeout`.
  std::optional<nlohmann::json> Read(std::chrono::milliseconds timeout);

  TempDir profile_;
  pid_t pid_ = -1;
  int to_browser_ = -1;
  int from_browser_ = -1;
  std::string buffer_;
  int next_id_ = 1;
  std::string session_;
  int width_ = 0, height_ = 0;
  std::vector<nlohmann::json> events_;
};

}  // namespace dca::testing
