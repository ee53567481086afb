#include "common/design_point.h"

#include <stdexcept>

#include <gtest/gtest.h>

namespace dca {
namespace {

const std::vector<Element> kElements = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11};

TEST(DesignPoint, ParsesSpacesAndCommas) {
  const DesignPoint p = DesignPoint::Parse("11 2 3,10 9 6 4 5 7 8", kElements);
  EXPECT_EQ(p.ToString(), "11 2 3 10 9 6 4 5 7 8");
  EXPECT_EQ(p.rank_of(11), 1);
  EXPECT_EQ(p.rank_of(8), 10);
  EXPECT_EQ(p.at_rank(4), 10);
}

TEST(DesignPoint, RejectsDuplicatesUnknownAndWrongLength) {
  try {
    DesignPoint::Parse("11 2 3 10 9 6 4 5 7 7", kElements);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("element 7 appears twice"), std::string::npos);
  }
  try {
    DesignPoint::Parse("11 2 3 10 9 6 4 5 7 12", kElements);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown element 12"), std::string::npos);
  }
  try {
    DesignPoint::Parse("11 2 3", kElements);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("has 3 elements, expected 10"), std::string::npos);
  }
  EXPECT_THROW(DesignPoint::Parse("11 two 3", kElements), std::invalid_argument);
}

TEST(DesignPoint, MovesAnElementToARank) {
  const DesignPoint x = DesignPoint::Parse("11 2 3 10 9 6 4 5 7 8", kElements);
  EXPECT_EQ(x.WithMoved(11, 4).ToString(), "2 3 10 11 9 6 4 5 7 8");
  EXPECT_EQ(x.WithMoved(8, 1).ToString(), "8 11 2 3 10 9 6 4 5 7");
  EXPECT_EQ(x.WithMoved(11, 1), x);
}

TEST(DesignPoint, SwapsTheRanksOfTwoElements) {
  const DesignPoint x = DesignPoint::Parse("11 2 3 10 9 6 4 5 7 8", kElements);
  EXPECT_EQ(x.WithSwapped(11, 8).ToString(), "8 2 3 10 9 6 4 5 7 11");
  EXPECT_EQ(x.WithSwapped(3, 9), x.WithSwapped(9, 3));
  EXPECT_EQ(x.WithSwapped(6, 6), x);
  EXPECT_THROW(x.WithSwapped(11, 12), std::out_of_range);
}

}  // namespace
}  // namespace dca
