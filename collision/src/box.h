// Internal: an axis-aligned box in double precision (empty until a point is added).
#pragma once

#include "untangle/core/math.h"

namespace untangle {

struct Box {
  Vec3 lo{1e300}, hi{-1e300};
  void add(const Vec3& p) { lo = glm::min(lo, p), hi = glm::max(hi, p); }
  /// Closed boxes: touching counts.
  bool overlaps(const Box& o) const {
    return lo.x <= o.hi.x && o.lo.x <= hi.x && lo.y <= o.hi.y && o.lo.y <= hi.y && lo.z <= o.hi.z && o.lo.z <= hi.z;
  }
};

}  // namespace untangle
