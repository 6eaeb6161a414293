// The mesh backend: one Embree BVH per limb part, the narrow phase by ray queries along triangle
// edges, every candidate confirmed by the exact triangle test (DESIGN.md "The mesh backend",
// docs/COLLISION_POLICY.md rule 7).
//
// The exactness argument. Two closed triangles intersect only if an edge of one meets the other
// (a degenerate triangle is the union of its edges), so for a limb pair every intersecting
// triangle pair is found by casting the edges of A into B's BVH and the edges of B into A's —
// provided each cast reports at least every triangle its edge meets. Each reported triangle is
// decided by trianglesIntersect(), exact for the double inputs (coplanar and degenerate cases
// included), on the same world positions the reference backend uses. Whether the proviso holds
// depends on the target part's BVH:
//
// - Node frame (rigid parts whose node transform is a rotation and uniform scale, possibly
//   mirrored): exact. The BVH holds user primitives whose bounds are the triangle's bounds widened
//   by kMargin·(1 + the corner's distance from the node origin), kMargin = 1e-6, and rounded
//   outwards to float; each ray is the edge lengthened by kMargin·(1 + |start|) at both ends, and
//   the edges are culled in double against the target's box widened the same way. Embree calls
//   occluded() for every primitive whose box its robust traversal reaches (RTC_SCENE_FLAG_ROBUST:
//   "avoids optimizations that reduce arithmetic accuracy"), with no float triangle test in
//   between. Rounding the ray to float moves it by at most 2^-24 ≈ 6e-8 of its coordinates and
//   length, which stays inside the margin for every edge shorter than about 8·(1 + the target's
//   distance from its node origin) node-frame units — any character mesh. So casts into rigid
//   parts miss nothing, and a pair of two such parts is decided exactly.
// - World space (skinned parts, and rigid parts whose node transform has a non-uniform scale or
//   a shear): not exact at grazing contact. These BVHs hold native Embree triangles over the posed
//   positions rounded to float, so Embree's float ray/triangle test chooses the candidates and only
//   the triangles it reports reach the exact test (occludedFilter()). That test is watertight
//   along the edges neighbouring triangles share, but works on vertices and rays that are off by
//   up to 2^-24 of their world coordinates, in float arithmetic, and Embree's own issue tracker
//   reports rays slipping through at vertices even in robust mode (embree issues #181, #387). So
//   an edge crossing may be missed when its point lies within about 2^-24·C/sin θ of the crossed
//   triangle's boundary (C: the largest world-coordinate magnitude involved, θ: the angle between
//   the edge and the triangle), and an edge lying in the triangle's plane (coplanar contact) gets
//   no reliable hit at all. A contact is missed only when every crossing of it, in both cast
//   directions, is such a case: a contact grazing within float precision — about 1e-7 m for a
//   character within 1 m of the origin, 6e-6 m at 100 m — or coplanar contact between two
//   world-space parts (against a rigid part the coplanar edge is confirmed exactly). The ray's
//   ends are lengthened by the margin, so crossings at an edge's ends are not the issue. The
//   reference backend has no such exception. tests/cross_validation_test.cpp measures both sides:
//   the two backends' pairs are identical on 14,000 random poses of the humanoid and the shared
//   models; an edge crossing 1e-7 m deep near another triangle's edge, up to 100 m from the origin,
//   was missed in 99 of 500 poses with skinned parts, never with rigid ones, never when 1e-3 m deep.
// - Either: an edge of zero length (coincident posed vertices) is not cast, so a triangle posed
//   into a single point is found only from the other limb's edges, i.e. not when that point
//   touches the inside of a triangle.
//
// A limb entirely inside another without any surface crossing is not a collision
// (docs/COLLISION_POLICY.md rule 7), and is not reported.
//
// Rigid parts (node transform a rotation and uniform scale) keep a BVH in their node's frame, built
// once; rays are moved into that frame. Skinned parts (and rigid ones under non-uniform scale) keep
// a BVH in world space, refitted (RTC_BUILD_QUALITY_REFIT) when their joints moved.
#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "box.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/pair_backend.h"
#include "untangle/collision/posed_meshes.h"
#include "untangle/collision/triangle_test.h"

namespace untangle {
namespace {

// An oriented box: centre, unit axes (columns), half extents.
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

constexpr uint32_t kChunk = 8;  // edges per culling box
constexpr uint32_t kGroup = 16;  // culling boxes per group box

// Whether box `b` of one frame, mapped by `m` (affine) into another, overlaps `target` there —
// tested on the target frame's axes only (the transformed box's bounds): cheap and conservative.
bool mappedOverlaps(const Box& b, const Mat4& m, const Box& target) {
  const Vec3 c = transformPoint(m, 0.5 * (b.lo + b.hi)), h = 0.5 * (b.hi - b.lo);
  for (int k = 0; k < 3; ++k) {
    const double r = std::abs(m[0][k]) * h.x + std::abs(m[1][k]) * h.y + std::abs(m[2][k]) * h.z;
    if (c[k] + r < target.lo[k] || c[k] - r > target.hi[k]) return false;
  }
  return true;
}

// One limb part: its BVH and the unique edges of its triangles with the triangles along each.
struct Part {
  int limb = -1, instance = -1;
  const std::vector<uint32_t>* indices = nullptr;  // the instance's triangles
  std::vector<uint32_t> triangles;                 // this part's triangles (primitive i = triangles[i])
  std::span<const Vec3> points;                    // BVH-frame positions the bounds come from
  bool local = false;                              // BVH in the node's frame
  long long builtVersion = -1;
  bool stale = true;  // a world-space BVH whose instance moved since it was fitted
  std::vector<uint32_t> joints;  // skinned: the skin joints its vertices depend on
  RTCScene scene = nullptr;
  RTCGeometry geometry = nullptr;
  Box frameBox;
  std::vector<uint32_t> edgeVertex;    // 2 per edge
  std::vector<uint32_t> edgeStart;     // edge count + 1 offsets into edgeTriangle
  std::vector<uint32_t> edgeTriangle;  // the part's triangles along each edge (instance indices)
  std::vector<Box> chunkBox;           // BVH-frame bounds of each run of kChunk edges
  std::vector<Box> groupBox;           // and of each run of kGroup chunks
  long long boundsStamp = -1;          // pose at which worldObb/worldBox below were computed
  Obb worldObb;
  Box worldBox;
};

constexpr double kMargin = 1e-6;  // relative widening of bounds and rays (float has 6e-8)

void primitiveBounds(const RTCBoundsFunctionArguments* args) {
  const Part& part = *static_cast<const Part*>(args->geometryUserPtr);
  const uint32_t t = part.triangles[args->primID];
  Box b;
  for (uint32_t k = 0; k < 3; ++k) b.add(part.points[(*part.indices)[3 * t + k]]);
  const double pad = kMargin * (1.0 + std::max(glm::length(b.lo), glm::length(b.hi)));
  RTCBounds* o = args->bounds_o;
  o->lower_x = std::nextafter(static_cast<float>(b.lo.x - pad), -INFINITY);
  o->lower_y = std::nextafter(static_cast<float>(b.lo.y - pad), -INFINITY);
  o->lower_z = std::nextafter(static_cast<float>(b.lo.z - pad), -INFINITY);
  o->upper_x = std::nextafter(static_cast<float>(b.hi.x + pad), INFINITY);
  o->upper_y = std::nextafter(static_cast<float>(b.hi.y + pad), INFINITY);
  o->upper_z = std::nextafter(static_cast<float>(b.hi.z + pad), INFINITY);
}

void failOnEmbreeError(void*, RTCError code, const char* message) {
  std::fprintf(stderr, "untangle: Embree error %d: %s\n", static_cast<int>(code), message ? message : "");
  std::abort();  // an Embree error here is a bug or an exhausted machine, not bad input
}

class MeshBackend final : public PairBackend {
 public:
  explicit MeshBackend(std::shared_ptr<const CollisionSetup> setup);
  ~MeshBackend() override;
  MeshBackend(const MeshBackend&) = delete;
  MeshBackend& operator=(const MeshBackend&) = delete;

  std::string_view name() const override { return "mesh"; }
  void setPose(std::span<const Mat4> world, const Pose& pose) override {
    posed_.setPose(world, &pose);
    ++poseStamp_;
    // Only parts that depend on something that moved are refitted (a hand turning refits the hand).
    for (Part& part : parts_) {
      if (part.stale || !posed_.moved(part.instance)) continue;
      if (part.joints.empty()) {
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

 private:
  // The context a ray carries into the occlusion callback; Embree hands back its first member.
  struct Query {
    RTCIntersectContext context;
    MeshBackend* backend;
    const Part* from;
    const Part* into;
    uint32_t edge;
    bool hit;
  };

  bool pairCollides(int a, int b) override {
    ++stats_.pairQueries;
    for (int pa : setup_->partsOf(a))
      for (int pb : setup_->partsOf(b))
        if (partsCollide(parts_[static_cast<size_t>(pa)], parts_[static_cast<size_t>(pb)])) return true;
    return false;
  }
  bool partsCollide(Part& a, Part& b) {
    ensureBuilt(a);
    ensureBuilt(b);
    const Obb& oa = worldBounds(a);
    const Obb& ob = worldBounds(b);
    if (!a.worldBox.overlaps(b.worldBox) || !overlaps(oa, ob)) return false;
    ++stats_.boundsOverlaps;
    return castEdges(a, b) || castEdges(b, a);
  }
  // The part's BVH-frame box in world space.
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
  void ensureBuilt(Part& part);
  bool castEdges(const Part& from, const Part& into);
  Vec3 worldVertex(const Part& part, uint32_t v) {
    return part.local ? posed_.rigidVertex(part.instance, v) : posed_.positions(part.instance)[v];
  }
  static void occluded(const RTCOccludedFunctionNArguments* args);
  static void occludedFilter(const RTCFilterFunctionNArguments* args);
  // Exact confirmation of a candidate triangle (index into `into.triangles`) for the query's edge.
  bool confirm(const Query& q, uint32_t primitive);
  // The instance's world positions as float x, y, z, pad (plus one padding vertex: Embree reads
  // 16 bytes at the last), brought up to the current pose.
  const std::vector<float>& floatVertices(int instance) {
    auto& v = floatVertices_[static_cast<size_t>(instance)];
    if (floatStamp_[static_cast<size_t>(instance)] == poseStamp_ && !v.empty()) return v;
    const auto pos = posed_.positions(instance);
    v.resize(4 * (pos.size() + 1), 0.0f);
    for (size_t i = 0; i < pos.size(); ++i)
      for (int k = 0; k < 3; ++k) v[4 * i + static_cast<size_t>(k)] = static_cast<float>(pos[i][k]);
    floatStamp_[static_cast<size_t>(instance)] = poseStamp_;
    return v;
  }

  std::vector<std::vector<float>> floatVertices_;
  std::vector<Vec3> scratch_;          // vertices mapped into a target frame, valid where the stamp matches
  std::vector<uint64_t> scratchStamp_;
  uint64_t castStamp_ = 0;
  std::vector<long long> floatStamp_;
  long long poseStamp_ = 0;
  PosedMeshes posed_;
  RTCDevice device_ = nullptr;
  std::vector<Part> parts_;
};

MeshBackend::MeshBackend(std::shared_ptr<const CollisionSetup> setup) : PairBackend(std::move(setup)), posed_(*setup_) {
  device_ = rtcNewDevice("threads=1");
  if (!device_) failOnEmbreeError(nullptr, rtcGetDeviceError(nullptr), "rtcNewDevice failed");
  rtcSetDeviceErrorFunction(device_, failOnEmbreeError, nullptr);
  const auto& meshes = setup_->character().meshes;
  floatVertices_.resize(meshes.size());
  floatStamp_.assign(meshes.size(), -1);
  parts_.resize(setup_->parts().size());
  for (size_t p = 0; p < parts_.size(); ++p) {
    const LimbPart& src = setup_->parts()[p];
    Part& part = parts_[p];
    part.limb = src.limb;
    part.instance = src.instance;
    part.indices = &meshes[static_cast<size_t>(src.instance)].mesh.indices;
    part.triangles = src.triangles;
    const MeshInstance& mesh = meshes[static_cast<size_t>(src.instance)];
    if (mesh.skinned()) {
      std::vector<bool> uses(mesh.joints.size(), false);
      for (uint32_t t : part.triangles)
        for (uint32_t k = 0; k < 3; ++k) {
          const uint32_t v = (*part.indices)[3 * t + k];
          for (uint32_t i = mesh.influenceStart[v]; i < mesh.influenceStart[v + 1]; ++i) uses[mesh.influenceJoint[i]] = true;
        }
      for (uint32_t j = 0; j < uses.size(); ++j)
        if (uses[j]) part.joints.push_back(j);
    }
    // Unique edges by vertex pair, each with the part's triangles along it.
    std::map<std::pair<uint32_t, uint32_t>, std::vector<uint32_t>> edges;
    for (uint32_t t : part.triangles)
      for (uint32_t k = 0; k < 3; ++k) {
        const uint32_t u = (*part.indices)[3 * t + k], v = (*part.indices)[3 * t + (k + 1) % 3];
        edges[{std::min(u, v), std::max(u, v)}].push_back(t);
      }
    // Edges in Morton (Z-curve) order of their stored midpoints, so that each run of kChunk edges
    // is compact and one small box culls it.
    const auto& stored = mesh.mesh.positions;
    Box rest;
    for (const glm::vec3& v : stored) rest.add(Vec3(v));
    const Vec3 extent = glm::max(rest.hi - rest.lo, Vec3(1e-30));
    auto spread = [](uint64_t x) {  // 10 bits → every third bit
      x &= 0x3FF;
      x = (x | (x << 16)) & 0x30000FF;
      x = (x | (x << 8)) & 0x300F00F;
      x = (x | (x << 4)) & 0x30C30C3;
      return (x | (x << 2)) & 0x9249249;
    };
    std::vector<std::pair<uint64_t, std::pair<uint32_t, uint32_t>>> order;
    for (const auto& [e, tris] : edges) {
      const Vec3 mid = 0.5 * (Vec3(stored[e.first]) + Vec3(stored[e.second]));
      const glm::dvec3 cell = glm::clamp((mid - rest.lo) / extent * 1023.0, Vec3(0.0), Vec3(1023.0));
      const uint64_t key = spread(static_cast<uint64_t>(cell.x)) | spread(static_cast<uint64_t>(cell.y)) << 1 |
                           spread(static_cast<uint64_t>(cell.z)) << 2;
      order.push_back({key, e});
    }
    std::stable_sort(order.begin(), order.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    part.edgeStart.push_back(0);
    for (const auto& [key, e] : order) {
      const auto& tris = edges[e];
      part.edgeVertex.insert(part.edgeVertex.end(), {e.first, e.second});
      part.edgeTriangle.insert(part.edgeTriangle.end(), tris.begin(), tris.end());
      part.edgeStart.push_back(static_cast<uint32_t>(part.edgeTriangle.size()));
    }
  }
}

MeshBackend::~MeshBackend() {
  for (Part& part : parts_)
    if (part.scene) rtcReleaseScene(part.scene);
  rtcReleaseDevice(device_);
}

void MeshBackend::ensureBuilt(Part& part) {
  const bool local = posed_.similarity(part.instance);
  if (local) {
    part.points = posed_.rigidLocal(part.instance);
    if (part.scene && part.local && part.builtVersion == posed_.localVersion(part.instance)) return;
  } else {
    if (part.scene && !part.local && !part.stale) return;
    part.points = posed_.positions(part.instance);
  }
  const bool refit = part.scene && !local && !part.local;
  if (!refit) {
    if (part.scene) rtcReleaseScene(part.scene);
    part.scene = rtcNewScene(device_);
    rtcSetSceneFlags(part.scene, local ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_DYNAMIC);
    if (local) {
      // Built once: user primitives with widened bounds (see the top of this file).
      rtcSetSceneBuildQuality(part.scene, RTC_BUILD_QUALITY_HIGH);
      part.geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER);
      rtcSetGeometryUserPrimitiveCount(part.geometry, static_cast<unsigned>(part.triangles.size()));
      rtcSetGeometryBoundsFunction(part.geometry, primitiveBounds, nullptr);
      rtcSetGeometryOccludedFunction(part.geometry, occluded);
    } else {
      // Refitted every pose: Embree refits triangle meshes, not user geometry, so these are native
      // triangles over the instance's shared float vertices, confirmed by the occlusion filter.
      rtcSetSceneBuildQuality(part.scene, RTC_BUILD_QUALITY_LOW);
      part.geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      const std::vector<float>& vertices = floatVertices(part.instance);
      rtcSetSharedGeometryBuffer(part.geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices.data(), 0, 4 * sizeof(float),
                                 vertices.size() / 4 - 1);
      auto* tri = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(part.geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(uint32_t), part.triangles.size()));
      for (size_t i = 0; i < part.triangles.size(); ++i)
        for (uint32_t k = 0; k < 3; ++k) tri[3 * i + k] = (*part.indices)[3 * part.triangles[i] + k];
      rtcSetGeometryOccludedFilterFunction(part.geometry, occludedFilter);
      rtcSetGeometryBuildQuality(part.geometry, RTC_BUILD_QUALITY_REFIT);
    }
    rtcSetGeometryUserData(part.geometry, &part);
    rtcAttachGeometry(part.scene, part.geometry);
    rtcReleaseGeometry(part.geometry);
  } else {
    floatVertices(part.instance);
    rtcUpdateGeometryBuffer(part.geometry, RTC_BUFFER_TYPE_VERTEX, 0);
  }
  rtcCommitGeometry(part.geometry);
  rtcCommitScene(part.scene);
  ++stats_.bvhUpdates;
  // Edge boxes, then their unions; every triangle vertex ends an edge, so the union is the frame box.
  const uint32_t edges = static_cast<uint32_t>(part.edgeStart.size() - 1);
  part.chunkBox.assign((edges + kChunk - 1) / kChunk, Box());
  for (uint32_t e = 0; e < edges; ++e) {
    const Vec3& a = part.points[part.edgeVertex[2 * e]];
    const Vec3& b = part.points[part.edgeVertex[2 * e + 1]];
    Box& box = part.chunkBox[e / kChunk];
    box.lo = glm::min(box.lo, glm::min(a, b));
    box.hi = glm::max(box.hi, glm::max(a, b));
  }
  part.groupBox.assign((part.chunkBox.size() + kGroup - 1) / kGroup, Box());
  part.frameBox = Box();
  for (size_t c = 0; c < part.chunkBox.size(); ++c) {
    Box& group = part.groupBox[c / kGroup];
    group.lo = glm::min(group.lo, part.chunkBox[c].lo);
    group.hi = glm::max(group.hi, part.chunkBox[c].hi);
  }
  for (const Box& group : part.groupBox) part.frameBox.lo = glm::min(part.frameBox.lo, group.lo), part.frameBox.hi = glm::max(part.frameBox.hi, group.hi);
  part.local = local;
  part.builtVersion = local ? posed_.localVersion(part.instance) : -1;
  part.stale = false;
  part.boundsStamp = -1;
}

bool MeshBackend::castEdges(const Part& from, const Part& into) {
  // Groups, then chunks of the caster's edges are mapped into the target's BVH frame and culled
  // by its box; each remaining edge is culled the same way, then cast.
  const Mat4 fromToWorld = from.local ? posed_.rigidMatrix(from.instance) : Mat4(1.0);
  const Mat4 toInto = (into.local ? glm::inverse(posed_.rigidMatrix(into.instance)) : Mat4(1.0)) * fromToWorld;
  const Box& intoBox = into.frameBox;
  const double pad = kMargin * (1.0 + std::max(glm::length(intoBox.lo), glm::length(intoBox.hi)));
  Box target = intoBox;
  target.lo -= Vec3(pad);
  target.hi += Vec3(pad);
  Query q;
  rtcInitIntersectContext(&q.context);
  q.backend = this;
  q.from = &from;
  q.into = &into;
  q.hit = false;
  // Each vertex is shared by several edges: map it into the target's frame once per cast.
  if (scratch_.size() < from.points.size()) scratch_.resize(from.points.size()), scratchStamp_.resize(from.points.size(), 0);
  const uint64_t stamp = ++castStamp_;
  auto mapped = [&](uint32_t v) -> const Vec3& {
    if (scratchStamp_[v] != stamp) scratch_[v] = transformPoint(toInto, from.points[v]), scratchStamp_[v] = stamp;
    return scratch_[v];
  };
  const uint32_t edges = static_cast<uint32_t>(from.edgeStart.size() - 1);
  const uint32_t chunks = static_cast<uint32_t>(from.chunkBox.size());
  for (uint32_t g = 0; g < from.groupBox.size(); ++g) {
   if (!mappedOverlaps(from.groupBox[g], toInto, target)) continue;
   for (uint32_t c = g * kGroup; c < std::min(chunks, (g + 1) * kGroup); ++c) {
    if (!mappedOverlaps(from.chunkBox[c], toInto, target)) continue;
    for (uint32_t e = c * kChunk; e < std::min(edges, (c + 1) * kChunk); ++e) {
      const Vec3& a = mapped(from.edgeVertex[2 * e]);
      const Vec3& b = mapped(from.edgeVertex[2 * e + 1]);
      if (std::max(a.x, b.x) < target.lo.x || std::min(a.x, b.x) > target.hi.x || std::max(a.y, b.y) < target.lo.y ||
          std::min(a.y, b.y) > target.hi.y || std::max(a.z, b.z) < target.lo.z || std::min(a.z, b.z) > target.hi.z)
        continue;
      const Vec3 d = b - a;
      const double len = glm::length(d);
      if (len == 0.0) continue;
      const double extend = kMargin * (1.0 + glm::length(a)) / len;  // lengthen both ends
      const Vec3 o = a - extend * d;
      RTCRay ray;
      ray.org_x = static_cast<float>(o.x), ray.org_y = static_cast<float>(o.y), ray.org_z = static_cast<float>(o.z);
      ray.dir_x = static_cast<float>(d.x), ray.dir_y = static_cast<float>(d.y), ray.dir_z = static_cast<float>(d.z);
      ray.tnear = 0.0f;
      ray.tfar = static_cast<float>(1.0 + 2.0 * extend) * (1.0f + 1e-6f);
      ray.mask = 0xFFFFFFFFu;
      ray.time = 0.0f;
      ray.id = 0;
      ray.flags = 0;
      q.edge = e;
      ++stats_.rays;
      rtcOccluded1(into.scene, &q.context, &ray);
      if (q.hit) return true;
    }
   }
  }
  return false;
}

bool MeshBackend::confirm(const Query& q, uint32_t primitive) {
  const Part& from = *q.from;
  const Part& into = *q.into;
  const uint32_t tb = into.triangles[primitive];
  ++stats_.candidates;
  const Vec3 b0 = worldVertex(into, (*into.indices)[3 * tb]);
  const Vec3 b1 = worldVertex(into, (*into.indices)[3 * tb + 1]);
  const Vec3 b2 = worldVertex(into, (*into.indices)[3 * tb + 2]);
  for (uint32_t i = from.edgeStart[q.edge]; i < from.edgeStart[q.edge + 1]; ++i) {
    const uint32_t ta = from.edgeTriangle[i];
    if (from.instance == into.instance && setup_->shareVertex(from.instance, ta, tb)) continue;
    ++stats_.exactTests;
    const auto& ia = *from.indices;
    if (trianglesIntersect(worldVertex(from, ia[3 * ta]), worldVertex(from, ia[3 * ta + 1]), worldVertex(from, ia[3 * ta + 2]), b0, b1, b2))
      return true;
  }
  return false;
}

void MeshBackend::occluded(const RTCOccludedFunctionNArguments* args) {
  if (!args->valid[0]) return;
  Query& q = *reinterpret_cast<Query*>(args->context);
  if (q.backend->confirm(q, args->primID)) {
    q.hit = true;
    RTCRayN_tfar(args->ray, args->N, 0) = -INFINITY;  // stop the traversal
  }
}

void MeshBackend::occludedFilter(const RTCFilterFunctionNArguments* args) {
  if (!args->valid[0]) return;
  Query& q = *reinterpret_cast<Query*>(args->context);
  if (q.backend->confirm(q, RTCHitN_primID(args->hit, args->N, 0))) {
    q.hit = true;  // the hit stands: the occlusion query ends
  } else {
    args->valid[0] = 0;  // not a real contact: traversal goes on
  }
}

}  // namespace

std::unique_ptr<CollisionBackend> makeMeshBackend(std::shared_ptr<const CollisionSetup> setup) {
  return std::make_unique<MeshBackend>(std::move(setup));
}

}  // namespace untangle
