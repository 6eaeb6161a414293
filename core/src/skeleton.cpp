#include "untangle/core/skeleton.h"

#include <cassert>

namespace untangle {

Skeleton::Skeleton(std::vector<Node> nodes) : nodes_(std::move(nodes)) {
  for (int i = 0; i < nodeCount(); ++i) assert(parent(i) < i && parent(i) >= -1);
}

int Skeleton::find(std::string_view name) const {
  for (int i = 0; i < nodeCount(); ++i)
    if (nodes_[static_cast<size_t>(i)].name == name) return i;
  return -1;
}

bool Skeleton::isAncestorOrSelf(int ancestor, int node) const {
  // Parents come before children, so the walk can stop as soon as it passes below `ancestor`.
  while (node > ancestor) node = parent(node);
  return node == ancestor;
}

LimbTree::LimbTree(const Skeleton& skeleton, const std::vector<bool>& isLimb) {
  assert(isLimb.size() == static_cast<size_t>(skeleton.nodeCount()));
  const size_t n = isLimb.size();
  limbParent_.assign(n, kNotALimb);
  children_.assign(n, {});
  // nearestLimb[i]: the limb at or above node i (−1 when none); valid because parents come first.
  std::vector<int> nearestLimb(n, -1);
  for (int i = 0; i < skeleton.nodeCount(); ++i) {
    const int p = skeleton.parent(i);
    const int above = p < 0 ? -1 : nearestLimb[static_cast<size_t>(p)];
    if (isLimb[static_cast<size_t>(i)]) {
      limbs_.push_back(i);
      limbParent_[static_cast<size_t>(i)] = above;
      if (above >= 0) children_[static_cast<size_t>(above)].push_back(i);
      nearestLimb[static_cast<size_t>(i)] = i;
    } else {
      nearestLimb[static_cast<size_t>(i)] = above;
    }
  }
  for (int leaf : limbs_) {
    if (!limbChildren(leaf).empty()) continue;
    std::vector<int> member;
    for (int limb = leaf; limb >= 0; limb = limbParent(limb)) member.insert(member.begin(), limb);
    members_.push_back(std::move(member));
  }
}

int LimbTree::positionInMember(std::span<const int> member, int limb) {
  for (size_t i = 0; i < member.size(); ++i)
    if (member[i] == limb) return static_cast<int>(i);
  return -1;
}

}  // namespace untangle
