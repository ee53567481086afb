#include "common/secret_tokens.h"

#include <sys/random.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace dca {

void FillRandom(unsigned char* data, size_t size) {
  size_t filled = 0;
  while (filled < size) {
    const ssize_t n = ::getrandom(data + filled, size - filled, 0);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n < 0) {
      throw std::runtime_error(std::string("cannot draw random bytes: getrandom: ") +
                               std::strerror(errno));
    }
    filled += static_cast<size_t>(n);
  }
}

std::string HexOf(const unsigned char* data, size_t size) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex(2 * size, '0');
  for (size_t i = 0; i < size; ++i) {
    hex[2 * i] = kHex[data[i] >> 4];
    hex[2 * i + 1] = kHex[data[i] & 15];
  }
  return hex;
}

std::string RandomToken(size_t bytes) {
  std::vector<unsigned char> random(bytes);
  FillRandom(random.data(), random.size());
  return HexOf(random.data(), random.size());
}

bool SameToken(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) {
    return false;
  }
  unsigned char difference = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    difference |= static_cast<unsigned char>(a[i] ^ b[i]);
  }
  return difference == 0;
}

}  // namespace dca
