#include "untangle/collision/triangle_test.h"

#include <cmath>

namespace untangle {
namespace {

using Vec2 = glm::dvec2;

double orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

bool onSegment2d(const Vec2& a, const Vec2& b, const Vec2& p) {  // p collinear with a, b
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}

bool segmentsIntersect2d(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = orient2d(c, d, a), d2 = orient2d(c, d, b), d3 = orient2d(a, b, c), d4 = orient2d(a, b, d);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  return (d1 == 0 && onSegment2d(c, d, a)) || (d2 == 0 && onSegment2d(c, d, b)) ||
         (d3 == 0 && onSegment2d(a, b, c)) || (d4 == 0 && onSegment2d(a, b, d));
}

bool pointInTriangle2d(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  const double s1 = orient2d(a, b, p), s2 = orient2d(b, c, p), s3 = orient2d(c, a, p);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

// The segment lies in the triangle's plane: decide in the coordinate plane where the triangle's
// projection is largest.
bool coplanarSegmentTriangle(const Vec3& a, const Vec3& b, const Vec3& p, const Vec3& q, const Vec3& r) {
  const Vec3 n = glm::abs(glm::cross(q - p, r - p));
  const int drop = n.x >= n.y && n.x >= n.z ? 0 : (n.y >= n.z ? 1 : 2);
  auto flat = [&](const Vec3& v) { return drop == 0 ? Vec2(v.y, v.z) : drop == 1 ? Vec2(v.x, v.z) : Vec2(v.x, v.y); };
  const Vec2 A = flat(a), B = flat(b), P = flat(p), Q = flat(q), R = flat(r);
  return pointInTriangle2d(A, P, Q, R) || pointInTriangle2d(B, P, Q, R) || segmentsIntersect2d(A, B, P, Q) ||
         segmentsIntersect2d(A, B, Q, R) || segmentsIntersect2d(A, B, R, P);
}

}  // namespace

bool segmentTriangle(const Vec3& a, const Vec3& b, const Vec3& p, const Vec3& q, const Vec3& r) {
  const double da = orient3d(p, q, r, a), db = orient3d(p, q, r, b);
  if ((da > 0 && db > 0) || (da < 0 && db < 0)) return false;
  if (da == 0 && db == 0) return coplanarSegmentTriangle(a, b, p, q, r);
  // The segment reaches the plane; the line through it meets the closed triangle when it passes
  // each edge on the same side (or touches it).
  const double s1 = orient3d(a, b, p, q), s2 = orient3d(a, b, q, r), s3 = orient3d(a, b, r, p);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0, const Vec3& b1,
                        const Vec3& b2) {
  // Plane rejection first (Guigue–Devillers' opening test): all of one triangle strictly on one
  // side of the other's plane.
  const double d0 = orient3d(b0, b1, b2, a0), d1 = orient3d(b0, b1, b2, a1), d2 = orient3d(b0, b1, b2, a2);
  if ((d0 > 0 && d1 > 0 && d2 > 0) || (d0 < 0 && d1 < 0 && d2 < 0)) return false;
  const double e0 = orient3d(a0, a1, a2, b0), e1 = orient3d(a0, a1, a2, b1), e2 = orient3d(a0, a1, a2, b2);
  if ((e0 > 0 && e1 > 0 && e2 > 0) || (e0 < 0 && e1 < 0 && e2 < 0)) return false;
  return segmentTriangle(a0, a1, b0, b1, b2) || segmentTriangle(a1, a2, b0, b1, b2) ||
         segmentTriangle(a2, a0, b0, b1, b2) || segmentTriangle(b0, b1, a0, a1, a2) ||
         segmentTriangle(b1, b2, a0, a1, a2) || segmentTriangle(b2, b0, a0, a1, a2);
}

}  // namespace untangle
