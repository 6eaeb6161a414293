#include "untangle/core/pose.h"

#include <cassert>

namespace untangle {

Pose Pose::rest(const Skeleton& skeleton) {
  Pose pose;
  const size_t n = static_cast<size_t>(skeleton.nodeCount());
  pose.rotations.resize(n);
  pose.translations.resize(n);
  pose.scales.resize(n);
  pose.weights.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Transform& rest = skeleton.nodes()[i].rest;
    pose.rotations[i] = rest.rotation;
    pose.translations[i] = rest.translation;
    pose.scales[i] = rest.scale;
  }
  return pose;
}

Transform Pose::local(int node) const {
  const size_t i = static_cast<size_t>(node);
  return Transform{translations[i], rotations[i], scales[i]};
}

namespace {
Mat4 localMatrix(const Skeleton& skeleton, const Pose& pose, int i) {
  const Node& node = skeleton.node(i);
  return node.matrix ? *node.matrix : pose.local(i).matrix();
}
}  // namespace

void computeWorld(const Skeleton& skeleton, const Pose& pose, std::span<Mat4> world,
                  const Mat4& rootWorld) {
  assert(world.size() == static_cast<size_t>(skeleton.nodeCount()));
  assert(pose.nodeCount() == skeleton.nodeCount());
  for (int i = 0; i < skeleton.nodeCount(); ++i) {
    const int p = skeleton.parent(i);
    world[static_cast<size_t>(i)] =
        (p < 0 ? rootWorld : world[static_cast<size_t>(p)]) * localMatrix(skeleton, pose, i);
  }
}

void updateWorldFrom(const Skeleton& skeleton, const Pose& pose, int node, std::span<Mat4> world,
                     const Mat4& rootWorld) {
  assert(world.size() == static_cast<size_t>(skeleton.nodeCount()));
  // Descendants of `node` follow it in topological order but may be interleaved with other
  // subtrees; isAncestorOrSelf() picks them out.
  for (int i = node; i < skeleton.nodeCount(); ++i) {
    if (!skeleton.isAncestorOrSelf(node, i)) continue;
    const int p = skeleton.parent(i);
    world[static_cast<size_t>(i)] =
        (p < 0 ? rootWorld : world[static_cast<size_t>(p)]) * localMatrix(skeleton, pose, i);
  }
}

std::vector<std::pair<int, Quat>> turnsBetween(const Pose& a, const Pose& b) {
  std::vector<std::pair<int, Quat>> turns;
  for (size_t node = 0; node < a.rotations.size(); ++node) {
    if (angleBetween(a.rotations[node], b.rotations[node]) < 1e-9) continue;
    Quat delta = glm::normalize(b.rotations[node] * glm::conjugate(a.rotations[node]));
    if (delta.w < 0) delta = -delta;
    turns.push_back({static_cast<int>(node), delta});
  }
  return turns;
}

}  // namespace untangle
