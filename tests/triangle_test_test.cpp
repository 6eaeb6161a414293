// The exact triangle test and its orientation predicates, on hand-made configurations: ordinary
// ones, and near-degenerate ones where evaluating the determinants naively in double gets signs
// wrong (checked against an independent exact evaluation below and against the analytic sign).
#include "untangle/collision/triangle_test.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "untangle/core/random.h"

namespace untangle {
namespace {

using Vec2 = glm::dvec2;

const Vec3 A0(0, 0, 0), A1(1, 0, 0), A2(0, 1, 0);  // in the plane z = 0

bool hits(const Vec3& b0, const Vec3& b1, const Vec3& b2) {
  return trianglesIntersect(A0, A1, A2, b0, b1, b2) && trianglesIntersect(b0, b1, b2, A0, A1, A2);
}
bool misses(const Vec3& b0, const Vec3& b1, const Vec3& b2) {
  return !trianglesIntersect(A0, A1, A2, b0, b1, b2) && !trianglesIntersect(b0, b1, b2, A0, A1, A2);
}

// trianglesIntersect on (a, b) is `expected` whichever triangle comes first and whichever vertex
// of each comes first (the test is symmetric; its code paths are not).
void expectIntersect(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b, bool expected) {
  for (int r = 0; r < 3; ++r) {
    const Vec3 &a0 = a[static_cast<size_t>(r)], &a1 = a[static_cast<size_t>((r + 1) % 3)], &a2 = a[static_cast<size_t>((r + 2) % 3)];
    const Vec3 &b0 = b[static_cast<size_t>(r)], &b1 = b[static_cast<size_t>((r + 1) % 3)], &b2 = b[static_cast<size_t>((r + 2) % 3)];
    ASSERT_EQ(trianglesIntersect(a0, a1, a2, b0, b1, b2), expected) << "rotation " << r;
    ASSERT_EQ(trianglesIntersect(b0, b2, b1, a0, a2, a1), expected) << "swapped, rotation " << r;
  }
}

int signOf(double x) { return (x > 0) - (x < 0); }

// What the project computed before the predicates were made exact, and what most code does.
double naiveOrient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return glm::dot(d - a, glm::cross(b - a, c - a));
}
double naiveOrient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

// An independent exact evaluation: Shewchuk's expansion arithmetic (error-free transformations;
// exact as long as nothing overflows or underflows, which holds for the inputs of these tests),
// unlike the integer arithmetic the implementation falls back to.
class ExactSum {
 public:
  // Grow-Expansion with zero elimination: the sum of the parts stays exactly the sum of what was
  // added, and the parts stay non-overlapping, in order of increasing magnitude.
  void add(double x) {
    size_t kept = 0;
    for (const double part : parts_) {
      const double s = x + part, bv = s - x, av = s - bv, error = (x - av) + (part - bv);  // Two-Sum
      x = s;
      if (error != 0.0) parts_[kept++] = error;
    }
    parts_.resize(kept);
    if (x != 0.0) parts_.push_back(x);
  }
  // x·y·z exactly (as four doubles), times sign.
  void addProduct(double x, double y, double z, double sign) {
    const double p = x * y, e = std::fma(x, y, -p);
    for (const double t : {p, e}) {
      const double q = t * z, f = std::fma(t, z, -q);
      add(sign * q);
      add(sign * f);
    }
  }
  int sign() const { return parts_.empty() ? 0 : signOf(parts_.back()); }  // the largest outweighs the rest

 private:
  std::vector<double> parts_;
};

// b − a exactly, as two doubles.
std::array<double, 2> difference(double b, double a) {
  const double s = b - a, bv = s - b, av = s - bv;
  return {s, (b - av) + (-a - bv)};
}

// (d − a)·((b − a) × (c − a)) exactly: w·(u × v) expanded into its six monomials, each factor a
// two-double difference.
int expansionOrient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  std::array<std::array<double, 2>, 3> u, v, w;
  for (int k = 0; k < 3; ++k) {
    u[static_cast<size_t>(k)] = difference(b[k], a[k]);
    v[static_cast<size_t>(k)] = difference(c[k], a[k]);
    w[static_cast<size_t>(k)] = difference(d[k], a[k]);
  }
  ExactSum sum;
  auto monomial = [&](const std::array<double, 2>& x, const std::array<double, 2>& y, const std::array<double, 2>& z, double sign) {
    for (double xi : x)
      for (double yi : y)
        for (double zi : z) sum.addProduct(xi, yi, zi, sign);
  };
  monomial(w[0], u[1], v[2], 1), monomial(w[0], u[2], v[1], -1);
  monomial(w[1], u[2], v[0], 1), monomial(w[1], u[0], v[2], -1);
  monomial(w[2], u[0], v[1], 1), monomial(w[2], u[1], v[0], -1);
  return sum.sign();
}

constexpr double kU = 0x1p-53;  // half an ulp of 1: 0.5 + i·kU is a double for small i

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
  EXPECT_TRUE(segmentTriangle({0.2, 0.2, 0}, {0.2, 0.2, 0}, A0, A1, A2));   // a point on it
  EXPECT_FALSE(segmentTriangle({0.7, 0.7, 0}, {0.7, 0.7, 0}, A0, A1, A2));  // a point beside it
}

// The sign convention, and the filter: on points in general position the double evaluation
// decides every time and agrees with the exact one.
TEST(TriangleTest, OrientationsInGeneralPositionAreDecidedByTheFilter) {
  EXPECT_EQ(orient3d(A0, A1, A2, {0.3, 0.3, 1}), 1);  // on the side of A's normal (0, 0, 1)
  EXPECT_EQ(orient3d(A0, A1, A2, {0.3, 0.3, -1}), -1);
  EXPECT_EQ(orient3d(A0, A1, A2, {5, -7, 0}), 0);
  EXPECT_EQ(orient2d({0, 0}, {1, 0}, {0, 1}), 1);  // counter-clockwise
  EXPECT_EQ(orient2d({0, 0}, {0, 1}, {1, 0}), -1);
  EXPECT_EQ(orient2d({0, 0}, {1, 1}, {3, 3}), 0);
  Random random(7);
  auto point = [&] { return Vec3(random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1)); };
  const long long before = exactOrientationCount();
  for (int i = 0; i < 10000; ++i) {
    const Vec3 a = point(), b = point(), c = point(), d = point();
    ASSERT_EQ(orient3d(a, b, c, d), signOf(naiveOrient3d(a, b, c, d)));
    ASSERT_EQ(orient3d(a, b, c, d), expansionOrient3d(a, b, c, d));
    ASSERT_EQ(orient2d(Vec2(a), Vec2(b), Vec2(c)), signOf(naiveOrient2d(Vec2(a), Vec2(b), Vec2(c))));
  }
  EXPECT_EQ(exactOrientationCount(), before) << "the exact stage should not be needed in general position";
}

// Points on the plane z = x + y, and points 2^-53 (1e-16, 5e-18 of the triangle's size) off it:
// p = (0.5 + i·2^-53, 0.5 + j·2^-53, 1 + 2k·2^-53) is above the plane (the side of the normal
// (−1, −1, 1)·72) exactly when 2k > i + j. The naive determinant says 0 for most of these points
// and the opposite sign for some; orient3d() is right on all of them.
TEST(TriangleTest, Orient3dIsExactWhereDoubleGetsTheSignWrong) {
  const Vec3 a(12, 12, 24), b(24, 6, 30), c(-12, 30, 18);  // on z = x + y; normal (−72, −72, 72)
  int naiveWrong = 0, naiveOpposite = 0;
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j)
      for (int k = 0; k < 16; ++k) {
        const Vec3 p(0.5 + i * kU, 0.5 + j * kU, 1.0 + 2 * k * kU);
        const int truth = signOf(2.0 * k - i - j);
        ASSERT_EQ(expansionOrient3d(a, b, c, p), truth) << i << " " << j << " " << k;  // the reference agrees
        ASSERT_EQ(orient3d(a, b, c, p), truth) << i << " " << j << " " << k;
        ASSERT_EQ(orient3d(b, c, a, p), truth);
        ASSERT_EQ(orient3d(a, c, b, p), -truth);
        ASSERT_EQ(orient3d(p, a, b, c), -truth);  // an odd permutation of (a, b, c, p)
        const int naive = signOf(naiveOrient3d(a, b, c, p));
        naiveWrong += naive != truth;
        naiveOpposite += naive == -truth && truth != 0;
      }
  // The case is hard for double: a sign that is exactly wrong, not just a zero.
  EXPECT_GT(naiveOpposite, 0);
  EXPECT_GT(naiveWrong, 1000);
  std::printf("naive orient3d: %d of 4096 signs wrong, %d of them the opposite sign\n", naiveWrong, naiveOpposite);
}

// Kettner et al.'s "Classroom examples of robustness problems in geometric computations" (2008):
// p = (0.5 + i·2^-53, 0.5 + j·2^-53) against the line through (12, 12) and (24, 24), on which p lies
// exactly when i = j; orient2d(p, q, r) is positive when j > i.
TEST(TriangleTest, Orient2dIsExactWhereDoubleGetsTheSignWrong) {
  const Vec2 q(12, 12), r(24, 24);
  int naiveWrong = 0, naiveOpposite = 0;
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j < 64; ++j) {
      const Vec2 p(0.5 + i * kU, 0.5 + j * kU);
      const int truth = signOf(static_cast<double>(j - i));
      ASSERT_EQ(orient2d(p, q, r), truth) << i << " " << j;
      ASSERT_EQ(orient2d(q, r, p), truth);
      ASSERT_EQ(orient2d(q, p, r), -truth);
      const int naive = signOf(naiveOrient2d(p, q, r));
      naiveWrong += naive != truth;
      naiveOpposite += naive == -truth && truth != 0;
    }
  EXPECT_GT(naiveOpposite, 0);
  EXPECT_GT(naiveWrong, 1000);
}

// Nearly coplanar points in general orientation: d = a + s(b − a) + t(c − a) rounded to double,
// then moved by a few ulps. The exact sign is not known in closed form; the independent expansion
// evaluation decides it.
TEST(TriangleTest, Orient3dAgreesWithAnIndependentExactEvaluationNearCoplanarity) {
  Random random(11);
  auto point = [&] { return Vec3(random.uniform(-3, 3), random.uniform(-3, 3), random.uniform(-3, 3)); };
  int naiveWrong = 0, zeros = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 a = point(), b = point(), c = point();
    Vec3 d = a + random.uniform(-2, 2) * (b - a) + random.uniform(-2, 2) * (c - a);
    const int axis = static_cast<int>(random.next() % 3), steps = static_cast<int>(random.next() % 5) - 2;
    for (int s = 0; s < std::abs(steps); ++s) d[axis] = std::nextafter(d[axis], steps > 0 ? INFINITY : -INFINITY);
    const int truth = expansionOrient3d(a, b, c, d);
    ASSERT_EQ(orient3d(a, b, c, d), truth) << i;
    ASSERT_EQ(orient3d(d, c, b, a), truth) << i;  // an even permutation
    naiveWrong += signOf(naiveOrient3d(a, b, c, d)) != truth;
    zeros += truth == 0;
  }
  EXPECT_GT(naiveWrong, 100);
  std::printf("near-coplanar: naive wrong on %d of 20000; %d exactly coplanar\n", naiveWrong, zeros);
}

// Exact for every finite double: tiny, huge and subnormal coordinates, and ranges far wider than
// any double product can hold (the exact stage works on integers of up to 197 limbs).
TEST(TriangleTest, OrientationsAreExactAtExtremeMagnitudes) {
  for (const double scale : {0x1p-1074, 0x1p-1000, 0x1p-600, 1e-300, 1.0, 1e300, 0x1p+1000}) {
    SCOPED_TRACE(scale);
    // Points on z = 0 scaled by a power of two: coplanar; one 1 ulp above: positive.
    const Vec3 a = scale * A0, b = scale * A1, c = scale * A2;
    EXPECT_EQ(orient3d(a, b, c, scale * Vec3(0.25, 0.25, 0)), 0);
    EXPECT_EQ(orient3d(a, b, c, Vec3(0.25 * scale, 0.25 * scale, std::nextafter(0.0, 1.0))), 1);
    EXPECT_EQ(orient3d(a, b, c, Vec3(0.25 * scale, 0.25 * scale, -std::nextafter(0.0, 1.0))), -1);
    EXPECT_EQ(orient2d(scale * Vec2(0, 0), scale * Vec2(1, 0), Vec2(0.5 * scale, std::nextafter(0.0, 1.0))), 1);
  }
  // Coordinates 2^2000 apart in one call: the triangle's plane z = 2^-1000·(x + y) has a normal
  // far too small to form in double next to the huge points.
  const double big = 0x1p+1000, small = 0x1p-1000;
  const Vec3 a(0, 0, 0), b(big, 0, 1), c(0, big, 1);  // the plane z = (x + y)/big
  EXPECT_EQ(orient3d(a, b, c, {1, 1, 2 * small}), 0);
  EXPECT_EQ(orient3d(a, b, c, {1, 1, std::nextafter(2 * small, 1.0)}), 1);
  EXPECT_EQ(orient3d(a, b, c, {1, 1, std::nextafter(2 * small, 0.0)}), -1);
  // Overflowing products (|differences|³ beyond 1.8e308) go to the exact stage too.
  const double huge = 0x1p+1020;
  EXPECT_EQ(orient3d({-huge, -huge, 0}, {huge, -huge, 0}, {-huge, huge, 0}, {0, 0, 0x1p-1074}), 1);
  EXPECT_EQ(orient3d({-huge, -huge, 0}, {huge, -huge, 0}, {-huge, huge, 0}, {huge, huge, 0}), 0);
  EXPECT_EQ(orient3d(A0, A1, A2, {0, 0, NAN}), 0);  // not finite: documented as 0
}

// A triangle whose apex grazes the interior of a big triangle on z = x + y: the apex p of B is
// 2^-53 steps off the plane (as above), B's other corners are 1.1 above it. B meets A exactly
// when p is on or below the plane (2k ≤ i + j); double evaluation gets p's side wrong for about
// half of these.
TEST(TriangleTest, GrazingApexIsDecidedExactly) {
  const std::array<Vec3, 3> a = {Vec3(-12, -12, -24), Vec3(24, 6, 30), Vec3(-6, 24, 18)};  // holds (0.5, 0.5, 1) well inside
  int naiveWrong = 0;
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j)
      for (int k = 0; k < 16; ++k) {
        SCOPED_TRACE(testing::Message() << i << " " << j << " " << k);
        const Vec3 p(0.5 + i * kU, 0.5 + j * kU, 1.0 + 2 * k * kU);
        expectIntersect(a, {p, Vec3(0.5, 0.4, 2), Vec3(0.4, 0.5, 2)}, 2 * k <= i + j);
        naiveWrong += signOf(naiveOrient3d(a[0], a[1], a[2], p)) != signOf(2.0 * k - i - j);
      }
  EXPECT_GT(naiveWrong, 1000);
}

// Coplanar triangles on the plane x = y, in plane coordinates (t, z) ↦ (t, t, z): A lies below the
// diagonal z = t, B above it except for its corner p = (0.5 + i·2^-53, 0.5 + j·2^-53), which is on
// A's edge when i = j. They touch or overlap exactly when j ≤ i; the naive 2D orientation of p
// against A's edge is 0 for many j ≠ i, which would make them touch.
TEST(TriangleTest, CoplanarGrazingCornerIsDecidedExactly) {
  auto at = [](double t, double z) { return Vec3(t, t, z); };
  const std::array<Vec3, 3> a = {at(-12, -12), at(24, 24), at(24, -30)};
  int naiveWrong = 0;
  for (int i = 0; i < 32; ++i)
    for (int j = 0; j < 32; ++j) {
      SCOPED_TRACE(testing::Message() << i << " " << j);
      const double t = 0.5 + i * kU, z = 0.5 + j * kU;
      expectIntersect(a, {at(t, z), at(-10, 20), at(-20, 10)}, j <= i);
      naiveWrong += signOf(naiveOrient2d({-12, -12}, {24, 24}, {t, z})) != signOf(static_cast<double>(j - i));
    }
  EXPECT_GT(naiveWrong, 100);
}

// Triangles with a shared edge or a shared corner touch, whatever rounding their coordinates
// carry; a corner moved off the other triangle's plane by one ulp, away from it, does not.
TEST(TriangleTest, SharedEdgesAndCornersTouch) {
  Random random(5);
  auto point = [&] { return Vec3(random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1)); };
  for (int n = 0; n < 2000; ++n) {
    SCOPED_TRACE(n);
    const Vec3 p = point(), q = point(), r = point(), s = point(), t = point();
    expectIntersect({p, q, r}, {p, q, s}, true);  // a shared edge (folded at any angle)
    expectIntersect({p, q, r}, {q, p, s}, true);  // the same, the other way round
    // A shared corner, the rest of B on one side of A's plane: touching at p only.
    const int side = orient3d(p, q, r, s);
    if (side != 0 && orient3d(p, q, r, t) == side) {
      expectIntersect({p, q, r}, {p, s, t}, true);
      // p moved one ulp at a time along one axis until it is strictly on the side of s and t:
      // now B is apart from A.
      Vec3 moved = p;
      const Vec3 normal = glm::cross(q - p, r - p), size = glm::abs(normal);
      const int axis = size.x >= size.y && size.x >= size.z ? 0 : size.y >= size.z ? 1 : 2;
      const double towards = side * normal[axis] > 0 ? INFINITY : -INFINITY;
      for (int step = 0; step < 8 && orient3d(p, q, r, moved) != side; ++step) moved[axis] = std::nextafter(moved[axis], towards);
      ASSERT_EQ(expansionOrient3d(p, q, r, moved), side);
      expectIntersect({p, q, r}, {moved, s, t}, false);
    }
  }
  // Coplanar neighbours on x = y: sharing an edge and lying on either side of it.
  for (int n = 0; n < 500; ++n) {
    auto inPlane = [&] {
      const double t = random.uniform(-1, 1);
      return Vec3(t, t, random.uniform(-1, 1));
    };
    const Vec3 p = inPlane(), q = inPlane(), r = inPlane(), s = inPlane();
    expectIntersect({p, q, r}, {q, p, s}, true);
  }
}

// Degenerate (zero-area) triangles are the segment (or point) their corners span: the old test
// projected them along an arbitrary axis and found contacts that are not there.
TEST(TriangleTest, DegenerateTrianglesAreTheirSegments) {
  // Collinear in A's plane, beside A (x from 2 to 4 at y = 0.2): apart.
  expectIntersect({A0, A1, A2}, {Vec3(2, 0.2, 0), Vec3(3, 0.2, 0), Vec3(4, 0.2, 0)}, false);
  // The same segment moved across A: it touches A's edges.
  expectIntersect({A0, A1, A2}, {Vec3(-1, 0.2, 0), Vec3(0.5, 0.2, 0), Vec3(2, 0.2, 0)}, true);
  // Collinear, piercing A's interior from above to below, and passing beside it.
  expectIntersect({A0, A1, A2}, {Vec3(0.2, 0.2, 1), Vec3(0.2, 0.2, -1), Vec3(0.2, 0.2, 3)}, true);
  expectIntersect({A0, A1, A2}, {Vec3(0.7, 0.7, 1), Vec3(0.7, 0.7, -1), Vec3(0.7, 0.7, 3)}, false);
  // A point on A, and one just above it.
  expectIntersect({A0, A1, A2}, {Vec3(0.25, 0.25, 0), Vec3(0.25, 0.25, 0), Vec3(0.25, 0.25, 0)}, true);
  expectIntersect({A0, A1, A2}, {Vec3(0.25, 0.25, 1e-300), Vec3(0.25, 0.25, 1e-300), Vec3(0.25, 0.25, 1e-300)}, false);
  // Two degenerate triangles: crossing segments, skew segments, collinear overlapping and apart.
  expectIntersect({Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0, 0, 0)}, {Vec3(0, -1, 0), Vec3(0, 1, 0), Vec3(0, 0.5, 0)}, true);
  expectIntersect({Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0, 0, 0)}, {Vec3(0, -1, 1e-9), Vec3(0, 1, 1e-9), Vec3(0, 0.5, 1e-9)}, false);
  expectIntersect({Vec3(0, 0, 0), Vec3(2, 2, 2), Vec3(1, 1, 1)}, {Vec3(2, 2, 2), Vec3(3, 3, 3), Vec3(5, 5, 5)}, true);
  expectIntersect({Vec3(0, 0, 0), Vec3(2, 2, 2), Vec3(1, 1, 1)}, {Vec3(2.5, 2.5, 2.5), Vec3(3, 3, 3), Vec3(5, 5, 5)}, false);
}

}  // namespace
}  // namespace untangle
