#include "master/private_link.h"

#include <stdlib.h>
#include <sys/un.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <spdlog/spdlog.h>

namespace dca {

namespace {

// Room for "DIR/broker" in sockaddr_un::sun_path, with its terminating NUL.
bool FitsASocketAddress(const std::filesystem::path& base) {
  const size_t length = (base / "dca-XXXXXX" / "broker").string().size();
  return length < sizeof(sockaddr_un{}.sun_path);
}

}  // namespace

PrivateSocketDirectory::PrivateSocketDirectory() {
  std::error_code error;
  std::filesystem::path base = std::filesystem::temp_directory_path(error);
  if (error || !FitsASocketAddress(base)) {
    base = "/tmp";
  }
  std::string pattern = (base / "dca-XXXXXX").string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  // mkdtemp makes the directory with mode 0700 whatever the umask.
  if (::mkdtemp(name.data()) == nullptr) {
    throw std::runtime_error(pattern + ": cannot make a private directory for the workers' " +
                             "socket: " + std::strerror(errno));
  }
  directory_ = name.data();
}

PrivateSocketDirectory::~PrivateSocketDirectory() {
  std::error_code error;
  std::filesystem::remove_all(directory_, error);
  if (error) {
    spdlog::warn("could not remove {}: {}", directory_.string(), error.message());
  }
}

}  // namespace dca
