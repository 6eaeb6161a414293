// Skeleton: the node tree of a character, its limb tree and its members (DESIGN.md "Words").
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "untangle/core/math.h"

namespace untangle {

/// One node of the scene graph. A node whose `matrix` is set has a fixed local transform
/// (glTF forbids animating such nodes); otherwise its rest local transform is `rest` (T·R·S).
struct Node {
  std::string name;
  int parent = -1;  ///< index of the parent node, -1 for a root; always smaller than this index
  Transform rest;
  std::optional<Mat4> matrix;

  Mat4 restLocal() const { return matrix ? *matrix : rest.matrix(); }
};

/// The node tree in topological order: every parent comes before its children, so one forward
/// pass computes world transforms. Immutable after construction.
class Skeleton {
 public:
  Skeleton() = default;
  /// `nodes` must be in topological order (asserted); see `sortTopologically` for other orders.
  explicit Skeleton(std::vector<Node> nodes);

  int nodeCount() const { return static_cast<int>(nodes_.size()); }
  const Node& node(int i) const { return nodes_[static_cast<size_t>(i)]; }
  std::span<const Node> nodes() const { return nodes_; }
  int parent(int i) const { return node(i).parent; }
  /// Index of the first node with this name, -1 when there is none.
  int find(std::string_view name) const;
  /// True when `ancestor` is `node` or lies on the path from `node` to its root.
  bool isAncestorOrSelf(int ancestor, int node) const;

 private:
  std::vector<Node> nodes_;
};

/// The skeleton restricted to limbs (nodes that carry triangles): nodes without triangles are
/// skipped over, so a limb's parent is its nearest ancestor that is a limb. Members are the chains
/// of limbs from a root limb to each leaf limb (paper section 4.1), ordered by leaf node index.
class LimbTree {
 public:
  LimbTree() = default;
  /// `isLimb[i]` says whether node i carries triangles (size = skeleton.nodeCount()).
  LimbTree(const Skeleton& skeleton, const std::vector<bool>& isLimb);

  /// The limbs, as node indices in increasing order.
  std::span<const int> limbs() const { return limbs_; }
  bool isLimb(int node) const { return limbParent_[static_cast<size_t>(node)] != kNotALimb; }
  /// Nearest ancestor limb of limb `node`, or -1 for a root limb.
  int limbParent(int node) const { return limbParent_[static_cast<size_t>(node)]; }
  std::span<const int> limbChildren(int node) const { return children_[static_cast<size_t>(node)]; }
  /// Each member lists node indices from its root limb to its leaf limb.
  std::span<const std::vector<int>> members() const { return members_; }
  /// True when one of the two limbs is the other's limb parent (DESIGN.md policy rule (a)).
  bool adjacent(int a, int b) const { return limbParent(a) == b || limbParent(b) == a; }
  /// Index of `limb` in `member` (0 = root limb), -1 when the member does not contain it.
  static int positionInMember(std::span<const int> member, int limb);

 private:
  static constexpr int kNotALimb = -2;
  std::vector<int> limbs_;
  std::vector<int> limbParent_;
  std::vector<std::vector<int>> children_;
  std::vector<std::vector<int>> members_;
};

}  // namespace untangle
