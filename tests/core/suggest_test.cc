// "Did you mean" for misspelt flags, tags and methods.
#include "modules/core/suggest.h"

#include <gtest/gtest.h>

namespace retrotrack {
namespace {

TEST(EditDistance, CountsInsertionsDeletionsSubstitutionsAndSwaps) {
  EXPECT_EQ(EditDistance("", ""), 0);
  EXPECT_EQ(EditDistance("position", "position"), 0);
  EXPECT_EQ(EditDistance("posiiton", "position"), 1);  // a swap of neighbours
  EXPECT_EQ(EditDistance("postion", "position"), 1);   // a deletion
  EXPECT_EQ(EditDistance("positionn", "position"), 1);
  EXPECT_EQ(EditDistance("pasition", "position"), 1);
  EXPECT_EQ(EditDistance("repeat", "direction"), 7);
  EXPECT_EQ(EditDistance("", "abc"), 3);
}

TEST(DidYouMean, NamesTheNearestCandidateOnlyWhenItIsASlip) {
  const std::vector<std::string> tags = {"direction", "position", "repeat"};
  EXPECT_EQ(DidYouMean("posiiton", tags), "; did you mean 'position'?");
  EXPECT_EQ(DidYouMean("repaet", tags), "; did you mean 'repeat'?");
  EXPECT_EQ(DidYouMean("colour", tags), "");
  EXPECT_EQ(DidYouMean("x", tags), "");
  const std::vector<std::string> flags = {"--threads", "--quiet", "--out"};
  EXPECT_EQ(NearestCandidate("--thread", flags), "--threads");
  EXPECT_EQ(NearestCandidate("--qiuet", flags), "--quiet");
  EXPECT_EQ(NearestCandidate("--frames", flags), "");
}

}  // namespace
}  // namespace retrotrack
