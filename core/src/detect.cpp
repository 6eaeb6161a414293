#include "untangle/core/detect.h"

#include "untangle/core/text.h"

#include <cmath>
#include <cstdio>

namespace untangle {

std::string worldFault(const Character& c, std::span<const Mat4> world, double t) {
  for (size_t node = 0; node < world.size(); ++node) {
    for (int col = 0; col < 4; ++col)
      for (int row = 0; row < 4; ++row) {
        const double x = world[node][col][row];
        if (std::isfinite(x) && std::abs(x) <= kMaxWorldEntry) continue;
        const int i = static_cast<int>(node);
        const std::string& name = c.skeleton.node(i).name;
        const int index = c.fileIndex(i);
        const std::string who = name.empty() ? "#" + std::to_string(index) : "'" + name + "'";
        return "the pose at t=" + formatNumber(t) + " s overflows: node " + who + " has a world-matrix entry of " + formatNumber(x, 9) +
               " (allowed: finite, |x| <= " + formatNumber(kMaxWorldEntry) + ")";
      }
  }
  return {};
}

SampleDetection detectSamples(const Character& c, const Clip* clip, std::span<const double> times, CollisionBackend& backend) {
  return detectSamples(c, clip, times, backend, SampleObserver());
}

SampleDetection detectSamples(const Character& c, const Clip* clip, std::span<const double> times, CollisionBackend& backend,
                              const SampleObserver& observe) {
  SampleDetection out;
  out.perSample.reserve(times.size());
  Pose pose = Pose::rest(c.skeleton);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  for (size_t i = 0; i < times.size(); ++i) {
    if (clip) samplePose(*clip, c.skeleton, times[i], pose);
    computeWorld(c.skeleton, pose, world);
    out.fault = worldFault(c, world, times[i]);
    if (!out.fault.empty()) break;
    backend.setPose(world, pose);
    if (observe) observe(i, pose, world);
    backend.collidingPairs(out.perSample.emplace_back());
  }
  return out;
}

}  // namespace untangle
