#include "tests/support/devtools.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "master/report/graphviz.h"

namespace dca::testing {

namespace {

std::string Base64Decode(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z')
      return c - 'A';
    if (c >= 'a' && c <= 'z')
      return c - 'a' + 26;
    if (c >= '0' && c <= '9')
      return c - '0' + 52;
    if (c == '+')
      return 62;
    if (c == '/')
      return 63;
    return -1;
  };
  std::string out;
  int bits = 0, buffer = 0;
  for (const char c : text) {
    const int v = value(c);
    if (v < 0) {
      continue;  // padding
    }
    buffer = (buffer << 6) | v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((buffer >> bits) & 0xff);
    }
  }
  return out;
}

}  // namespace

std::optional<std::string> FindChromium(std::string& looked_for) {
  if (const char* chosen = std::getenv("DCA_CHROMIUM"); chosen && *chosen) {
    looked_for = std::string("DCA_CHROMIUM=") + chosen;
    const auto path = report::FindProgram(chosen);
    return path ? std::optional(path->string()) : std::nullopt;
  }
  looked_for = "chromium on PATH and /usr/bin/chromium";
  for (const char* name : {"chromium", "chromium-browser", "/usr/bin/chromium"}) {
    if (const auto path = report::FindProgram(name)) {
      return path->string();
    }
  }
  return std::nullopt;
}

DevToolsBrowser::DevToolsBrowser(const std::string& binary, int width, int height)
    : width_(width), height_(height) {
  ::signal(SIGPIPE, SIG_IGN);  // a browser that died is an error to report, not a signal
  int to[2], from[2];
  if (::pipe2(to, O_CLOEXEC) != 0 || ::pipe2(from, O_CLOEXEC) != 0) {
    throw std::runtime_error("cannot make the DevTools pipes");
  }
  const std::vector<std::string> args = {
      binary,
      "--headless",
      "--no-sandbox",
      "--disable-gpu",
      "--remote-debugging-pipe",
      "--no-first-run",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      "--disable-dev-shm-usage",
      "--hide-scrollbars",
      "--force-device-scale-factor=1",
      "--window-size=" + std::to_string(width) + "," + std::to_string(height),
      "--user-data-dir=" + profile_.path(),
      "about:blank"};
  const std::string log = profile_.File("chromium.log");
  pid_ = ::fork();
  if (pid_ == 0) {
    // The browser reads commands from fd 3 and writes answers to fd 4. dup2 clears
    // close-on-exec on the copies; the originals close at exec.
    const int in = ::fcntl(to[0], F_DUPFD, 10), out = ::fcntl(from[1], F_DUPFD, 10);
    ::dup2(in, 3);
    ::dup2(out, 4);
    const int sink = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(sink, 1);
    ::dup2(sink, 2);
    std::vector<char*> argv;
    for (const std::string& arg : args) {
      argv.push_back(const_cast<char*>(arg.c_str()));
    }
    argv.push_back(nullptr);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(to[0]);
  ::close(from[1]);
  to_browser_ = to[1];
  from_browser_ = from[0];
  if (pid_ < 0) {
    throw std::runtime_error("cannot start " + binary);
  }
  // The tab about:blank opened in; attached with a flat session, as all commands then go.
  const nlohmann::json targets = Call("Target.getTargets", nlohmann::json::object(), true);
  std::string target;
  for (const nlohmann::json& t : targets.at("targetInfos")) {
    if (t.at("type") == "page") {
      target = t.at("targetId");
    }
  }
  if (target.empty()) {
    target = Call("Target.createTarget", {{"url", "about:blank"}}, true).at("targetId");
  }
  session_ = Call("Target.attachToTarget", {{"targetId", target}, {"flatten", true}}, true)
                 .at("sessionId");
  Call("Page.enable");
  Call("Runtime.enable");
}

DevToolsBrowser::~DevToolsBrowser() {
  try {
    Call("Browser.close", nlohmann::json::object(), true, std::chrono::seconds(5));
  } catch (const std::exception&) {
    // killed below
  }
  ::close(to_browser_);
  ::close(from_browser_);
  for (int i = 0; i < 50; ++i) {
    if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
}

std::optional<nlohmann::json> DevToolsBrowser::Read(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (const size_t end = buffer_.find('\0'); end != std::string::npos) {
      nlohmann::json message = nlohmann::json::parse(buffer_.substr(0, end));
      buffer_.erase(0, end + 1);
      return message;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return std::nullopt;
    }
    pollfd fd{from_browser_, POLLIN, 0};
    if (::poll(&fd, 1, static_cast<int>(left.count())) <= 0) {
      continue;
    }
    char chunk[65536];
    const ssize_t n = ::read(from_browser_, chunk, sizeof chunk);
    if (n <= 0) {
      throw std::runtime_error(
          "the browser closed the DevTools pipe (log: " + profile_.File("chromium.log") + ")");
    }
    buffer_.append(chunk, static_cast<size_t>(n));
  }
}

nlohmann::json DevToolsBrowser::Call(const std::string& method, const nlohmann::json& params,
                                     bool to_browser, std::chrono::milliseconds timeout) {
  const int id = next_id_++;
  nlohmann::json command = {{"id", id}, {"method", method}, {"params", params}};
  if (!to_browser) {
    command["sessionId"] = session_;
  }
  const std::string text = command.dump() + std::string(1, '\0');
  for (size_t sent = 0; sent < text.size();) {
    const ssize_t n = ::write(to_browser_, text.data() + sent, text.size() - sent);
    if (n <= 0) {
      throw std::runtime_error("cannot send " + method + " to the browser");
    }
    sent += static_cast<size_t>(n);
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    std::optional<nlohmann::json> message = Read(std::max(left, std::chrono::milliseconds(0)));
    if (!message) {
      throw std::runtime_error(method + ": no answer from the browser");
    }
    if (!message->contains("id")) {
      events_.push_back(std::move(*message));
      continue;
    }
    if ((*message)["id"] != id) {
      continue;
    }
    if (message->contains("error")) {
      throw std::runtime_error(method + ": " + (*message)["error"].dump());
    }
    return (*message)["result"];
  }
}

void DevToolsBrowser::WaitForEvent(const std::string& method, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    for (auto it = events_.begin(); it != events_.end(); ++it) {
      if ((*it)["method"] == method) {
        events_.erase(events_.begin(), it + 1);
        return;
      }
    }
    events_.clear();
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    std::optional<nlohmann::json> message =
        left.count() > 0 ? Read(left) : std::optional<nlohmann::json>();
    if (!message) {
      throw std::runtime_error("no " + method + " within the timeout");
    }
    events_.push_back(std::move(*message));
  }
}

void DevToolsBrowser::Open(const std::string& url, std::chrono::milliseconds timeout) {
  events_.clear();
  const nlohmann::json navigated = Call("Page.navigate", {{"url", url}});
  if (navigated.contains("errorText")) {
    throw std::runtime_error("cannot open " + url + ": " + navigated["errorText"].dump());
  }
  WaitForEvent("Page.loadEventFired", timeout);
}

nlohmann::json DevToolsBrowser::Evaluate(const std::string& expression) {
  const nlohmann::json result =
      Call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}});
  if (result.contains("exceptionDetails")) {
    throw std::runtime_error("'" + expression + "' threw: " + result["exceptionDetails"].dump());
  }
  const nlohmann::json& value = result.at("result");
  return value.contains("value") ? value["value"] : nlohmann::json(nullptr);
}

bool DevToolsBrowser::WaitFor(const std::string& expression, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (Evaluate(expression) == true) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

void DevToolsBrowser::Screenshot(const std::string& png_file) {
  const nlohmann::json metrics = Call("Page.getLayoutMetrics");
  const double height = metrics.at("cssContentSize").at("height").get<double>();
  Call("Emulation.setDeviceMetricsOverride",
       {{"width", width_},
        {"height", std::max(height_, static_cast<int>(height + 0.5))},
        {"deviceScaleFactor", 1},
        {"mobile", false}});
  const nlohmann::json shot = Call("Page.captureScreenshot", {{"format", "png"}});
  Call("Emulation.clearDeviceMetricsOverride");
  std::ofstream out(png_file, std::ios::binary);
  out << Base64Decode(shot.at("data").get<std::string>());
  if (!out) {
    throw std::runtime_error("cannot write " + png_file);
  }
}

}  // namespace dca::testing
