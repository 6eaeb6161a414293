// Exact-sign triangle intersection in double precision (COLLISION_POLICY.md rule 7).
//
// Two closed, non-degenerate triangles intersect exactly when a (closed) edge of one meets the
// other (closed) triangle: for non-coplanar triangles the intersection is an interval on the line
// where the planes meet, and an end of it lies on an edge; coplanar overlapping triangles have
// crossing edges or one inside the other. Each segment/triangle test uses sign-of-determinant
// (orientation) predicates, as Guigue and Devillers' "Fast and robust triangle-triangle overlap
// test using orientation predicates" (2003) does; touching counts as intersecting.
#pragma once

#include "untangle/core/math.h"

namespace untangle {

/// Signed volume ×6 of (a, b, c, d): positive when d lies on the side of plane (a, b, c) that its
/// counter-clockwise normal points to.
inline double orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return glm::dot(d - a, glm::cross(b - a, c - a));
}

/// Closed segment [a, b] against closed triangle (p, q, r).
bool segmentTriangle(const Vec3& a, const Vec3& b, const Vec3& p, const Vec3& q, const Vec3& r);

/// Closed triangles (a0, a1, a2) and (b0, b1, b2).
bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0, const Vec3& b1,
                        const Vec3& b2);

}  // namespace untangle
