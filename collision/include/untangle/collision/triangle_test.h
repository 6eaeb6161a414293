// Exact triangle intersection for double-precision inputs (docs/COLLISION_POLICY.md rule 7).
//
// Two closed triangles intersect exactly when a closed edge of one meets the other closed
// triangle: for non-coplanar triangles the intersection is an interval on the line where the
// planes meet, and an end of it lies on an edge; coplanar overlapping triangles have crossing
// edges or one inside the other; a degenerate (zero-area) triangle is the union of its edges.
// Every decision is the sign of an orientation determinant, as in Guigue and Devillers' "Fast and
// robust triangle-triangle overlap test using orientation predicates" (2003), and touching counts
// as intersecting.
//
// "Exact" is meant literally: orient3d() and orient2d() return the sign of the determinant of the
// double inputs as real numbers, for every finite input (no tolerance, no epsilon). They are
// adaptive in the manner of Shewchuk ("Adaptive precision floating-point arithmetic and fast
// robust geometric predicates", 1997): the determinant is first evaluated in double with a proven
// error bound; only when its magnitude does not exceed the bound (nearly or exactly coplanar or
// collinear points) is it evaluated again exactly, in integer arithmetic (triangle_test.cpp).
// Coplanar and degenerate configurations are therefore decided exactly too.
#pragma once

#include "untangle/core/math.h"

namespace untangle {

/// The exact sign (−1, 0 or +1) of the signed volume ×6 of (a, b, c, d): +1 when d lies on the
/// side of plane (a, b, c) that its counter-clockwise normal cross(b − a, c − a) points to, 0
/// exactly when the four points are coplanar. Non-finite coordinates give 0.
int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// The exact sign (−1, 0 or +1) of the signed area ×2 of (a, b, c): +1 when counter-clockwise,
/// 0 exactly when collinear. Non-finite coordinates give 0.
int orient2d(const glm::dvec2& a, const glm::dvec2& b, const glm::dvec2& c);

/// How many orient3d()/orient2d() calls of this thread the double filter could not decide, so
/// that they were evaluated exactly (for tests and measurements).
long long exactOrientationCount();

/// Closed segment [a, b] (possibly a point) against closed triangle (p, q, r) (possibly
/// degenerate).
bool segmentTriangle(const Vec3& a, const Vec3& b, const Vec3& p, const Vec3& q, const Vec3& r);

/// Closed triangles (a0, a1, a2) and (b0, b1, b2), either possibly degenerate.
bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0, const Vec3& b1,
                        const Vec3& b2);

}  // namespace untangle
