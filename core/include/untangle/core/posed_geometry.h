// Posed geometry: the arithmetic that places a character's stored meshes at a pose (morph targets,
// rigid attachment, linear blend skinning with glTF rules), smooth vertex normals, and the
// projection of a joint rotation onto the joint's axes. One implementation of each, shared by the
// planner, the humanoid, the collision backends (PosedMeshes) and the glTF writer, so that every
// part of untangle poses a vertex with exactly the same double-precision operations — results are
// bit-for-bit the same wherever they are computed.
//
// The small rotation helpers rotationOf() and anyPerpendicular() live in core/math.h.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/joint_limits.h"
#include "untangle/core/math.h"

namespace untangle {

/// Stored position of vertex `v` plus its morph target deltas: p + Σ weights[t] · target[t][v],
/// over the targets the instance has (extra weights are ignored; zero weights add nothing).
Vec3 morphedPosition(const MeshInstance& mesh, std::span<const double> weights, size_t v);

/// The skinning matrix of skin joint `j` (an index into mesh.joints): world(joint) · inverseBind[j].
/// `world` holds every node's world transform (computeWorld).
inline Mat4 skinningMatrix(const MeshInstance& mesh, std::span<const Mat4> world, size_t j) {
  return world[static_cast<size_t>(mesh.joints[j])] * mesh.inverseBind[j];
}

/// skinningMatrix() of every skin joint, into `out` (resized).
void skinningMatrices(const MeshInstance& mesh, std::span<const Mat4> world, std::vector<Mat4>& out);

/// Linear blend skinning of vertex `v` at (morphed) position `p`: Σᵢ wᵢ · (S[jointᵢ] · p), with
/// `skinning` from skinningMatrices(). Each matrix transforms the point before the weighted sum
/// (not the sum of matrices: that is blendedSkinningMatrix, and differs in the last bits).
Vec3 skinVertex(const MeshInstance& mesh, std::span<const Mat4> skinning, size_t v, const Vec3& p);

/// Σᵢ wᵢ · S[jointᵢ]: the matrix that skins vertex `v` (for its local scale, e.g. |det|^(1/3)).
Mat4 blendedSkinningMatrix(const MeshInstance& mesh, std::span<const Mat4> skinning, size_t v);

/// World positions of every vertex of `mesh` for node transforms `world`: skinned instances by
/// skinVertex(), rigid ones by world(mesh.node), after morphedPosition() with `morphWeights`
/// (empty: the stored positions, default weights not applied).
std::vector<Vec3> posedPositions(const MeshInstance& mesh, std::span<const Mat4> world,
                                 std::span<const double> morphWeights = {});

/// Smooth vertex normals (docs/COLLISION_POLICY.md rule 8): for each vertex, the normalized sum of the
/// un-normalized face normals cross(p1 − p0, p2 − p0) of every triangle of `indices` that touches
/// its weld group (`weld[v]`: the group's smallest vertex, weldByPosition()). The sum is divided by
/// its length. A vertex whose sum is zero gets the zero vector: callers pick their fallback.
std::vector<Vec3> vertexNormals(std::span<const uint32_t> indices, std::span<const uint32_t> weld,
                                std::span<const Vec3> positions);

/// The rotation offset from rest `offset` projected onto the joint's axes: its angles about the
/// joint's degrees of freedom (JointLimits::angles) with the angles about the axes the joint does
/// not have set to zero, as a rotation again. A hinge keeps only the turn about its axis. Limits
/// are not applied (see JointLimits::contains and clamp). Meaningless for a free joint.
Quat projectOntoAxes(const JointLimits& limits, const Quat& offset);

}  // namespace untangle
