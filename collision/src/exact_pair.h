// Internal: the exact limb-pair test of the reference backend, also used for the rest-pose filter.
#pragma once

#include "box.h"
#include "untangle/collision/posed_meshes.h"

namespace untangle {

/// True when a triangle of limb `a` and one of limb `b` intersect (docs/COLLISION_POLICY.md
/// rule 7), ignoring triangle pairs of one instance that share a welded vertex (rule 6). All
/// triangle pairs whose closed bounds overlap are tested, with the exact triangle test: bounds
/// filter against the other limb's box, then a sweep along x. Exact, without exception.
bool limbsIntersectExactly(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, CollisionStats* stats);
/// The same test counting the intersecting triangle pairs, up to `stopAt` (the measure of
/// CollisionBackend::overlap).
size_t intersectingTrianglePairs(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, CollisionStats* stats, size_t stopAt);
/// The closed bounds of a limb's triangles: two limbs whose bounds do not overlap do not
/// intersect, the first thing both tests above check.
Box limbBounds(const CollisionSetup& setup, PosedMeshes& posed, int limb);
/// intersectingTrianglePairs with the two limbs' limbBounds already known (the rest-pose test
/// computes every limb's once).
size_t intersectingTrianglePairs(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, const Box& ba, const Box& bb, CollisionStats* stats,
                                 size_t stopAt);

}  // namespace untangle
