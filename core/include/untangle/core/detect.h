// Detection over a run of samples: sample the clip, forward kinematics, pose the backend, collect
// the colliding limb pairs — the one loop the planner, `untangle check`, the contact sheets and the
// tests share. It is also the guard against poses that overflow (huge animated scales or
// translations), which would otherwise reach the backends (Embree asserts on them).
#pragma once

#include <functional>
#include <span>
#include <string>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"
#include "untangle/core/collision.h"

namespace untangle {

/// The largest magnitude a world-matrix entry may have (metres, or the unitless rotation–scale
/// entries) for a pose to be handed to a backend. Far beyond any real character (1e12 m is 7
/// astronomical units), far below where float geometry overflows (3.4e38) or Embree's bounds
/// arithmetic breaks; a pose with a larger or non-finite entry is refused, not checked.
constexpr double kMaxWorldEntry = 1e12;

/// Empty when every entry of every world matrix is finite and |entry| <= kMaxWorldEntry; else
/// one line naming the first offending node (skeleton order) by its name (`#index` for an unnamed
/// node, the source file's index when known) and the time `t` in seconds, e.g.
/// "the pose at t=0.5 s overflows: node 'Hips' has a world-matrix entry of 1e+30 (allowed: finite, |x| <= 1e+12)".
std::string worldFault(const Character& character, std::span<const Mat4> world, double t);

struct SampleDetection {
  /// Colliding limb pairs (sorted) per sample, indexed like `times`. When `fault` is set it holds
  /// only the samples before the faulty one (perSample.size() is the faulty sample's index).
  std::vector<std::vector<LimbPair>> perSample;
  /// Empty: every sample was checked. Non-empty: why detection stopped (worldFault's line); the
  /// faulty pose was not given to the backend.
  std::string fault;
};

/// Called for every sample after its pose passed the guard and was given to the backend, before
/// its pairs are collected: sample index, the local pose, every node's world matrix. For callers
/// that need the posed figure too (the contact sheets draw it).
using SampleObserver = std::function<void(size_t sample, const Pose& pose, std::span<const Mat4> world)>;

/// For each time in `times` (any order; usually sampleTimes()): samplePose(*clip) (or the rest pose
/// when `clip` is null), computeWorld, worldFault, backend.setPose, backend.collidingPairs.
/// Stops at the first faulty pose (see SampleDetection). The backend is left at the last pose
/// checked.
SampleDetection detectSamples(const Character& character, const Clip* clip, std::span<const double> times,
                              CollisionBackend& backend);
/// The same, calling `observe` (if set) at each checked sample.
SampleDetection detectSamples(const Character& character, const Clip* clip, std::span<const double> times,
                              CollisionBackend& backend, const SampleObserver& observe);

/// Calls fn(first, last, backend) over chunks of at least `grain` items (but the last) that cover
/// [0, n) exactly once, possibly several at once on other threads, each call with a backend no
/// other running call uses (all for the same character and setup); returns when all are done.
/// The command line's batch runner gives one (cli/batch.h: BatchContext::parallelChunks,
/// parallelOn).
using ParallelChunks = std::function<void(size_t n, size_t grain, const std::function<void(size_t first, size_t last, CollisionBackend& backend)>& fn)>;

/// detectSamples over `times` in chunks of consecutive samples through `chunks` (a run keeps a
/// backend's incremental updates: a limb that did not move is not refitted): the same result as
/// one backend over every sample in order, a fault ending perSample at the first faulty sample.
SampleDetection detectSamples(const Character& character, const Clip* clip, std::span<const double> times, const ParallelChunks& chunks,
                              size_t grain);

}  // namespace untangle
