// The planner against its peer, OMPL (libompl-dev 1.5): RRT-Connect with PathSimplifier on the
// same problems, validity through the same CollisionBackend. Each scenario is planned by both;
// the counters give whether the motion ends free at fps × 4 substeps, the keys added, the
// effort and the mean deviation from the plain interpolation (core/motion_quality.h, the figures
// of ../shared/tools/motion_quality.py). OMPL stays a benchmark peer, not a dependency of the
// tool. See bench/README.md ("Planner peer").
#include <chrono>
#include <limits>
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include <ompl/base/spaces/SO3StateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "untangle/collision/backends.h"
#include "untangle/core/detect.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/core/motion_quality.h"
#include "untangle/core/planner.h"
#include "untangle/core/posed_geometry.h"
#include "shared_scenarios.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;

constexpr int kSubsteps = 4;
constexpr double kSecondsPerSegment = 10.0;  // OMPL's time limit for one pair of keys

struct Case {
  std::shared_ptr<Character> character;
  Clip clip;
  double fps;
};

// OMPL's plan of `clip`: for each pair of consecutive keys whose plain interpolation collides,
// RRT-Connect from the first key's pose to the second's in the space of the joints that turn
// between them (one SO(3) each, joint limits obeyed; every other joint as the plain
// interpolation holds it half way), then PathSimplifier::simplifyMax (reduce vertices,
// shortcut, B-spline smoothing); the path's inner states become keys on the frames between the
// two keys, at times proportional to the path's length. False when OMPL found no path for a pair.
bool planWithOmpl(const Character& c, Clip& clip, CollisionBackend& backend, double fps, int& added) {
  const Clip plain = clip;
  const std::vector<double> keys = plain.keyTimes();
  const std::vector<double> times = sampleTimes(plain.startTime(), plain.endTime(), fps, kSubsteps);
  const SampleDetection detected = detectSamples(c, &plain, times, backend);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<LimbPair> pairs;
  bool solvedAll = true;
  for (size_t k = 0; k + 1 < keys.size(); ++k) {
    const double t0 = keys[k], t1 = keys[k + 1];
    bool collides = false;
    for (size_t i = 0; i < times.size(); ++i) collides = collides || (times[i] > t0 && times[i] < t1 && !detected.perSample[i].empty());
    if (!collides) continue;
    Pose p0, p1, middle;
    samplePose(plain, c.skeleton, t0, p0);
    samplePose(plain, c.skeleton, t1, p1);
    samplePose(plain, c.skeleton, 0.5 * (t0 + t1), middle);
    std::vector<int> joints;
    for (int node = 0; node < c.skeleton.nodeCount(); ++node)
      if (plain.findTrack(node, TrackPath::Rotation) >= 0 && angleBetween(p0.rotations[static_cast<size_t>(node)], p1.rotations[static_cast<size_t>(node)]) > 1e-6)
        joints.push_back(node);
    if (joints.empty()) continue;
    // Within each joint's limits, as the planner's candidates are (hinges on their axis), where
    // both keys are (an animator's key may lie outside them: that joint is then left free).
    auto withinLimits = [&](int node, const Pose& pose) {
      const JointLimits& limits = c.limits[static_cast<size_t>(node)];
      const Quat offset = glm::conjugate(c.skeleton.node(node).rest.rotation) * pose.rotations[static_cast<size_t>(node)];
      const Quat projected = projectOntoAxes(limits, offset);
      return limits.contains(projected, 1e-3) && angleBetween(projected, offset) < 1e-3;
    };
    std::vector<int> limited;
    for (int node : joints)
      if (!c.limits[static_cast<size_t>(node)].isFree() && withinLimits(node, p0) && withinLimits(node, p1)) limited.push_back(node);
    auto space = std::make_shared<ob::CompoundStateSpace>();
    for (size_t j = 0; j < joints.size(); ++j) space->addSubspace(std::make_shared<ob::SO3StateSpace>(), 1.0);
    og::SimpleSetup setup(space);
    auto toPose = [&](const ob::State* state, Pose& pose) {
      pose = middle;
      const auto* compound = state->as<ob::CompoundStateSpace::StateType>();
      for (size_t j = 0; j < joints.size(); ++j) {
        const auto* q = compound->as<ob::SO3StateSpace::StateType>(static_cast<unsigned>(j));
        pose.rotations[static_cast<size_t>(joints[j])] = glm::normalize(Quat(q->w, q->x, q->y, q->z));
      }
    };
    setup.setStateValidityChecker([&](const ob::State* state) {
      Pose pose;
      toPose(state, pose);
      for (int node : limited)
        if (!withinLimits(node, pose)) return false;
      computeWorld(c.skeleton, pose, world);
      backend.setPose(world, pose);
      backend.collidingPairs(pairs);
      return pairs.empty();
    });
    auto set = [&](ob::ScopedState<ob::CompoundStateSpace>& state, const Pose& pose) {
      for (size_t j = 0; j < joints.size(); ++j) {
        auto* q = state->as<ob::SO3StateSpace::StateType>(static_cast<unsigned>(j));
        const Quat r = pose.rotations[static_cast<size_t>(joints[j])];
        q->x = r.x, q->y = r.y, q->z = r.z, q->w = r.w;
      }
    };
    ob::ScopedState<ob::CompoundStateSpace> start(space), goal(space);
    set(start, p0);
    set(goal, p1);
    setup.setStartAndGoalStates(start, goal);
    // Motions are checked about as densely as the clip is sampled between the two keys.
    const double samplesBetween = std::max(1.0, (t1 - t0) * fps * kSubsteps);
    setup.getSpaceInformation()->setStateValidityCheckingResolution(
        std::max(1e-4, space->distance(start.get(), goal.get()) / space->getMaximumExtent() / samplesBetween));
    setup.setPlanner(std::make_shared<og::RRTConnect>(setup.getSpaceInformation()));
    if (!setup.solve(kSecondsPerSegment) || !setup.haveExactSolutionPath()) {
      solvedAll = false;
      continue;
    }
    og::PathGeometric& path = setup.getSolutionPath();
    og::PathSimplifier(setup.getSpaceInformation()).simplifyMax(path);
    double length = 0.0;
    std::vector<double> along = {0.0};
    for (size_t s = 1; s < path.getStateCount(); ++s) along.push_back(length += space->distance(path.getState(s - 1), path.getState(s)));
    double last = t0;
    for (size_t s = 1; s + 1 < path.getStateCount(); ++s) {
      const double frame = std::round((t0 + (t1 - t0) * along[s] / length - plain.startTime()) * fps);
      const double t = static_cast<float>(plain.startTime() + frame / fps);
      if (t <= last + 1e-6 || t >= t1 - 1e-6) continue;  // two states on one frame: the first is kept
      last = t;
      Pose pose;
      toPose(path.getState(s), pose);
      for (int node : joints) {
        const Quat q = pose.rotations[static_cast<size_t>(node)];
        const double value[] = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)};
        insertKey(clip.tracks[static_cast<size_t>(clip.findTrack(node, TrackPath::Rotation))], t, value);
      }
      ++added;
    }
  }
  return solvedAll;
}

void report(benchmark::State& state, const Case& c, const Clip& result, CollisionBackend& backend, int added) {
  const std::vector<double> times = sampleTimes(c.clip.startTime(), c.clip.endTime(), c.fps, kSubsteps);
  const long long after = collisionCount(detectSamples(*c.character, &result, times, backend).perSample);
  const MotionFigures f = motionFigures(c.character->skeleton, result, c.fps, kSubsteps, &c.clip);
  state.counters["free"] = after == 0 ? 1 : 0;
  state.counters["collisions_after"] = static_cast<double>(after);
  state.counters["keys_added"] = added;
  state.counters["effort"] = f.effort;
  state.counters["deviation_mean_deg"] = f.deviationMeanDeg;
  // The detection of the plain clip alone (the fastest of 3), which both planners begin with: a
  // floor under either one's time.
  double fastest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    const auto start = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(detectSamples(*c.character, &c.clip, times, backend));
    fastest = std::min(fastest, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  state.counters["plain_detection_ms"] = fastest;
}

void untangleBench(benchmark::State& state, const Case& c) {
  auto backend = makeMeshBackend(CollisionSetup::create(*c.character, {}));
  PlannerOptions options;
  options.fps = c.fps;
  PlanResult result;
  for (auto _ : state) result = plan(*c.character, c.clip, *backend, options);
  report(state, c, result.clip, *backend, static_cast<int>(result.subkeyTimes.size()));
}

void omplBench(benchmark::State& state, const Case& c) {
  auto backend = makeMeshBackend(CollisionSetup::create(*c.character, {}));
  Clip result;
  int added = 0;
  for (auto _ : state) {
    result = c.clip;
    added = 0;
    planWithOmpl(*c.character, result, *backend, c.fps, added);
  }
  report(state, c, result, *backend, added);
}

void registerCase(const std::string& name, const Case& c) {
  benchmark::RegisterBenchmark(("untangle/" + name).c_str(), untangleBench, c)->Unit(benchmark::kMillisecond)->Iterations(1);
  benchmark::RegisterBenchmark(("ompl/" + name).c_str(), omplBench, c)->Unit(benchmark::kMillisecond)->Iterations(1);
}

void registerAll() {
  auto humanoid = std::make_shared<Character>(makeHumanoid(34));
  for (const HumanoidScenario& s : humanoidScenarios()) registerCase("humanoid/" + s.name, Case{humanoid, scenarioClip(*humanoid, s), s.fps});
  for (SharedScenario& s : sharedScenarios()) registerCase("shared/" + s.name, Case{s.character, std::move(s.clip), s.fps});
}

}  // namespace
}  // namespace untangle

int main(int argc, char** argv) {
  ompl::RNG::setSeed(1);  // before any planner exists: the same runs every time
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  untangle::registerAll();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
