#include "untangle/core/motion_quality.h"

#include <algorithm>

namespace untangle {

MotionDeviation deviation(const Character& c, const Clip& plain, const Clip& solved, std::span<const double> times) {
  MotionDeviation d;
  const LimbTree tree = c.limbTree();
  double sumAngle = 0.0;
  long long count = 0;
  Pose a, b;
  std::vector<Mat4> wa(static_cast<size_t>(c.skeleton.nodeCount())), wb(wa.size());
  for (double t : times) {
    samplePose(plain, c.skeleton, t, a);
    samplePose(solved, c.skeleton, t, b);
    computeWorld(c.skeleton, a, wa);
    computeWorld(c.skeleton, b, wb);
    for (int limb : tree.limbs()) {
      const size_t l = static_cast<size_t>(limb);
      const double angle = degrees(angleBetween(a.rotations[l], b.rotations[l]));
      d.maxAngleDeg = std::max(d.maxAngleDeg, angle);
      sumAngle += angle;
      ++count;
      d.maxDisplacement = std::max(d.maxDisplacement, glm::length(Vec3(wa[l][3]) - Vec3(wb[l][3])));
    }
  }
  d.meanAngleDeg = count ? sumAngle / static_cast<double>(count) : 0.0;
  return d;
}

}  // namespace untangle
