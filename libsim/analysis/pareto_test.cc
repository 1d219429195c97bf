#include "analysis/pareto.h"

#include <gtest/gtest.h>

namespace seedsim::analysis {
namespace {

TEST(Pareto, DominatedPointsAreOffTheFront) {
  // (1, 5) and (3, 1) trade off; (2, 6) is beaten by (1, 5); (3, 2) by (3, 1).
  const std::vector<bool> f = ParetoFront({{1, 5}, {2, 6}, {3, 1}, {3, 2}, {0.5, 9}});
  EXPECT_EQ(f, (std::vector<bool>{true, false, true, false, true}));
}

TEST(Pareto, EqualPointsStayAndASinglePointIsTheFront) {
  EXPECT_EQ(ParetoFront({{1, 1}, {1, 1}}), (std::vector<bool>{true, true}));
  EXPECT_EQ(ParetoFront({{4, 2}}), (std::vector<bool>{true}));
  EXPECT_TRUE(ParetoFront({}).empty());
}

}  // namespace
}  // namespace seedsim::analysis
