// Who may read what `serve` shows: a request that carries the server's token. Scripts and
// Prometheus send it as "Authorization: Bearer TOKEN", a browser in a cookie it got when it
// first opened the URL serve printed (".../?token=TOKEN", answered with the cookie and a
// redirect to the same URL without the token, as Jupyter does). Anyone else gets 401: every
// user of the machine can connect to 127.0.0.1, so the port alone protects nothing.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace dca::serve {

// 32 hex digits: 128 bits from the kernel's random source (getrandom).
std::string NewToken();

// The token kept in `file` (its first line: 16 to 256 characters of [A-Za-z0-9._~+/=-]), so
// that a restarted server keeps it and Prometheus reads the same file (credentials_file). A
// missing file is made, mode 0600, holding a NewToken(). Throws std::runtime_error naming the
// file when it is readable by others, unreadable or holds no such token.
std::string TokenFromFile(const std::filesystem::path& file);

enum class Access {
  kGranted,       // the request carries the token (bearer or cookie)
  kGrantedByUrl,  // ?token= in the URL: set the cookie and redirect without it
  kRefused,
};

class AccessCheck {
 public:
  // `port` names the cookie: a browser sends a host's cookies to every port of it, so two
  // servers on one machine need two names.
  AccessCheck(std::string token, int port);

  // From the request's Authorization and Cookie headers and its ?token= (nullopt: none).
  Access Check(std::string_view authorization, std::string_view cookies,
               std::optional<std::string_view> url_token) const;

  // The Set-Cookie value a granted ?token= gets: HttpOnly (no script reads it), SameSite=Strict
  // (no other site's page sends it), for the whole server.
  std::string SetCookie() const;

  // `target` (a request's path and query) without its token parameter.
  static std::string WithoutToken(std::string_view target);

 private:
  std::string token_;
  std::string cookie_name_;
};

}  // namespace dca::serve
