// The mesh backend: one bounding-volume tree per limb part (topology by Embree's SAH builder,
// rtcBuildBVH with our own nodes; boxes in double), the narrow phase a traversal of the two parts'
// trees against each other that reaches the exact triangle test only where the two surfaces come
// within a box of each other, and stops at the first contact (DESIGN.md "The mesh backend",
// docs/COLLISION_POLICY.md rule 7).
//
// The exactness argument. Every node box holds the boxes of the triangles below it, computed in
// double from the positions the exact test uses (in the part's frame: the node's for rigid parts
// whose node transform is a rotation and uniform scale, possibly mirrored; world space for skinned
// parts and rigid ones under non-uniform scale or shear) and widened (widened(): kMargin = 1e-6 of
// the farthest corner's L1 norm, plus 1e-6) — far more than the rounding of mapping one frame into
// the other (a similarity in double: about 1e-16 of the coordinates and the translation, so while
// translations stay below about 1e9 times a part's size); the parts' own boxes are widened alike.
// Trees in a node's frame also keep an oriented box per node (fitOrientedBoxes: every vertex below
// it projected on near-principal axes, orthonormal to 1e-16, widened by the same pad), tested after
// the axis-aligned one. Two boxes are discarded only when an axis separates them (the three face
// axes of each box, conservative for parallel axes and by a slack of 1e-12 of the coordinates for
// the test's own rounding), so every triangle pair that intersects is reached, and decided by
// trianglesIntersect(), exact for the double inputs (coplanar and degenerate cases included) on
// the same world positions the reference backend uses. The backend therefore gives the reference
// backend's answer on every pose, skinned or rigid; tests/cross_validation_test.cpp checks it.
//
// A limb entirely inside another without any surface crossing is not a collision
// (docs/COLLISION_POLICY.md rule 7), and is not reported.
//
// Rigid parts keep their tree in their node's frame, built once and shared by the setup's
// backends (SharedTrees); the other part's boxes are mapped into that frame. Skinned parts (and
// rigid ones under non-uniform scale) keep theirs in world space: the topology built at the first
// pose, the boxes refitted when a joint they depend on moved (with a skin offset: when anything
// of their instance moved), and only once a pair's part boxes overlap. Such a part's box comes
// first, without skinning, from its joints' boxes of stored positions moved by their skinning
// matrices (hullBox: exact by convexity when the weights are ≥ 0, widened by how far their sum
// strays from 1; not with morph weights in use, a skin offset or the bind pose); its vertices are
// skinned, and boxed, only for a pair whose hulls meet.
#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <new>

#include <tbb/task_arena.h>

#include "box.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/pair_backend.h"
#include "untangle/collision/posed_meshes.h"
#include "untangle/collision/triangle_test.h"

namespace untangle {
namespace {

// An oriented box: centre, unit axes (columns), half extents. A part's bounds in world space; the
// nodes' own oriented boxes (OrientedBox, below) are tested in a part's frame instead.
struct Obb {
  Vec3 centre;
  Mat3 axes;
  Vec3 half;
};

// The box `b` of a frame that `m` (a rotation and uniform scale `sigma`, or identity) maps to world.
Obb obbOf(const Box& b, const Mat4& m, double sigma) {
  return {transformPoint(m, 0.5 * (b.lo + b.hi)), Mat3(m) / sigma, 0.5 * sigma * (b.hi - b.lo)};
}

// Separating-axis test of two oriented boxes (Ericson, Real-Time Collision Detection, 4.4.1).
bool overlaps(const Obb& a, const Obb& b) {
  Mat3 r, absR;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      r[i][j] = glm::dot(a.axes[i], b.axes[j]);
      absR[i][j] = std::abs(r[i][j]) + 1e-9;  // parallel edges: keep the test conservative
    }
  const Vec3 d = b.centre - a.centre;
  const Vec3 t(glm::dot(d, a.axes[0]), glm::dot(d, a.axes[1]), glm::dot(d, a.axes[2]));
  for (int i = 0; i < 3; ++i)
    if (std::abs(t[i]) > a.half[i] + b.half[0] * absR[i][0] + b.half[1] * absR[i][1] + b.half[2] * absR[i][2]) return false;
  for (int j = 0; j < 3; ++j)
    if (std::abs(t[0] * r[0][j] + t[1] * r[1][j] + t[2] * r[2][j]) >
        a.half[0] * absR[0][j] + a.half[1] * absR[1][j] + a.half[2] * absR[2][j] + b.half[j])
      return false;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = a.half[i1] * absR[i2][j] + a.half[i2] * absR[i1][j];
      const double rb = b.half[j1] * absR[i][j2] + b.half[j2] * absR[i][j1];
      if (std::abs(t[i2] * r[i1][j] - t[i1] * r[i2][j]) > ra + rb) return false;
    }
  return true;
}

constexpr double kMargin = 1e-6;  // relative widening of node boxes (double rounding is 1e-16)

// The pad every box of the trees, and the parts' own boxes, get: kMargin·(1 + the L1 norm of the
// box's farthest corner from the origin, at least that corner's distance).
double padOf(const Vec3& lo, const Vec3& hi) {
  const Vec3 far = glm::max(glm::abs(lo), glm::abs(hi));
  return kMargin * (1.0 + far.x + far.y + far.z);
}

// `b` widened by padOf.
Box widened(Box b) {
  const double pad = padOf(b.lo, b.hi);
  b.lo -= Vec3(pad);
  b.hi += Vec3(pad);
  return b;
}
constexpr unsigned kLeafSize = 4;  // triangles per leaf, at most (Embree's builder splits larger ones)

// One tree node. Nodes are in depth-first order: an inner node's first child follows it, its second
// is at `second`; a leaf holds `count` primitives from `first` in Tree::order.
struct Node {
  Vec3 centre, half;  // the box, as the separating-axis test uses it
  double size = 0.0;  // its largest extent: the larger box of a pair is split first
  uint32_t first = 0, count = 0, second = 0;
};

// A node's oriented box (trees in their node's frame only: fitOrientedBoxes), along the principal
// axes of the vertices below it: far thinner than the axis-aligned box over a small tilted patch.
struct OrientedBox {
  Mat3 axes{1.0};  // orthonormal columns
  Vec3 centre{0.0}, half{0.0};
};

// A part's tree: its nodes (depth first), their oriented boxes (trees in a node's frame only) and
// its primitives' triangles and corners leaf by leaf.
struct Tree {
  std::vector<Node> nodes;            // empty until built
  std::vector<OrientedBox> oriented;  // per node, for a tree in the node's frame (else empty)
  std::vector<uint32_t> order;        // primitives, leaf by leaf
  std::vector<uint32_t> corners;      // their vertices (3 per entry of `order`), contiguous for refits
  Box rootBox;
};

// One limb part: its triangles and the tree over them (its own, or the one its setup's backends share).
struct Part {
  int instance = -1;
  const std::vector<uint32_t>* indices = nullptr;  // the instance's triangles
  std::vector<uint32_t> triangles;                 // this part's triangles (primitive i = triangles[i])
  std::span<const Vec3> points;                    // tree-frame positions the boxes come from
  bool local = false;                              // tree in the node's frame
  long long builtVersion = -1;
  long long currentStamp = -1;  // pose at which ensureBuilt last found or made the tree current
  bool stale = true;  // a world-space tree whose instance moved since it was fitted
  std::vector<uint32_t> joints;  // skinned: the skin joints its vertices depend on
  std::vector<Box> jointBoxes;   // and, for each, the box of the stored positions it moves
  bool hull = false;             // skinned, weights ≥ 0: the part lies in its joints' boxes' hull
  double weightSlack = 0.0;      // the most a vertex's weights' sum strays from 1
  long long hullStamp = -1;      // pose at which frameBox came from that hull, not the vertices
  Tree own;                      // a tree of this backend's own
  const Tree* shared = nullptr;  // else the rigid tree every backend of the setup shares (SharedTrees)
  Box frameBox;                  // the root's box
  long long boundsStamp = -1;    // pose at which worldObb/worldBox below were computed
  long long looseStamp = -1;     // pose at which frameBox came from `vertices` or the hull, the tree not refitted
  std::vector<uint32_t> vertices;  // world-space parts: the vertices of its triangles, each once
  Obb worldObb;
  Box worldBox;
  const Tree& tree() const { return shared ? *shared : own; }
  bool built() const { return !tree().nodes.empty(); }
};

// The trees of rigid parts in their node's frame at their stored geometry
// (PosedMeshes::storedGeometry): the same for every mesh backend of one setup, so built once and
// shared while any of them lives (one backend per thread; a 2M-triangle character's trees take
// hundreds of MB). A part's tree is built by the first backend that asks for it while the others
// wait; claim() hands backends that start together different parts to build. A build runs
// isolated (MeshBackend::ensureBuilt), so a thread holding a slot never runs other work of the
// pool meanwhile, and no two slots wait on each other.
class SharedTrees {
 public:
  explicit SharedTrees(size_t parts) : slots_(parts) {}
  // Part p's tree, built by `build` at the first call.
  const Tree& get(size_t p, const std::function<void(Tree&)>& build) {
    Slot& s = slots_[p];
    if (s.ready.load(std::memory_order_acquire)) return s.tree;
    std::lock_guard lock(s.mutex);
    if (s.ready.load(std::memory_order_relaxed)) return s.tree;
    try {
      build(s.tree);
    } catch (...) {
      s.tree = Tree();
      throw;
    }
    s.ready.store(true, std::memory_order_release);
    return s.tree;
  }
  // A part no backend has claimed yet, SIZE_MAX when none is left.
  size_t claim() {
    const size_t p = next_.fetch_add(1, std::memory_order_relaxed);
    return p < slots_.size() ? p : SIZE_MAX;
  }

 private:
  struct Slot {
    std::mutex mutex;
    std::atomic<bool> ready{false};
    Tree tree;
  };
  std::vector<Slot> slots_;
  std::atomic<size_t> next_{0};
};

// What Embree's builder makes, in its own memory, before buildTree() copies it into Tree::nodes.
struct BuildNode {
  BuildNode* child[2] = {nullptr, nullptr};
  uint32_t count = 0;  // a leaf's primitives, stored after the node
  uint32_t* primitives() { return reinterpret_cast<uint32_t*>(this + 1); }
};

void* createNode(RTCThreadLocalAllocator alloc, unsigned, void*) {
  return new (rtcThreadLocalAlloc(alloc, sizeof(BuildNode), 16)) BuildNode;
}
void setNodeChildren(void* node, void** children, unsigned count, void*) {
  for (unsigned i = 0; i < count && i < 2; ++i) static_cast<BuildNode*>(node)->child[i] = static_cast<BuildNode*>(children[i]);
}
void setNodeBounds(void*, const RTCBounds**, unsigned, void*) {}  // boxes are recomputed in double
void* createLeaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t count, void*) {
  auto* leaf = new (rtcThreadLocalAlloc(alloc, sizeof(BuildNode) + count * sizeof(uint32_t), 16)) BuildNode;
  leaf->count = static_cast<uint32_t>(count);
  for (size_t i = 0; i < count; ++i) leaf->primitives()[i] = prims[i].primID;
  return leaf;
}

void failOnEmbreeError(void*, RTCError code, const char* message) {
  std::fprintf(stderr, "untangle: Embree error %d: %s\n", static_cast<int>(code), message ? message : "");
  std::abort();  // an Embree error here is a bug or an exhausted machine, not bad input
}

// The map from one tree's frame into another's: x ↦ r·x + t, a similarity (rotation and uniform
// scale `sigma`, possibly mirrored), with |r| for the separating-axis tests.
struct Frame {
  Mat3 r, absR;
  Vec3 t;
  double sigma = 1.0;
  double slack = 0.0;  // a relative 1e-12 of the coordinates and extents any node pair's test sees
};

// Whether node box `b` (its frame) mapped by `f` may overlap node box `a` (the target frame): the
// three axes of each, widened by f.slack against the rounding of the test itself.
bool overlaps(const Node& a, const Node& b, const Frame& f) {
  const Vec3 &ha = a.half, &hb = b.half;
  const Vec3 d = f.r * b.centre + f.t - a.centre;
  for (int k = 0; k < 3; ++k)
    if (std::abs(d[k]) > ha[k] + f.absR[0][k] * hb.x + f.absR[1][k] * hb.y + f.absR[2][k] * hb.z + f.slack) return false;
  for (int j = 0; j < 3; ++j)  // b's axes: the columns of r, of length sigma
    if (std::abs(glm::dot(f.r[j], d)) > glm::dot(f.absR[j], ha) + f.sigma * f.sigma * hb[j] + f.slack * f.sigma) return false;
  return true;
}

// The eigenvectors of a symmetric 3×3 matrix, nearly (cyclic Jacobi, Numerical Recipes 11.1), as
// orthonormal columns of a right-handed frame.
Mat3 eigenvectors(Mat3 a) {
  Mat3 v(1.0);  // v[p][r]: row r of eigenvector p
  // Near enough: any orthonormal axes bound the node, the eigenvectors only bound it tightest.
  for (int sweep = 0; sweep < 4; ++sweep) {
    const double off = std::abs(a[0][1]) + std::abs(a[0][2]) + std::abs(a[1][2]);
    if (off <= 1e-3 * (std::abs(a[0][0]) + std::abs(a[1][1]) + std::abs(a[2][2]))) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        const double apq = a[p][q];
        if (apq == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), sn = t * c, tau = sn / (1.0 + c);
        a[p][p] -= t * apq;
        a[q][q] += t * apq;
        a[p][q] = a[q][p] = 0.0;
        const int r = 3 - p - q;
        const double arp = a[r][p], arq = a[r][q];
        a[r][p] = a[p][r] = arp - sn * (arq + tau * arp);
        a[r][q] = a[q][r] = arq + sn * (arp - tau * arq);
        for (int k = 0; k < 3; ++k) {
          const double vp = v[p][k], vq = v[q][k];
          v[p][k] = vp - sn * (vq + tau * vp);
          v[q][k] = vq + sn * (vp - tau * vq);
        }
      }
  }
  v[0] = glm::normalize(v[0]);
  v[1] = glm::normalize(v[1] - glm::dot(v[1], v[0]) * v[0]);
  v[2] = glm::cross(v[0], v[1]);
  return v;
}

// The same for two nodes' oriented boxes (trees in their nodes' frames): the face axes of each
// (the 9 edge axes cost more than the node pairs they save), b's axes mapped by f (length σ, so
// b's tests are σ times the unit ones), widened by f.slack against the rounding.
bool overlaps(const OrientedBox& a, const OrientedBox& b, const Frame& f) {
  const Mat3 toA = glm::transpose(a.axes);
  const Mat3 m = toA * (f.r * b.axes);  // m[j][i]: component i of b's axis j in a's box frame
  const Vec3 t = toA * (f.r * b.centre + f.t - a.centre);
  const Vec3 &ha = a.half, &hb = b.half;
  const Mat3 am(glm::abs(m[0]), glm::abs(m[1]), glm::abs(m[2]));
  for (int i = 0; i < 3; ++i)
    if (std::abs(t[i]) > ha[i] + am[0][i] * hb.x + am[1][i] * hb.y + am[2][i] * hb.z + f.slack) return false;
  for (int j = 0; j < 3; ++j)
    if (std::abs(glm::dot(m[j], t)) > glm::dot(am[j], ha) + f.sigma * f.sigma * hb[j] + 2.0 * f.slack * f.sigma) return false;
  return true;
}

class MeshBackend final : public PairBackend {
 public:
  explicit MeshBackend(std::shared_ptr<const CollisionSetup> setup);
  ~MeshBackend() override { rtcReleaseDevice(device_); }
  MeshBackend(const MeshBackend&) = delete;
  MeshBackend& operator=(const MeshBackend&) = delete;

  std::string_view name() const override { return "mesh"; }
  void setPose(std::span<const Mat4> world, const Pose& pose) override {
    posed_.setPose(world, &pose);
    ++poseStamp_;
    // Only parts that depend on something that moved are refitted (a hand turning refits the hand).
    // With a skin offset a vertex also moves with its normal, which the neighbouring limb's
    // triangles and joints shape: then every part of a moved instance is stale.
    for (Part& part : parts_) {
      if (part.stale || !posed_.moved(part.instance)) continue;
      if (part.joints.empty() || setup_->skin() > 0.0) {
        part.stale = true;
        continue;
      }
      for (uint32_t j : part.joints) part.stale = part.stale || posed_.jointMoved(part.instance, j);
    }
    ++stats_.poses;
  }
  void update() override {
    for (Part& part : parts_) ensureBuilt(part);
  }
  // The same pairs, in the same order, as PairBackend's loop over every checked pair, with a broad
  // phase first: the parts' world boxes sorted and swept along the axis their centres spread most
  // on, so that only checked pairs of limbs with two parts' boxes overlapping go on to
  // partsCollide (an 840-limb rig has 350,000 checked pairs, a pose a few hundred near ones).
  void collidingPairs(std::vector<LimbPair>& out) override {
    if (!claimed_) claimSharedTrees();
    out.clear();
    sweep_.clear();
    Box centres;
    for (size_t p = 0; p < parts_.size(); ++p) {
      if (parts_[p].triangles.empty()) continue;
      prepareBounds(parts_[p]);
      worldBounds(parts_[p]);
      centres.add(0.5 * (parts_[p].worldBox.lo + parts_[p].worldBox.hi));
      sweep_.push_back(p);
    }
    const Vec3 spread = centres.hi - centres.lo;
    const int k = spread.x >= spread.y && spread.x >= spread.z ? 0 : spread.y >= spread.z ? 1 : 2;
    std::sort(sweep_.begin(), sweep_.end(), [&](size_t x, size_t y) {
      const double lx = parts_[x].worldBox.lo[k], ly = parts_[y].worldBox.lo[k];
      return lx < ly || (lx == ly && x < y);
    });
    candidates_.clear();
    active_.clear();
    for (const size_t p : sweep_) {
      const Box& box = parts_[p].worldBox;
      std::erase_if(active_, [&](size_t q) { return parts_[q].worldBox.hi[k] < box.lo[k]; });  // closed: touching stays
      const int limb = setup_->parts()[p].limb;
      for (const size_t q : active_) {
        const int other = setup_->parts()[q].limb;
        if (other != limb && box.overlaps(parts_[q].worldBox) && setup_->checked(limb, other))
          candidates_.push_back({std::min(limb, other), std::max(limb, other)});
      }
      active_.push_back(p);
    }
    std::sort(candidates_.begin(), candidates_.end(), [](const LimbPair& x, const LimbPair& y) { return std::pair{x.a, x.b} < std::pair{y.a, y.b}; });
    candidates_.erase(std::unique(candidates_.begin(), candidates_.end()), candidates_.end());
    for (const LimbPair& p : candidates_)
      if (pairCollides(p.a, p.b)) out.push_back(p);
  }

 private:
  bool pairCollides(int a, int b) override { return intersectingPairs(a, b, 1) > 0; }
  double pairOverlap(int a, int b) override { return static_cast<double>(intersectingPairs(a, b, SIZE_MAX)); }
  // The intersecting triangle pairs of limbs a and b, counted up to stopAt.
  size_t intersectingPairs(int a, int b, size_t stopAt) {
    ++stats_.pairQueries;
    size_t count = 0;
    for (int pa : setup_->partsOf(a))
      for (int pb : setup_->partsOf(b)) {
        count += partsCollide(parts_[static_cast<size_t>(pa)], parts_[static_cast<size_t>(pb)], stopAt - count);
        if (count >= stopAt) return count;
      }
    return count;
  }
  // The parts' boxes first; their trees are refitted only for a pair whose boxes overlap (most
  // pairs of a pose are apart: a query refits only what it touches).
  size_t partsCollide(Part& a, Part& b, size_t stopAt) {
    prepareBounds(a);
    prepareBounds(b);
    if (!boundsOverlap(a, b)) return 0;
    // A hull's box only rules a pair out: the vertices' boxes are tested before any tree is refitted.
    const bool tightenedA = tighten(a), tightenedB = tighten(b);
    if ((tightenedA || tightenedB) && !boundsOverlap(a, b)) return 0;
    ++stats_.boundsOverlaps;
    ensureBuilt(a);
    ensureBuilt(b);
    return treesCollide(a, b, stopAt);
  }
  bool boundsOverlap(Part& a, Part& b) {
    const Obb& oa = worldBounds(a);
    const Obb& ob = worldBounds(b);
    return a.worldBox.overlaps(b.worldBox) && overlaps(oa, ob);
  }
  // part.frameBox up to date for this pose: a world-space part whose tree is stale gets, without
  // the refit, the box of its joints' boxes moved by their skinning matrices where it may (hullBox,
  // nothing skinned), else the box of its vertices (the root box its refit would give).
  void prepareBounds(Part& part) {
    if (!part.built() || part.local || posed_.similarity(part.instance) || !part.stale) {
      ensureBuilt(part);
      return;
    }
    if (part.looseStamp == poseStamp_) return;
    const bool hull = part.hull && posed_.plainSkin(part.instance);
    part.frameBox = widened(hull ? hullBox(part) : vertexBox(part));
    part.hullStamp = hull ? poseStamp_ : -1;
    part.looseStamp = poseStamp_;
    part.boundsStamp = -1;
  }
  // The part's frameBox from its vertices where it came from the hull; false when it did not.
  bool tighten(Part& part) {
    if (part.hullStamp != poseStamp_) return false;
    part.frameBox = widened(vertexBox(part));
    part.hullStamp = -1;
    part.boundsStamp = -1;
    return true;
  }
  Box vertexBox(const Part& part) {
    const auto points = posed_.positions(part.instance, part.vertices);
    Box box;
    for (uint32_t v : part.vertices) box.add(points[v]);
    return box;
  }
  // Linear blend skinning puts a vertex at Σ wᵢ·Mᵢ·p, in the hull of its joints' Mᵢ·p when the
  // weights are ≥ 0 and sum to 1: so within the box of every joint's box of stored positions moved
  // by its matrix (8 corners each). A sum off 1 by s moves the point by at most s times its
  // coordinates: the box is widened by that.
  Box hullBox(const Part& part) {
    Box box;
    for (size_t i = 0; i < part.joints.size(); ++i) {
      const Mat4& m = posed_.skinMatrix(part.instance, part.joints[i]);
      const Box& b = part.jointBoxes[i];
      for (int c = 0; c < 8; ++c) box.add(transformPoint(m, Vec3(c & 1 ? b.hi.x : b.lo.x, c & 2 ? b.hi.y : b.lo.y, c & 4 ? b.hi.z : b.lo.z)));
    }
    const Vec3 pad = part.weightSlack * glm::max(glm::abs(box.lo), glm::abs(box.hi));
    box.lo -= pad;
    box.hi += pad;
    return box;
  }
  // The part's tree-frame box in world space.
  Obb worldObb(const Part& part) {
    return part.local ? obbOf(part.frameBox, posed_.rigidMatrix(part.instance), posed_.scale(part.instance))
                      : obbOf(part.frameBox, Mat4(1.0), 1.0);
  }
  // The same, and its axis-aligned bounds, computed once per pose.
  const Obb& worldBounds(Part& part) {
    if (part.boundsStamp == poseStamp_) return part.worldObb;
    part.worldObb = worldObb(part);
    const Obb& o = part.worldObb;
    for (int k = 0; k < 3; ++k) {
      const double r = std::abs(o.axes[0][k]) * o.half[0] + std::abs(o.axes[1][k]) * o.half[1] + std::abs(o.axes[2][k]) * o.half[2];
      part.worldBox.lo[k] = o.centre[k] - r;
      part.worldBox.hi[k] = o.centre[k] + r;
    }
    part.boundsStamp = poseStamp_;
    return part.worldObb;
  }
  // The first full query builds every rigid part's tree: backends that start together (a batch's
  // threads) first build the shared ones that nobody has claimed, each a different part.
  void claimSharedTrees() {
    claimed_ = true;
    for (size_t p; (p = shared_->claim()) != SIZE_MAX;)
      if (posed_.similarity(parts_[p].instance) && posed_.storedGeometry(parts_[p].instance)) ensureBuilt(parts_[p]);
  }
  void ensureBuilt(Part& part);
  void buildTree(const Part& part, Tree& tree);
  void refit(const Part& part, Tree& tree);
  void fitOrientedBoxes(const Part& part, Tree& tree);
  size_t treesCollide(const Part& a, const Part& b, size_t stopAt);
  size_t leavesCollide(const Part& a, const Node& na, const Part& b, const Node& nb, size_t stopAt);
  Vec3 worldVertex(const Part& part, uint32_t v) {
    return part.local ? posed_.rigidVertex(part.instance, v) : part.points[v];  // ensureBuilt made the part's current
  }

  std::vector<std::pair<uint32_t, uint32_t>> stack_;  // the traversal's node pairs still to visit
  std::vector<size_t> sweep_, active_;                // collidingPairs' broad phase: parts by box
  std::vector<LimbPair> candidates_;                  // and the checked pairs it leaves
  std::vector<Box> boxes_;                            // refit's scratch: every node's box
  long long poseStamp_ = 0;
  PosedMeshes posed_;
  RTCDevice device_ = nullptr;
  std::vector<Part> parts_;
  std::shared_ptr<SharedTrees> shared_;
  bool claimed_ = false;  // whether this backend has taken its share of building shared_
};

MeshBackend::MeshBackend(std::shared_ptr<const CollisionSetup> setup) : PairBackend(std::move(setup)), posed_(*setup_) {
  // "threads=0": a device asking for N threads would cap oneTBB's whole process at N for as long as
  // it lives (Embree sets max_allowed_parallelism to the largest count of its devices alive), so a
  // backend would serialize its caller's parallel loops. The builds run in the caller's arena.
  device_ = rtcNewDevice("threads=0");
  if (!device_) failOnEmbreeError(nullptr, rtcGetDeviceError(nullptr), "rtcNewDevice failed");
  rtcSetDeviceErrorFunction(device_, failOnEmbreeError, nullptr);
  const auto& meshes = setup_->character().meshes;
  parts_.resize(setup_->parts().size());
  shared_ = std::static_pointer_cast<SharedTrees>(setup_->backendShared(name(), [&] { return std::make_shared<SharedTrees>(parts_.size()); }));
  for (size_t p = 0; p < parts_.size(); ++p) {
    const LimbPart& src = setup_->parts()[p];
    Part& part = parts_[p];
    part.instance = src.instance;
    part.indices = &meshes[static_cast<size_t>(src.instance)].mesh.indices;
    part.triangles = src.triangles;
    const MeshInstance& mesh = meshes[static_cast<size_t>(src.instance)];
    for (uint32_t t : part.triangles)
      for (uint32_t k = 0; k < 3; ++k) part.vertices.push_back((*part.indices)[3 * t + k]);
    std::sort(part.vertices.begin(), part.vertices.end());
    part.vertices.erase(std::unique(part.vertices.begin(), part.vertices.end()), part.vertices.end());
    if (!mesh.skinned()) continue;
    std::vector<bool> uses(mesh.joints.size(), false);
    for (uint32_t t : part.triangles)
      for (uint32_t k = 0; k < 3; ++k) {
        const uint32_t v = (*part.indices)[3 * t + k];
        for (uint32_t i = mesh.influenceStart[v]; i < mesh.influenceStart[v + 1]; ++i) uses[mesh.influenceJoint[i]] = true;
      }
    for (uint32_t j = 0; j < uses.size(); ++j)
      if (uses[j]) part.joints.push_back(j);
    part.jointBoxes.resize(part.joints.size());
    part.hull = !part.joints.empty();
    for (uint32_t v : part.vertices) {
      part.hull = part.hull && mesh.influenceStart[v + 1] > mesh.influenceStart[v];
      double sum = 0.0;
      for (uint32_t i = mesh.influenceStart[v]; i < mesh.influenceStart[v + 1]; ++i) {
        const double w = mesh.influenceWeight[i];
        part.hull = part.hull && w >= 0.0;
        sum += w;
        const size_t at = static_cast<size_t>(std::lower_bound(part.joints.begin(), part.joints.end(), mesh.influenceJoint[i]) - part.joints.begin());
        part.jointBoxes[at].add(Vec3(mesh.mesh.positions[v]));
      }
      part.weightSlack = std::max(part.weightSlack, std::abs(sum - 1.0));
    }
  }
}

void MeshBackend::ensureBuilt(Part& part) {
  if (part.currentStamp == poseStamp_) return;  // nothing a tree depends on changes within a pose
  const bool local = posed_.similarity(part.instance);
  if (local) {
    part.points = posed_.rigidLocal(part.instance);
    if (part.built() && part.local && part.builtVersion == posed_.localVersion(part.instance)) {
      part.currentStamp = poseStamp_;
      return;
    }
  } else {
    if (part.built() && !part.local && !part.stale) {
      part.currentStamp = poseStamp_;
      return;
    }
    part.points = posed_.positions(part.instance, part.vertices);
  }
  // A new frame (or a rigid part's geometry changed: morph weights): a new topology; else a refit.
  // Isolated: while Embree's builder waits for its own tasks, this thread takes no other task of
  // the pool (a batch's next sample chunk would re-enter this backend, a shared build deadlock).
  auto build = [&](Tree& tree) {
    tbb::this_task_arena::isolate([&] {
      if (tree.nodes.empty() || local || part.local) buildTree(part, tree);
      refit(part, tree);
      if (local)
        fitOrientedBoxes(part, tree);
      else
        tree.oriented.clear();
    });
    ++stats_.bvhUpdates;
  };
  part.shared = local && posed_.storedGeometry(part.instance) ? &shared_->get(static_cast<size_t>(&part - parts_.data()), build) : nullptr;
  if (part.shared)
    part.own = Tree();
  else
    build(part.own);
  part.frameBox = part.tree().rootBox;
  part.local = local;
  part.builtVersion = local ? posed_.localVersion(part.instance) : -1;
  part.stale = false;
  part.boundsStamp = -1;
  part.hullStamp = -1;
  part.currentStamp = poseStamp_;
}

// The topology, by Embree's SAH builder over the triangles' boxes in the part's frame.
void MeshBackend::buildTree(const Part& part, Tree& tree) {
  tree.nodes.clear();
  tree.order.clear();
  if (part.triangles.empty()) return;
  std::vector<RTCBuildPrimitive> prims(part.triangles.size());
  for (size_t i = 0; i < prims.size(); ++i) {
    Box b;
    for (uint32_t k = 0; k < 3; ++k) b.add(part.points[(*part.indices)[3 * part.triangles[i] + k]]);
    prims[i] = {static_cast<float>(b.lo.x), static_cast<float>(b.lo.y), static_cast<float>(b.lo.z), 0,
                static_cast<float>(b.hi.x), static_cast<float>(b.hi.y), static_cast<float>(b.hi.z), static_cast<unsigned>(i)};
  }
  RTCBVH bvh = rtcNewBVH(device_);
  RTCBuildArguments args = rtcDefaultBuildArguments();
  args.buildQuality = RTC_BUILD_QUALITY_MEDIUM;
  args.maxDepth = 64;
  args.maxLeafSize = kLeafSize;
  args.bvh = bvh;
  args.primitives = prims.data();
  args.primitiveCount = prims.size();
  args.primitiveArrayCapacity = prims.size();
  args.createNode = createNode;
  args.setNodeChildren = setNodeChildren;
  args.setNodeBounds = setNodeBounds;
  args.createLeaf = createLeaf;
  const BuildNode* root = static_cast<const BuildNode*>(rtcBuildBVH(&args));
  // Depth first into Tree::nodes (an explicit stack: a degenerate tree may be deep).
  std::vector<std::pair<const BuildNode*, int64_t>> todo = {{root, -1}};  // node, and the parent whose `second` it is
  while (!todo.empty()) {
    const auto [node, parent] = todo.back();
    todo.pop_back();
    if (parent >= 0) tree.nodes[static_cast<size_t>(parent)].second = static_cast<uint32_t>(tree.nodes.size());
    Node out;
    if (!node->child[0]) {
      out.first = static_cast<uint32_t>(tree.order.size());
      out.count = node->count;
      tree.order.insert(tree.order.end(), const_cast<BuildNode*>(node)->primitives(), const_cast<BuildNode*>(node)->primitives() + node->count);
      tree.nodes.push_back(out);
      continue;
    }
    tree.nodes.push_back(out);
    todo.push_back({node->child[1], static_cast<int64_t>(tree.nodes.size()) - 1});
    todo.push_back({node->child[0], -1});  // the first child follows its parent
  }
  rtcReleaseBVH(bvh);
  tree.corners.resize(3 * tree.order.size());
  for (size_t i = 0; i < tree.order.size(); ++i)
    for (uint32_t k = 0; k < 3; ++k) tree.corners[3 * i + k] = (*part.indices)[3 * part.triangles[tree.order[i]] + k];
}

// Every node's box from the part's points, leaves widened by the margin (see the top of the file);
// children follow their parent, so one backward pass suffices.
void MeshBackend::refit(const Part& part, Tree& tree) {
  if (boxes_.size() < tree.nodes.size()) boxes_.resize(tree.nodes.size());
  for (size_t n = tree.nodes.size(); n-- > 0;) {
    Node& node = tree.nodes[n];
    Box& box = boxes_[n];
    if (node.count == 0) {
      const Box &l = boxes_[n + 1], &r = boxes_[node.second];
      box.lo = glm::min(l.lo, r.lo);
      box.hi = glm::max(l.hi, r.hi);
    } else {
      box = Box();
      for (uint32_t i = 3 * node.first; i < 3 * (node.first + node.count); ++i) box.add(part.points[tree.corners[i]]);
      box = widened(box);
    }
    node.centre = 0.5 * (box.lo + box.hi);
    node.half = 0.5 * (box.hi - box.lo);
    node.size = 2.0 * std::max({node.half.x, node.half.y, node.half.z});
  }
  tree.rootBox = tree.nodes.empty() ? Box() : boxes_[0];
}

// Every node's oriented box, for a tree in its node's frame (whenever such a tree is built): the
// axes from the covariance of the corners below it (moments about the root box's centre, summed
// bottom up), the extents from projecting them all (a subtree's primitives are contiguous in
// Tree::order: depth-first), widened as the axis-aligned boxes are. The exactness argument holds
// as for those: every corner lies inside (the axes are orthonormal to rounding, 1e-16, far below
// the margin).
void MeshBackend::fitOrientedBoxes(const Part& part, Tree& tree) {
  const size_t n = tree.nodes.size();
  tree.oriented.assign(n, {});
  std::vector<uint32_t> begin(n), end(n);  // the node's primitives in Tree::order
  struct Moments {
    Vec3 sum{0.0};
    Mat3 outer{0.0};
    double count = 0.0;
  };
  std::vector<Moments> m(n);
  const Vec3 origin = tree.nodes[0].centre;  // near every corner: fewer digits lost to cancellation
  std::vector<uint32_t> seen(part.points.size(), 0);  // the node (index + 1) that last projected each vertex
  for (size_t i = n; i-- > 0;) {  // children before parents
    const Node& node = tree.nodes[i];
    if (node.count > 0) {
      begin[i] = node.first, end[i] = node.first + node.count;
      for (uint32_t c = 3 * begin[i]; c < 3 * end[i]; ++c) {
        const Vec3 p = part.points[tree.corners[c]] - origin;
        m[i].sum += p;
        m[i].outer += glm::outerProduct(p, p);
        m[i].count += 1.0;
      }
    } else {
      begin[i] = begin[i + 1], end[i] = end[node.second];
      m[i].sum = m[i + 1].sum + m[node.second].sum;
      m[i].outer = m[i + 1].outer + m[node.second].outer;
      m[i].count = m[i + 1].count + m[node.second].count;
    }
    OrientedBox& box = tree.oriented[i];
    const Vec3 mean = m[i].sum / m[i].count;
    box.axes = eigenvectors(m[i].outer / m[i].count - glm::outerProduct(mean, mean));
    // Every vertex below the node projected, once each (a vertex is the corner of about six
    // triangles). The children's boxes' corners instead would be looser: twice the node pairs at
    // 2M triangles.
    const Mat3 toAxes = glm::transpose(box.axes);
    Box extent;
    for (uint32_t c = 3 * begin[i]; c < 3 * end[i]; ++c) {
      const uint32_t v = tree.corners[c];
      if (seen[v] == i + 1) continue;
      seen[v] = static_cast<uint32_t>(i + 1);
      extent.add(toAxes * part.points[v]);
    }
    box.centre = box.axes * (0.5 * (extent.lo + extent.hi));
    box.half = 0.5 * (extent.hi - extent.lo) + Vec3(padOf(node.centre - node.half, node.centre + node.half));
  }
}

// The two trees against each other, in a's frame; the larger box of a pair is split first. The
// intersecting triangle pairs, counted up to stopAt.
size_t MeshBackend::treesCollide(const Part& a, const Part& b, size_t stopAt) {
  const Tree &ta = a.tree(), &tb = b.tree();
  if (ta.nodes.empty() || tb.nodes.empty()) return 0;
  const Mat4 toA = (a.local ? glm::inverse(posed_.rigidMatrix(a.instance)) : Mat4(1.0)) * (b.local ? posed_.rigidMatrix(b.instance) : Mat4(1.0));
  Frame f;
  f.r = Mat3(toA);
  f.t = Vec3(toA[3]);
  for (int j = 0; j < 3; ++j)
    for (int k = 0; k < 3; ++k) f.absR[j][k] = std::abs(f.r[j][k]);
  f.sigma = std::cbrt(std::abs(glm::determinant(f.r)));
  // The slack against the test's rounding: 1e-12·(|centre a| + |d| + Σ half a + σ·Σ half b) for
  // the pair's nodes, bounded once for all pairs: every node lies in its tree's root box, so its
  // centre within reach = |c| + Σh of the origin, its half extents at most the root's, and
  // |d| ≤ σ·reach b + |t| + reach a. The oriented boxes' test uses it too: their centres and
  // extents are within a few reach of the origin, and its rounding some 1e-16 of that.
  const Node &ra = ta.nodes[0], &rb = tb.nodes[0];
  const double reachA = glm::length(ra.centre) + ra.half.x + ra.half.y + ra.half.z;
  const double reachB = glm::length(rb.centre) + rb.half.x + rb.half.y + rb.half.z;
  f.slack = 1e-12 * (3.0 * reachA + glm::length(f.t) + 2.0 * f.sigma * reachB);
  const bool oriented = !ta.oriented.empty() && !tb.oriented.empty();
  stack_.assign(1, {0u, 0u});
  size_t count = 0;
  while (!stack_.empty()) {
    const auto [ia, ib] = stack_.back();
    stack_.pop_back();
    const Node &na = ta.nodes[ia], &nb = tb.nodes[ib];
    ++stats_.nodePairs;
    if (!overlaps(na, nb, f) || (oriented && !overlaps(ta.oriented[ia], tb.oriented[ib], f))) continue;
    if (na.count > 0 && nb.count > 0) {
      count += leavesCollide(a, na, b, nb, stopAt - count);
      if (count >= stopAt) return count;
      continue;
    }
    if (nb.count > 0 || (na.count == 0 && na.size >= f.sigma * nb.size)) {
      stack_.push_back({na.second, ib});
      stack_.push_back({ia + 1, ib});
    } else {
      stack_.push_back({ia, nb.second});
      stack_.push_back({ia, ib + 1});
    }
  }
  return count;
}

// Every triangle pair of two leaves, world boxes first (closed: touching counts), then the exact test.
size_t MeshBackend::leavesCollide(const Part& a, const Node& na, const Part& b, const Node& nb, size_t stopAt) {
  struct Tri {
    uint32_t t;
    Vec3 v[3];
    Box box;
  };
  auto load = [&](const Part& p, uint32_t primitive) {
    Tri tri{p.triangles[p.tree().order[primitive]], {}, {}};
    for (uint32_t k = 0; k < 3; ++k) tri.box.add(tri.v[k] = worldVertex(p, (*p.indices)[3 * tri.t + k]));
    return tri;
  };
  size_t count = 0;
  Tri fromA[kLeafSize];  // a larger leaf (none from Embree's builder) is loaded triangle by triangle
  const uint32_t countA = std::min<uint32_t>(na.count, kLeafSize);
  for (uint32_t i = 0; i < countA; ++i) fromA[i] = load(a, na.first + i);
  for (uint32_t j = nb.first; j < nb.first + nb.count; ++j) {
    const Tri tb = load(b, j);
    for (uint32_t i = 0; i < na.count; ++i) {
      const Tri ta = i < countA ? fromA[i] : load(a, na.first + i);
      ++stats_.candidates;
      if (!ta.box.overlaps(tb.box) || (a.instance == b.instance && setup_->shareVertex(a.instance, ta.t, tb.t))) continue;
      ++stats_.exactTests;
      if (trianglesIntersect(ta.v[0], ta.v[1], ta.v[2], tb.v[0], tb.v[1], tb.v[2]) && ++count >= stopAt) return count;
    }
  }
  return count;
}

}  // namespace

std::unique_ptr<CollisionBackend> makeMeshBackend(std::shared_ptr<const CollisionSetup> setup) {
  return std::make_unique<MeshBackend>(std::move(setup));
}

}  // namespace untangle
