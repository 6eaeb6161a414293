#include "untangle/core/detect.h"

#include "untangle/core/text.h"

#include <algorithm>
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

SampleDetection detectSamples(const Character& c, const Clip* clip, std::span<const double> times, const ParallelChunks& chunks, size_t grain) {
  std::vector<std::vector<LimbPair>> perSample(times.size());
  std::vector<std::string> faults(times.size());  // each chunk stops at its first faulty pose
  chunks(times.size(), grain, [&](size_t first, size_t last, CollisionBackend& backend) {
    SampleDetection d = detectSamples(c, clip, times.subspan(first, last - first), backend);
    for (size_t k = 0; k < d.perSample.size(); ++k) perSample[first + k] = std::move(d.perSample[k]);
    if (!d.fault.empty()) faults[first + d.perSample.size()] = d.fault;
  });
  SampleDetection out;
  const auto fault = std::find_if(faults.begin(), faults.end(), [](const std::string& f) { return !f.empty(); });
  if (fault != faults.end()) {
    out.fault = *fault;
    perSample.resize(static_cast<size_t>(fault - faults.begin()));
  }
  out.perSample = std::move(perSample);
  return out;
}

}  // namespace untangle
