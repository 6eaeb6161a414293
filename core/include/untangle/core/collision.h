// The collision interface the planner and `untangle check` use. Backends (collision/) implement
// it on the same pair policy (docs/COLLISION_POLICY.md), so they can be swapped at run time.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "untangle/core/pose.h"

namespace untangle {

/// Two limbs (skeleton node indices), a < b.
struct LimbPair {
  int a = -1;
  int b = -1;
  friend bool operator==(const LimbPair&, const LimbPair&) = default;
  friend auto operator<=>(const LimbPair&, const LimbPair&) = default;
};

/// Work counters since construction (or resetStats()), for benchmarks and reports.
struct CollisionStats {
  long long poses = 0;          ///< setPose calls
  long long pairQueries = 0;    ///< checked limb pairs looked at
  long long boundsOverlaps = 0; ///< of those, pairs whose bounds overlapped
  long long nodePairs = 0;      ///< tree node pairs visited (mesh backend)
  long long candidates = 0;     ///< primitive pairs given to the exact test
  long long exactTests = 0;     ///< exact triangle (or capsule) tests run
  long long bvhUpdates = 0;     ///< BVH builds and refits this backend ran (mesh backend; not a shared tree another built)
};

/// A maximal run of consecutive samples in which one limb pair collides (DESIGN.md "Words").
struct IntersectionPeriod {
  LimbPair pair;
  int first = 0;  ///< sample index of the first colliding sample
  int last = 0;   ///< and of the last
  int length() const { return last - first + 1; }
};

/// The periods of every pair from the colliding pairs of each sample (each list sorted), ordered
/// by pair, then by first sample.
std::vector<IntersectionPeriod> intersectionPeriods(std::span<const std::vector<LimbPair>> perSample);

/// Collisions in all: (sample, limb pair) count, the N of `samples=S colliding_samples=C collisions=N`.
long long collisionCount(std::span<const std::vector<LimbPair>> perSample);

class CollisionBackend {
 public:
  virtual ~CollisionBackend() = default;

  /// "mesh", "capsule" or "reference".
  virtual std::string_view name() const = 0;
  /// True when the limbs are stand-in shapes (capsules), not their triangles: a pose refined to
  /// the edge of a contact is refined to the stand-in's edge, so the planner's last
  /// simplification step (Planner::polish) leaves such a backend's poses alone.
  virtual bool approximate() const { return false; }

  /// Poses every limb. `world` holds every node's world transform (computeWorld), `pose` the local
  /// pose it came from (for morph weights). Backends update only what changed since the last call.
  virtual void setPose(std::span<const Mat4> world, const Pose& pose) = 0;

  /// Brings every limb's geometry and acceleration structure up to date for the current pose
  /// (skinning, BVH refits). Queries do this lazily for the limbs they touch; call it to measure
  /// or to move the cost out of a query.
  virtual void update() {}

  /// Every colliding checked limb pair at the current pose, sorted, into `out` (cleared first).
  virtual void collidingPairs(std::vector<LimbPair>& out) = 0;

  /// True when `limb` collides with any limb it is checked against; stops at the first hit.
  virtual bool collides(int limb) = 0;
  /// As collides(limb), not counting contacts with the limbs in `except`: a search that may leave
  /// the contacts a pose already had (repair of a baked clip, one pair at a time) asks this.
  virtual bool collidesExcept(int limb, std::span<const int> except) = 0;
  /// How much limbs `a` and `b` (a checked pair) overlap at the current pose: 0 when they do not
  /// collide, larger the deeper they interpenetrate (mesh and reference: the intersecting triangle
  /// pairs; capsule: the capsules' penetration depth). Comparable only between poses of one pair
  /// on one backend: the planner's partial step (PlannerOptions::partialSteps) asks it.
  virtual double overlap(int a, int b) = 0;

  virtual const CollisionStats& stats() const = 0;
  virtual void resetStats() = 0;
};

}  // namespace untangle
