// Internal: the exact limb-pair test of the reference backend, also used for the rest-pose filter.
#pragma once

#include "untangle/collision/posed_meshes.h"

namespace untangle {

/// True when a triangle of limb `a` and one of limb `b` intersect (rule 7), ignoring triangle
/// pairs of one instance that share a welded vertex (rule 6). All triangle pairs whose bounds
/// overlap are tested: bounds filter against the other limb's box, then a sweep along x.
bool limbsIntersectExactly(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, CollisionStats* stats);

}  // namespace untangle
