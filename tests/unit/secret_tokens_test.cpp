// Secret tokens (common/secret_tokens.h): fresh, hex, and compared whole.
#include "common/secret_tokens.h"

#include <set>

#include <gtest/gtest.h>

namespace dca {
namespace {

TEST(SecretTokens, HexOfWritesTwoLowerCaseDigitsAByte) {
  const unsigned char bytes[] = {0x00, 0x0f, 0xa5, 0xff};
  EXPECT_EQ(HexOf(bytes, sizeof(bytes)), "000fa5ff");
  EXPECT_EQ(HexOf(bytes, 0), "");
}

TEST(SecretTokens, RandomTokensAreHexOfTheirLengthAndNeverRepeat) {
  std::set<std::string> seen;
  for (int i = 0; i < 1000; ++i) {
    const std::string token = RandomToken(16);
    ASSERT_EQ(token.size(), 32u);
    EXPECT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos) << token;
    EXPECT_TRUE(seen.insert(token).second) << "repeated: " << token;
  }
}

TEST(SecretTokens, SameTokenIsEqualityOfTheWholeStrings) {
  EXPECT_TRUE(SameToken("", ""));
  EXPECT_TRUE(SameToken("a1b2", "a1b2"));
  EXPECT_FALSE(SameToken("a1b2", "a1b3"));
  EXPECT_FALSE(SameToken("a1b2", "b1b2"));
  EXPECT_FALSE(SameToken("a1b2", "a1b2c"));
  EXPECT_FALSE(SameToken("a1b2", ""));
}

}  // namespace
}  // namespace dca
