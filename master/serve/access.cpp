#include "master/serve/access.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "common/secret_tokens.h"

namespace dca::serve {

namespace {

bool IsTokenCharacter(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
         std::string_view("._~+/=-").find(c) != std::string_view::npos;
}

std::string_view Trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) {
    text.remove_prefix(1);
  }
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) {
    text.remove_suffix(1);
  }
  return text;
}

}  // namespace

std::string NewToken() {
  return RandomToken(16);
}

std::string TokenFromFile(const std::filesystem::path& file) {
  const std::string name = "--token-file " + file.string();
  // O_EXCL: made here, with mode 0600 from the start, or read as it is.
  if (const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600); fd >= 0) {
    const std::string line = NewToken() + "\n";
    const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
    const bool closed = ::close(fd) == 0;
    if (!written || !closed) {
      ::unlink(file.c_str());
      throw std::runtime_error(name + ": cannot write the token: " + std::strerror(errno));
    }
  } else if (errno != EEXIST) {
    throw std::runtime_error(name + ": cannot make the token file: " + std::strerror(errno));
  }
  struct stat info {};
  if (::stat(file.c_str(), &info) != 0) {
    throw std::runtime_error(name + ": " + std::strerror(errno));
  }
  if ((info.st_mode & 077) != 0) {
    throw std::runtime_error(name + ": other users may read it (mode " +
                             std::to_string((info.st_mode >> 6) & 7) +
                             std::to_string((info.st_mode >> 3) & 7) +
                             std::to_string(info.st_mode & 7) + "); chmod 600 it");
  }
  std::ifstream in(file);
  std::string line;
  if (!in || !std::getline(in, line)) {
    throw std::runtime_error(name + ": cannot read the token");
  }
  const std::string_view token = Trim(line);
  bool valid = token.size() >= 16 && token.size() <= 256;
  for (char c : token) {
    valid = valid && IsTokenCharacter(c);
  }
  if (!valid) {
    throw std::runtime_error(name +
                             ": expected a token of 16 to 256 characters of "
                             "[A-Za-z0-9._~+/=-] on its first line");
  }
  return std::string(token);
}

AccessCheck::AccessCheck(std::string token, int port)
    : token_(std::move(token)), cookie_name_("dca-token-" + std::to_string(port)) {}

Access AccessCheck::Check(std::string_view authorization, std::string_view cookies,
                          std::optional<std::string_view> url_token) const {
  // A wrong token in the URL is refused even with a good cookie: the user meant that token.
  if (url_token) {
    return SameToken(*url_token, token_) ? Access::kGrantedByUrl : Access::kRefused;
  }
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.size() > kBearer.size() &&
      std::equal(kBearer.begin(), kBearer.end(), authorization.begin(),
                 [](char a, char b) { return std::tolower(a) == std::tolower(b); })) {
    if (SameToken(Trim(authorization.substr(kBearer.size())), token_)) {
      return Access::kGranted;
    }
  }
  // "a=1; dca-token-8080=TOKEN; b=2"
  while (!cookies.empty()) {
    const size_t end = cookies.find(';');
    const std::string_view pair = Trim(cookies.substr(0, end));
    const size_t equals = pair.find('=');
    if (equals != std::string_view::npos && pair.substr(0, equals) == cookie_name_ &&
        SameToken(pair.substr(equals + 1), token_)) {
      return Access::kGranted;
    }
    cookies = end == std::string_view::npos ? std::string_view() : cookies.substr(end + 1);
  }
  return Access::kRefused;
}

std::string AccessCheck::SetCookie() const {
  return cookie_name_ + "=" + token_ + "; Path=/; HttpOnly; SameSite=Strict";
}

std::string AccessCheck::WithoutToken(std::string_view target) {
  const size_t question = target.find('?');
  std::string out(target.substr(0, question));
  if (question == std::string_view::npos) {
    return out;
  }
  std::string_view query = target.substr(question + 1);
  std::string kept;
  while (!query.empty()) {
    const size_t end = query.find('&');
    const std::string_view item = query.substr(0, end);
    if (!item.empty() && item != "token" && !item.starts_with("token=")) {
      kept += (kept.empty() ? "" : "&") + std::string(item);
    }
    query = end == std::string_view::npos ? std::string_view() : query.substr(end + 1);
  }
  return kept.empty() ? out : out + "?" + kept;
}

}  // namespace dca::serve
