// Character: a skeleton with the geometry of its limbs and the limits of its joints.
#pragma once

#include <string>
#include <vector>

#include "untangle/core/joint_limits.h"
#include "untangle/core/mesh.h"
#include "untangle/core/pose.h"
#include "untangle/core/skeleton.h"

namespace untangle {

/// One mesh as instantiated by one node (all its triangle primitives concatenated). A glTF mesh
/// used by two nodes gives two instances. Rigid instances move with `node`:
/// world = world(node) · stored. Skinned instances follow their joints (linear blend skinning,
/// glTF rules: v = Σ wᵢ · world(jointᵢ) · inverseBindᵢ · stored; the node's own transform is
/// ignored). Morph targets add position deltas before skinning.
struct MeshInstance {
  int node = -1;      ///< skeleton index of the node that instantiates the mesh
  std::string label;  ///< where it came from, for messages, e.g. "meshes[0] on nodes[3]"
  int sourceMesh = -1;       ///< index of the glTF mesh (−1 when built in code)
  int droppedTriangles = 0;  ///< triangles with a repeated index or zero stored area (rule 3)
  TriangleMesh mesh;  ///< stored (bind-pose) positions; degenerate triangles already dropped
  std::vector<int> triangleLimb;  ///< the limb (skeleton node) owning each triangle

  std::vector<std::vector<glm::vec3>> morphTargets;  ///< POSITION deltas, vertexCount each
  std::vector<double> morphWeights;                  ///< default weights, one per target

  std::vector<int> joints;        ///< skin joints as skeleton nodes; empty for a rigid instance
  std::vector<Mat4> inverseBind;  ///< one per joint (identity when the file has none)
  std::vector<uint32_t> influenceStart;  ///< vertexCount + 1 offsets into the arrays below
  std::vector<uint16_t> influenceJoint;  ///< index into `joints`
  std::vector<float> influenceWeight;    ///< normalized: they sum to 1 per vertex

  bool skinned() const { return !joints.empty(); }
};

/// Fills `instance.triangleLimb` for a skinned instance (docs/COLLISION_POLICY.md rule 4): each
/// triangle belongs to the joint with the largest sum of its three vertices' weights, ties going to
/// the lower index in `joints`.
void assignSkinnedTriangles(MeshInstance& instance);

struct Character {
  std::string name;
  Skeleton skeleton;
  std::vector<JointLimits> limits;  ///< one per node; JointLimits::free() where none are known
  std::vector<MeshInstance> meshes;

  /// Nodes that own at least one triangle (the limbs), as flags indexed by node.
  std::vector<bool> limbFlags() const;
  LimbTree limbTree() const;
  int triangleCount() const;
  /// Triangles owned by each node.
  std::vector<int> trianglesPerNode() const;
  /// The name a limb is reported by (docs/COLLISION_POLICY.md rule 4): the node name, `#index` for an
  /// unnamed node, `name#index` when two limbs share a name. `index` is the node's index in the
  /// source file when known (`sourceIndex`), else its skeleton index.
  std::string limbName(int node) const;
  /// limbName of every limb, indexed by node; "" for nodes that are not limbs.
  std::vector<std::string> limbNames() const;
  /// The name every node is reported by as a joint (a report's changed joints): a limb's limbName;
  /// another node's name, `name#index` when another node has that name (RobotExpressive's two
  /// `Torso`s, its `Head` node above the `Head` limb).
  std::vector<std::string> jointNames() const;
  std::vector<int> sourceIndex;  ///< skeleton node → index in the source file (may be empty)
  /// The node's index in the source file (sourceIndex), its skeleton index when that is empty.
  int fileIndex(int node) const { return sourceIndex.empty() ? node : sourceIndex[static_cast<size_t>(node)]; }
};

/// A random pose for tests and benchmarks: each limited joint uniform within its limits, each free
/// joint (glTF files carry no limits) turned from rest by up to `freeAmplitude` radians about a
/// random axis; the root keeps its rest transform; translations and scales stay at rest.
Pose randomPose(const Character& character, Random& random, double freeAmplitude);

}  // namespace untangle
