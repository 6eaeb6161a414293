// The planner: self-collision-free keyframe interpolation after J.-C. Nebel, "Keyframe
// interpolation with self-collision avoidance" (sections 3–4), with the decisions of DESIGN.md.
//
// Interpolate, detect at every frame and substep, group collisions into intersection periods,
// correct the frame at the centre of the longest period by moving one member of the body to a
// collision-free pose, insert that pose as a sub-keyframe, re-interpolate, repeat. The animator's
// keys are never changed; sub-keyframes add keys only to the tracks of the joints they changed.
#pragma once

#include <memory>
#include <functional>
#include <string>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"
#include "untangle/core/collision.h"
#include "untangle/core/detect.h"

namespace untangle {

/// Where plan() is, for a progress display (PlannerOptions::progress).
struct PlanProgress {
  enum class Step { Correcting, Simplifying, Polishing };
  Step step = Step::Correcting;
  int subkeys = 0;                 ///< sub-keyframes so far
  long long collisions = 0;        ///< (sample, limb pair) collisions the motion has now
  long long collisionsBefore = 0;  ///< those of the plain interpolation
  int polished = 0;                ///< Polishing: sub-keyframes polished so far, of `subkeys`
};

struct PlannerOptions {
  double fps = 30.0;     ///< frame rate: sub-keyframes are placed only at frame times t0 + k/fps
  int substeps = 4;      ///< detection samples per frame
  /// Stop after this many sub-keyframes; 0: automatic, two per span between the clip's keys, at
  /// least 32 and at most 10,000 (a clip of 40 keys may need a breakdown in each of its 39 swings).
  int maxSubkeys = 0;
  int planes = 7;        ///< candidate planes between the previous and next end points (4.2)
  int pointsPerCircle = 24;
  /// Candidate rotations of a limited joint tried by candidateWeight (the turn, then the comfort
  /// within the joint's limits: DESIGN.md step 6); false: by the turn alone. Free joints (glTF
  /// files carry no limits) are tried by the turn either way.
  bool comfort = true;
  int maxCandidates = 20000;  ///< candidate positions tried per member searched before giving up
  /// Candidates of a first search per sub-keyframe for a pose that keeps the moved member free from
  /// the key before the frame to the key after it, at the frame nearest the middle of those keys
  /// and then at the frame itself, then (with a third of these) at the frame nearest a third or two
  /// thirds of the way, whichever is nearer the frame (0: none, the paper's search only): one
  /// breakdown, as an animator keys it, where the paper's nearest pose would need several.
  int spanCandidates = 3000;
  int childCandidates = 16;   ///< nearest positions tried for a limb moved below another (Fig. 2's inner Move)
  /// Rings of positions around the limb's own end point, out to maxFreeTurn, added to the
  /// candidates of 4.2 (0: the paper's planes only). Repair uses them: its turns are small.
  int coneRings = 0;
  /// Joints without limits (glTF files carry none) may turn at most this far (radians) from the
  /// motion's pose at the corrected frame (the plain interpolation's, unless an earlier sub-keyframe
  /// turned it): the default that keeps solved poses believable when no --limits file is given.
  /// Limited joints obey their limits instead.
  double maxFreeTurn = radians(90.0);
  /// Beyond the paper: when no position of either member frees a pair, the one joint turn that most
  /// reduces the pair's overlap (CollisionBackend::overlap) without a new contact is taken and the
  /// search goes on from it, so that both members together clear what neither clears alone within
  /// maxFreeTurn; at most this many such steps per correction (0: none). Repair takes one: its
  /// turns are bounded, and a second step mostly spends the turn later layers need (the Fox's
  /// Run: 14 collisions left with one step, 19 with two or more).
  int partialSteps = 0;
  /// After the paper's loop, remove the sub-keyframes the motion does not need, merge neighbouring
  /// ones and slide them toward the middle of the keys around them where that costs less effort,
  /// and move their poses toward their neighbours and the plain interpolation, each as far as the
  /// motion stays free (planner.cpp, Planner::simplify).
  bool simplify = true;
  /// The simplification's last step, per sub-keyframe: at most this many small moves of its pose
  /// that would lower the effort of its motion are checked for collisions, each kept where the
  /// motion stays free; then at most 8 of the poses kept are checked again, halfway between the
  /// samples and as players that lerp quaternions play them (planner.cpp, Planner::polish; 0:
  /// none). Not on an approximate backend (CollisionBackend::approximate: capsules).
  int polishTries = 150;
  /// When set, called after the plain interpolation is detected, after every sub-keyframe found,
  /// when the simplification starts and before each sub-keyframe is polished (a long clip plans
  /// for minutes). It sees the plan, it does not change it; it must not throw. With `parallel`
  /// it is called from the threads that plan, one call at a time.
  std::function<void(const PlanProgress&)> progress;
  /// When set, plan() plans the clip's independent stretches through it: on several threads,
  /// each with a backend of its own (core/detect.h), of the same kind as plan()'s `backend`. A
  /// clip splits where every joint the planner may turn has a track with a key at the same time
  /// (keys on the whole character); one that leaves such a joint untracked is one stretch. The
  /// clip's first detection runs through it, and within a stretch the checks over many samples or
  /// candidates (a limb's candidate turns at a frame, a candidate's samples around its frame,
  /// those around an edited key, the polish's moves). The plan is the same with or without it.
  ParallelChunks parallel;
};

/// One correction (one sub-keyframe), as the report shows it.
struct Correction {
  double time = 0.0;  ///< the frame corrected (a frame time); meaningless when !inReach
  int frame = 0;      ///< its frame index
  bool inReach = true;  ///< false: no frame was left to correct near the period (see `reason`)
  LimbPair pair;      ///< the pair whose longest period chose this frame
  double periodFrom = 0.0, periodTo = 0.0;
  int member = -1;              ///< index into LimbTree::members()
  int startLimb = -1;           ///< node
  std::vector<int> fixedLimbs;  ///< nodes, root first
  /// The joints the pose found changed, when it was found; the simplification may key fewer or
  /// more of them there afterwards (PlanResult::clip holds the keys the file gets).
  std::vector<int> changedJoints;
  int candidatesTried = 0;
  bool success = false;
  bool removed = false;  ///< a sub-keyframe the simplification found the motion does not need
  /// ≥ 0: the simplification moved this sub-keyframe to that time, or merged it there with a
  /// neighbouring one (Planner::retime); `time` stays where it was found. −1: not moved. `time`
  /// may be the frame halfway between the keys around the period, where the whole-span search
  /// found a pose (PlannerOptions::spanCandidates), not a frame within the period.
  double movedTo = -1.0;
  std::string reason;  ///< why it failed, one sentence (empty on success)
};

struct PlanResult {
  Clip clip;                                  ///< the animator's keys plus the sub-keyframes
  std::vector<double> times;                  ///< the samples checked
  std::vector<std::vector<LimbPair>> before;  ///< colliding pairs per sample, plain interpolation
  std::vector<std::vector<LimbPair>> after;   ///< and after planning
  std::vector<Correction> corrections;        ///< stretch by stretch (plan()), each's in the order they were made
  std::vector<double> subkeyTimes;            ///< sorted
  /// Empty: planning ran to its end. Else why it stopped: a sampled pose overflows (worldFault in
  /// core/detect.h: a non-finite or huge world matrix, naming the node and the time); the pose was
  /// not given to the backend. Then `before` (fault at the first detection) or `after` (fault
  /// while re-detecting after a sub-keyframe) holds only the samples before the faulty one.
  std::string fault;
  /// When collisions remain (and no fault): why planning left them — the sub-keyframe limit
  /// (then `subkeyLimitReached`), or the reason of the last correction, which found no frame.
  std::string unsolved;
  bool subkeyLimitReached = false;  ///< the clip's sub-keyframes reached `subkeyLimit` with periods left
  int subkeyLimit = 0;              ///< the sub-keyframe limit used (PlannerOptions::maxSubkeys, or the automatic one)
  /// No collision at any sample after planning (false when `fault` is set).
  bool collisionFree() const;
};

/// Plans `clip` on `character` with `backend` (any backend: the planner sees geometry only
/// through CollisionBackend). Joint limits are `character.limits`. Deterministic.
PlanResult plan(const Character& character, const Clip& clip, CollisionBackend& backend, const PlannerOptions& options);

/// Section 4.2's candidate positions of a limb's end point E, turning about B: points of the sphere
/// S(B, |BE|) on the plane through E and on options.planes planes perpendicular to E0E1 spread
/// from the plane through E0 to the one through E1 (E0, E1: E at the frames before and after),
/// options.pointsPerCircle on each circle; when E0 = E1, on planes across BE instead; then
/// options.coneRings rings around E out to maxFreeTurn. Sorted by distance to E (ties: in that
/// order). Empty when B = E.
std::vector<Vec3> candidateEndPoints(const Vec3& b, const Vec3& e, const Vec3& e0, const Vec3& e1, const PlannerOptions& options);

/// The weight a candidate joint rotation `local` is tried by, lightest first (DESIGN.md step 6:
/// distance first, then the joint-limit comfort; the paper leaves the choice among positions as
/// future work): 1 − |current · local|, which grows as the square of the turn from the frame's
/// rotation `current` (so with the effort the new key adds, and with E's distance for one joint),
/// times 1 + the discomfort, the largest ((θ − middle) / half range)⁴ over the joint's degrees
/// of freedom of the offset rest⁻¹ · local (0 at the middle of each range, 1 at a limit; 0 for
/// a free joint).
double candidateWeight(const JointLimits& limits, const Quat& rest, const Quat& current, const Quat& local);

/// Section 4 on one frame, for callers that use the corrected pose their own way (repair layers it
/// over a window of a baked clip). Holds the planner's per-character data, so build one and
/// correct many frames with it.
class FrameCorrector {
 public:
  FrameCorrector(const Character& character, CollisionBackend& backend, const PlannerOptions& options);
  ~FrameCorrector();
  /// What a caller of correct() bounds, tolerates and does with the pose found.
  struct Context {
    /// Free joints turn at most options.maxFreeTurn from this clip at t (default: the clip
    /// corrected), so a caller that corrects a clip more than once can bound the total turn.
    const Clip* turnReference = nullptr;
    /// Pairs (not the one corrected) that may still collide in the corrected pose and around it:
    /// the search then frees the pair without adding any other contact, for a caller that takes
    /// the rest on later (a baked pose where four limbs collide at once).
    std::span<const LimbPair> tolerated;
    /// The motion around t is checked with the found turns added to it, as a layer over those
    /// frames adds them (repair.h), instead of through a key at t (the planner's sub-keyframe).
    bool asLayer = false;
  };
  /// From `clip` sampled at `t`: the member-moving search for the collisions at t (`pair`'s
  /// first), with the motion around t (one frame each side, at options.substeps) kept free for the
  /// moved member when a position allows it. True with the free pose in `corrected`; `correction`
  /// says what was tried. `t` need not be a frame time.
  bool correct(const Clip& clip, double t, const LimbPair& pair, Pose& corrected, Correction& correction, const Context& context);
  bool correct(const Clip& clip, double t, const LimbPair& pair, Pose& corrected, Correction& correction) {
    return correct(clip, t, pair, corrected, correction, Context{});
  }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace untangle
