// Pose: the local transform of every node at one instant, and forward kinematics.
#pragma once

#include <span>
#include <utility>
#include <vector>

#include "untangle/core/math.h"
#include "untangle/core/skeleton.h"

namespace untangle {

/// Local rotation, translation and scale per node (structure of arrays, indexed like the
/// skeleton's nodes). Joints turn by `rotations`; the root moves by its translation. Translation
/// and scale are kept per node because glTF animations may drive them on any node.
struct Pose {
  std::vector<Quat> rotations;
  std::vector<Vec3> translations;
  std::vector<Vec3> scales;
  /// Morph target weights per node, from weights tracks; empty = the node's default weights.
  std::vector<std::vector<double>> weights;

  /// The rest pose of `skeleton` (each node's rest TRS).
  static Pose rest(const Skeleton& skeleton);
  int nodeCount() const { return static_cast<int>(rotations.size()); }
  Transform local(int node) const;
};

/// Forward kinematics: world[i] = world[parent] · local[i], with local = T·R·S from `pose` or the
/// node's fixed matrix. `world` must hold skeleton.nodeCount() matrices; roots use `rootWorld`.
void computeWorld(const Skeleton& skeleton, const Pose& pose, std::span<Mat4> world,
                  const Mat4& rootWorld = Mat4(1.0));

/// Recomputes world transforms of `node` and all its descendants only (the rest of `world` must
/// already be current). Cost is proportional to the number of nodes after `node`.
void updateWorldFrom(const Skeleton& skeleton, const Pose& pose, int node, std::span<Mat4> world,
                     const Mat4& rootWorld = Mat4(1.0));

/// Per node whose rotation differs between `a` and `b`, the turn Δ = b · a⁻¹ (in the parent's
/// frame, the shorter way: w ≥ 0) that takes a's rotation to b's.
std::vector<std::pair<int, Quat>> turnsBetween(const Pose& a, const Pose& b);

}  // namespace untangle
