// The exact triangle test on hand-made configurations.
#include "untangle/collision/triangle_test.h"

#include <gtest/gtest.h>

namespace untangle {
namespace {

const Vec3 A0(0, 0, 0), A1(1, 0, 0), A2(0, 1, 0);  // in the plane z = 0

bool hits(const Vec3& b0, const Vec3& b1, const Vec3& b2) {
  return trianglesIntersect(A0, A1, A2, b0, b1, b2) && trianglesIntersect(b0, b1, b2, A0, A1, A2);
}
bool misses(const Vec3& b0, const Vec3& b1, const Vec3& b2) {
  return !trianglesIntersect(A0, A1, A2, b0, b1, b2) && !trianglesIntersect(b0, b1, b2, A0, A1, A2);
}

TEST(TriangleTest, PiercingAndSeparated) {
  EXPECT_TRUE(hits({0.2, 0.2, -1}, {0.3, 0.2, 1}, {0.2, 0.4, 1}));   // passes through the interior
  EXPECT_TRUE(misses({0.2, 0.2, 0.1}, {0.3, 0.2, 1}, {0.2, 0.4, 1}));  // all above the plane
  EXPECT_TRUE(misses({2, 2, -1}, {3, 2, 1}, {2, 3, 1}));                // crosses the plane elsewhere
  // Crosses the plane of A along a line that passes beside A (x + y = 1.5 > 1).
  EXPECT_TRUE(misses({0.75, 0.75, -1}, {0.75, 0.75, 1}, {2, 2, 0}));
}

TEST(TriangleTest, TouchingCounts) {
  EXPECT_TRUE(hits({0.25, 0.25, 0}, {0.3, 0.2, 1}, {0.2, 0.4, 1}));  // a vertex on A's interior
  EXPECT_TRUE(hits({0.5, 0.5, 0}, {0.5, 0.5, 1}, {1, 1, 1}));        // a vertex on A's hypotenuse
  EXPECT_TRUE(hits({1, 0, 0}, {1, 0, 1}, {2, 0, 1}));                // sharing A's corner
  EXPECT_TRUE(misses({1.0000001, 0, 0}, {1, 0, 1}, {2, 0, 1}));      // just beside it
}

TEST(TriangleTest, Coplanar) {
  EXPECT_TRUE(hits({0.5, 0.5, 0}, {2, 0.5, 0}, {0.5, 2, 0}));        // overlapping corners
  EXPECT_TRUE(hits({0.1, 0.1, 0}, {0.2, 0.1, 0}, {0.1, 0.2, 0}));    // one inside the other
  EXPECT_TRUE(hits({1, 0, 0}, {2, 0, 0}, {1, 1, 0}));                // touching along A's corner
  EXPECT_TRUE(misses({0.6, 0.6, 0}, {2, 0.6, 0}, {0.6, 2, 0}));      // beyond the hypotenuse
}

TEST(TriangleTest, SegmentTriangle) {
  EXPECT_TRUE(segmentTriangle({0.2, 0.2, -1}, {0.2, 0.2, 1}, A0, A1, A2));
  EXPECT_TRUE(segmentTriangle({0.2, 0.2, 0}, {0.2, 0.2, 1}, A0, A1, A2));   // ends on it
  EXPECT_FALSE(segmentTriangle({0.2, 0.2, 0.01}, {0.2, 0.2, 1}, A0, A1, A2));
  EXPECT_TRUE(segmentTriangle({-1, 0.5, 0}, {2, 0.5, 0}, A0, A1, A2));     // in the plane, across
  EXPECT_FALSE(segmentTriangle({-1, 2, 0}, {2, 2, 0}, A0, A1, A2));        // in the plane, beside
}

}  // namespace
}  // namespace untangle
