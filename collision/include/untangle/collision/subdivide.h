// Loop subdivision of a mesh instance with OpenMesh, for benchmark meshes of any detail.
#pragma once

#include "untangle/core/character.h"

namespace untangle {

/// `instance` subdivided `times` times by OpenMesh's Loop subdivider (4^times as many triangles),
/// after welding its vertices by position. Skin weights are carried over by subdividing them with
/// the same stencils (Loop is linear in the vertex data), then keeping each vertex's four largest
/// and renormalizing; triangles are then assigned to joints by the rule of assignSkinnedTriangles.
/// A rigid instance keeps its limb. Morph targets are dropped.
MeshInstance loopSubdivide(const MeshInstance& instance, int times);

}  // namespace untangle
