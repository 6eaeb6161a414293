// Sampling the humanoid's clip and computing world transforms: how many poses per second the
// interpolation layer delivers to collision detection.
#include <benchmark/benchmark.h>

#include "untangle/core/clip.h"
#include "untangle/core/humanoid.h"

namespace untangle {
namespace {

// 10 keys over 3 s on every joint, random within the joint limits (fixed seed).
Clip randomClip(const Character& character, Interpolation mode) {
  Random random(2024);
  Clip clip;
  for (int node = 0; node < character.skeleton.nodeCount(); ++node) {
    const JointLimits& limits = character.limits[static_cast<size_t>(node)];
    if (limits.isFree() || limits.dofCount() == 0) continue;
    Track track;
    track.node = node;
    track.interpolation = Interpolation::Linear;
    Quat previous(1, 0, 0, 0);
    for (int k = 0; k < 10; ++k) {
      Quat q = character.skeleton.node(node).rest.rotation * limits.random(random);
      if (glm::dot(q, previous) < 0.0) q = -q;  // keys on one hemisphere, as exporters write them
      previous = q;
      track.times.push_back(k / 3.0);
      track.values.insert(track.values.end(), {q.x, q.y, q.z, q.w});
    }
    if (mode == Interpolation::CubicSpline) makeCatmullRom(track);
    if (mode == Interpolation::Step) track.interpolation = Interpolation::Step;
    clip.tracks.push_back(std::move(track));
  }
  return clip;
}

void sampleAndPose(benchmark::State& state, Interpolation mode) {
  const Character humanoid = makeHumanoid(12);
  const Clip clip = randomClip(humanoid, mode);
  const std::vector<double> times = sampleTimes(clip.startTime(), clip.endTime(), 30.0, 4);
  Pose pose = Pose::rest(humanoid.skeleton);
  std::vector<Mat4> world(static_cast<size_t>(humanoid.skeleton.nodeCount()));
  size_t i = 0;
  for (auto _ : state) {
    samplePose(clip, humanoid.skeleton, times[i], pose);
    computeWorld(humanoid.skeleton, pose, world);
    benchmark::DoNotOptimize(world.data());
    i = (i + 1) % times.size();
  }
  state.counters["poses/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(sampleAndPose, step, Interpolation::Step);
BENCHMARK_CAPTURE(sampleAndPose, linear, Interpolation::Linear);
BENCHMARK_CAPTURE(sampleAndPose, cubic, Interpolation::CubicSpline);

}  // namespace
}  // namespace untangle

BENCHMARK_MAIN();
