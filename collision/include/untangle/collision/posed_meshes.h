// World-space vertex positions of every mesh instance at one pose, in double precision, with morph
// targets, linear blend skinning (glTF rules) and the skin offset of docs/COLLISION_POLICY.md rule 8.
// Computed lazily per instance, and only again when what it depends on changed.
#pragma once

#include <algorithm>
#include <span>
#include <vector>

#include "untangle/collision/setup.h"

namespace untangle {

class PosedMeshes {
 public:
  /// `withSkin` false poses the exact surfaces whatever the setup's skin offset.
  explicit PosedMeshes(const CollisionSetup& setup, bool withSkin = true);

  /// Poses from world transforms of every node and the pose's morph weights (may be null: defaults).
  void setPose(std::span<const Mat4> world, const Pose* pose);
  /// The meshes as stored (the bind pose of rule 5b), each vertex offset by D/σ.
  void setBindPose();

  /// World positions of `instance` (computed on first use after a change). The span stays valid
  /// for the object's lifetime: its storage is sized once, and a vertex is written only when it is
  /// computed for a later pose.
  std::span<const Vec3> positions(int instance);
  /// The same span, current at least at `vertices` (the others may hold an earlier pose's): a
  /// skinned instance without a skin offset skins only those (every vertex otherwise, and when
  /// `vertices` is empty).
  std::span<const Vec3> positions(int instance, std::span<const uint32_t> vertices);
  /// A skinned instance's skinning matrix world(joint) · inverseBind of its skin joint `j`.
  const Mat4& skinMatrix(int instance, size_t j) const { return state_[static_cast<size_t>(instance)].joints[j]; }
  /// Whether the instance's vertices are the stored ones blended by their joints alone: skinned,
  /// posed (not the bind pose), no morph weight in use, no skin offset.
  bool plainSkin(int instance) const {
    const State& s = state_[static_cast<size_t>(instance)];
    return setup_.character().meshes[static_cast<size_t>(instance)].skinned() && !s.bind && skin_ == 0.0 &&
           std::all_of(s.weights.begin(), s.weights.end(), [](double w) { return w == 0.0; });
  }
  /// One vertex of a rigid instance without posing the others (same arithmetic as positions()).
  Vec3 rigidVertex(int instance, uint32_t v);
  /// Whether `instance` may have moved since the previous setPose.
  bool moved(int instance) const { return state_[static_cast<size_t>(instance)].moved; }
  /// For a skinned instance: whether skin joint `j` moved at the previous setPose (all true after
  /// a morph-weight change or a change of mode).
  bool jointMoved(int instance, size_t j) const {
    const State& s = state_[static_cast<size_t>(instance)];
    return s.moved && s.jointChangedAt[j] == s.version;
  }
  /// True for a rigid instance whose node's world transform is a rotation and uniform scale (then
  /// `rigidLocal` holds its geometry in the node's frame, the same at every such pose).
  bool similarity(int instance) const {
    const State& s = state_[static_cast<size_t>(instance)];
    return !s.bind && s.sigma > 0.0 && !setup_.character().meshes[static_cast<size_t>(instance)].skinned();
  }
  /// Node-frame positions of a rigid instance (morph and offset applied); see similarity().
  std::span<const Vec3> rigidLocal(int instance);
  /// True when rigidLocal(instance) is the instance's stored geometry: its own morph weights, no
  /// skin offset (then every PosedMeshes of the setup holds the same).
  bool storedGeometry(int instance) const {
    return skin_ == 0.0 && state_[static_cast<size_t>(instance)].weights == setup_.character().meshes[static_cast<size_t>(instance)].morphWeights;
  }
  /// Changes whenever rigidLocal(instance) changes.
  long long localVersion(int instance) const { return state_[static_cast<size_t>(instance)].localVersion; }
  /// The uniform scale σ of a rigid instance's node transform (valid when similarity()).
  double scale(int instance) const { return state_[static_cast<size_t>(instance)].sigma; }
  /// The world transform of a rigid instance's node.
  const Mat4& rigidMatrix(int instance) const { return state_[static_cast<size_t>(instance)].matrix; }

 private:
  struct State {
    Mat4 matrix{0.0};                 // rigid: world(node); skinned: unused
    std::vector<Mat4> joints;         // skinned: world(joint) · inverseBind
    long long version = 0;            // skinned: counts the poses that moved it, and setBindPose calls
    std::vector<long long> jointChangedAt;  // skinned: the version each joint last changed at
    long long allChangedAt = 1;       // skinned: the version every vertex last changed at
    std::vector<long long> skinnedAt; // skinned: the version each vertex of `world` was skinned at
    std::vector<double> weights;      // morph weights in use
    std::vector<Vec3> local;          // rigid: stored + morph − (D/σ)·normal, in the node's frame
    double localSigma = -1.0;         // σ that `local` was offset for
    bool localValid = false;
    std::vector<Vec3> world;
    bool worldValid = false;
    bool moved = true;
    bool bind = false;
    double sigma = -1.0;              // rigid: similarity scale of `matrix`, −1 when not one
    long long localVersion = 0;
  };
  void updateLocal(int instance, double sigma);
  void computeSkinned(int instance, std::span<const uint32_t> only = {});
  void computeBind(int instance);

  const CollisionSetup& setup_;
  double skin_;
  std::vector<State> state_;
  std::vector<std::vector<Mat4>> restJoints_;  // per instance, for setBindPose
};

/// Moves each position inward along its vertex normal (rule 8): n = vertexNormals() of the
/// instance's triangles at `positions` (core/posed_geometry.h); `distance[v]` per vertex (or one
/// value for all when the span has one element). Zero sums leave the vertex in place.
void offsetAlongNormals(const MeshInstance& mesh, std::span<const uint32_t> weld, std::span<Vec3> positions,
                        std::span<const double> distance);

}  // namespace untangle
