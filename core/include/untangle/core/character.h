// Character: a skeleton with the geometry of its limbs and the limits of its joints.
#pragma once

#include <string>
#include <vector>

#include "untangle/core/joint_limits.h"
#include "untangle/core/mesh.h"
#include "untangle/core/skeleton.h"

namespace untangle {

/// A mesh that moves rigidly with one node: world position = world(node) · stored position.
struct RigidMesh {
  int node = -1;
  TriangleMesh mesh;
};

struct Character {
  std::string name;
  Skeleton skeleton;
  std::vector<JointLimits> limits;  ///< one per node; JointLimits::free() where none are known
  std::vector<RigidMesh> rigidMeshes;

  /// Nodes that carry triangles (the limbs), as flags indexed by node.
  std::vector<bool> limbFlags() const;
  LimbTree limbTree() const;
  int triangleCount() const;
};

}  // namespace untangle
