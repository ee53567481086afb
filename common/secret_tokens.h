// Secret tokens: random bits from the kernel's CSPRNG written as hex, and their comparison in
// time that does not depend on where two tokens differ. The lease tokens of the broker and the
// dashboard's token of serve are both made and checked here.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace dca {

// Fills `size` bytes from getrandom(2); throws std::runtime_error naming the call's error.
void FillRandom(unsigned char* data, size_t size);

// The bytes as lower-case hex, two digits each.
std::string HexOf(const unsigned char* data, size_t size);

// `bytes` fresh random bytes as hex: a token of 8 x `bytes` bits.
std::string RandomToken(size_t bytes);

// Whether the two are equal, in time that depends only on their lengths, so that a guesser
// learns nothing from how fast a wrong token is refused.
bool SameToken(std::string_view a, std::string_view b);

}  // namespace dca
