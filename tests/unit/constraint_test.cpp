#include "common/constraint.h"

#include <gtest/gtest.h>

namespace dca {
namespace {

TEST(ConstraintSet, CountsViolations) {
  const DesignPoint x({2, 3, 5, 4, 8, 10, 11, 9, 6, 7});
  ConstraintSet set;
  EXPECT_TRUE(set.Add({10, 11}));  // satisfied
  EXPECT_TRUE(set.Add({6, 10}));   // violated: 6 is at rank 9, 10 at rank 6
  EXPECT_TRUE(set.Add({7, 10}));   // violated
  EXPECT_EQ(set.ViolationsOf(x), 2);
  EXPECT_EQ(set.ViolationsOf(DesignPoint({5, 4, 2, 3, 7, 6, 8, 10, 11, 9})), 0);
}

TEST(ConstraintSet, KeepsOrderAndRefusesDuplicatesAndReverses) {
  ConstraintSet set;
  EXPECT_TRUE(set.Add({2, 3}));
  EXPECT_FALSE(set.Add({2, 3}));
  EXPECT_FALSE(set.Add({3, 2}));
  EXPECT_TRUE(set.Add({3, 10}));
  ASSERT_EQ(set.size(), 2u);
  EXPECT_EQ(set.all()[0].before, 2);
  EXPECT_EQ(set.all()[1].after, 10);
  EXPECT_TRUE(set.Contains({3, 10}));
  EXPECT_FALSE(set.Contains({10, 3}));
}

}  // namespace
}  // namespace dca
