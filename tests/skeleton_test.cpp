#include "untangle/core/skeleton.h"

#include <gtest/gtest.h>

namespace untangle {
namespace {

// root(0) ─ a(1, no triangles) ─ b(2) ─ c(3)
//        └─ d(4)               └─ e(5, no triangles) ─ f(6)
Skeleton sample() {
  std::vector<Node> nodes(7);
  const char* names[] = {"root", "a", "b", "c", "d", "e", "f"};
  const int parents[] = {-1, 0, 1, 2, 0, 2, 5};
  for (int i = 0; i < 7; ++i) {
    nodes[static_cast<size_t>(i)].name = names[i];
    nodes[static_cast<size_t>(i)].parent = parents[i];
  }
  return Skeleton(std::move(nodes));
}

TEST(Skeleton, FindAndAncestry) {
  const Skeleton s = sample();
  EXPECT_EQ(s.find("c"), 3);
  EXPECT_EQ(s.find("nope"), -1);
  EXPECT_TRUE(s.isAncestorOrSelf(0, 6));
  EXPECT_TRUE(s.isAncestorOrSelf(2, 6));
  EXPECT_TRUE(s.isAncestorOrSelf(6, 6));
  EXPECT_FALSE(s.isAncestorOrSelf(4, 6));
  EXPECT_FALSE(s.isAncestorOrSelf(3, 2));
}

TEST(LimbTree, SkipsNodesWithoutTriangles) {
  const Skeleton s = sample();
  const LimbTree tree(s, {true, false, true, true, true, false, true});
  EXPECT_EQ(std::vector<int>(tree.limbs().begin(), tree.limbs().end()), (std::vector<int>{0, 2, 3, 4, 6}));
  EXPECT_FALSE(tree.isLimb(1));
  EXPECT_EQ(tree.limbParent(0), -1);
  EXPECT_EQ(tree.limbParent(2), 0);  // through triangle-less a
  EXPECT_EQ(tree.limbParent(6), 2);  // through triangle-less e
  EXPECT_TRUE(tree.adjacent(0, 2));
  EXPECT_TRUE(tree.adjacent(6, 2));
  EXPECT_FALSE(tree.adjacent(0, 3));
  EXPECT_FALSE(tree.adjacent(3, 6));  // siblings
}

TEST(LimbTree, MembersRunFromTheRootLimbToEachLeafLimb) {
  const Skeleton s = sample();
  const LimbTree tree(s, {true, false, true, true, true, false, true});
  ASSERT_EQ(tree.members().size(), 3u);
  EXPECT_EQ(tree.members()[0], (std::vector<int>{0, 2, 3}));
  EXPECT_EQ(tree.members()[1], (std::vector<int>{0, 4}));
  EXPECT_EQ(tree.members()[2], (std::vector<int>{0, 2, 6}));
  EXPECT_EQ(LimbTree::positionInMember(tree.members()[2], 6), 2);
  EXPECT_EQ(LimbTree::positionInMember(tree.members()[2], 4), -1);
}

TEST(LimbTree, RootWithoutTrianglesGivesSeveralRootLimbs) {
  const Skeleton s = sample();
  const LimbTree tree(s, {false, false, true, false, true, false, false});
  EXPECT_EQ(tree.limbParent(2), -1);
  EXPECT_EQ(tree.limbParent(4), -1);
  EXPECT_FALSE(tree.adjacent(2, 4));
  EXPECT_EQ(tree.members().size(), 2u);
}

}  // namespace
}  // namespace untangle
