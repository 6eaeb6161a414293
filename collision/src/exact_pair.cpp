#include "exact_pair.h"

#include <algorithm>

#include "untangle/collision/triangle_test.h"

namespace untangle {
namespace {

struct Tri {
  Box box;
  int instance;
  uint32_t index;
  const Vec3* v[3];
};

void collect(const CollisionSetup& setup, PosedMeshes& posed, int limb, std::vector<Tri>& out) {
  for (int p : setup.partsOf(limb)) {
    const LimbPart& part = setup.parts()[static_cast<size_t>(p)];
    const std::span<const Vec3> pos = posed.positions(part.instance);
    const auto& idx = setup.character().meshes[static_cast<size_t>(part.instance)].mesh.indices;
    for (uint32_t t : part.triangles) {
      Tri tri{{}, part.instance, t, {&pos[idx[3 * t]], &pos[idx[3 * t + 1]], &pos[idx[3 * t + 2]]}};
      for (const Vec3* v : tri.v) tri.box.add(*v);
      out.push_back(tri);
    }
  }
}

}  // namespace

Box limbBounds(const CollisionSetup& setup, PosedMeshes& posed, int limb) {
  Box bounds;
  for (int p : setup.partsOf(limb)) {
    const LimbPart& part = setup.parts()[static_cast<size_t>(p)];
    const std::span<const Vec3> pos = posed.positions(part.instance);
    const auto& idx = setup.character().meshes[static_cast<size_t>(part.instance)].mesh.indices;
    for (uint32_t t : part.triangles)
      for (uint32_t k = 0; k < 3; ++k) bounds.add(pos[idx[3 * t + k]]);
  }
  return bounds;
}

bool limbsIntersectExactly(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, CollisionStats* stats) {
  return intersectingTrianglePairs(setup, posed, a, b, stats, 1) > 0;
}

size_t intersectingTrianglePairs(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, CollisionStats* stats, size_t stopAt) {
  return intersectingTrianglePairs(setup, posed, a, b, limbBounds(setup, posed, a), limbBounds(setup, posed, b), stats, stopAt);
}

size_t intersectingTrianglePairs(const CollisionSetup& setup, PosedMeshes& posed, int a, int b, const Box& ba, const Box& bb, CollisionStats* stats,
                                 size_t stopAt) {
  if (!ba.overlaps(bb)) return 0;
  std::vector<Tri> ta, tb;
  collect(setup, posed, a, ta);
  collect(setup, posed, b, tb);
  if (stats) ++stats->boundsOverlaps;
  std::erase_if(ta, [&](const Tri& t) { return !t.box.overlaps(bb); });
  std::erase_if(tb, [&](const Tri& t) { return !t.box.overlaps(ba); });
  std::sort(tb.begin(), tb.end(), [](const Tri& l, const Tri& r) { return l.box.lo.x < r.box.lo.x; });
  // For each triangle of a, the triangles of b that start (along x) before it ends.
  size_t count = 0;
  for (const Tri& x : ta) {
    for (size_t j = 0; j < tb.size() && tb[j].box.lo.x <= x.box.hi.x; ++j) {
      const Tri& y = tb[j];
      if (!x.box.overlaps(y.box)) continue;
      if (x.instance == y.instance && setup.shareVertex(x.instance, x.index, y.index)) continue;
      if (stats) ++stats->candidates, ++stats->exactTests;
      if (trianglesIntersect(*x.v[0], *x.v[1], *x.v[2], *y.v[0], *y.v[1], *y.v[2]) && ++count >= stopAt) return count;
    }
  }
  return count;
}

}  // namespace untangle
