// Repair of clips whose own keys collide (baked clips: a key on every frame), beyond the paper.
//
// The paper's planner adds sub-keyframes between free keys; a baked clip has no free frame to add
// one to. Repair keeps every key and layers a correction over each colliding period instead, the
// way animators fix baked motion with an additive animation layer:
//   1. detect at every sample (frames × substeps) and group into intersection periods;
//   2. at the centre frame of the longest period (then its quarter points, its ends, and its
//      samples between frames), find a free pose with the paper's member-moving search (section
//      4, FrameCorrector in planner.h): first for the period's pair alone (the other pairs that
//      collide around the frame may stay, no new one may appear), then, where that layer is not
//      kept, for the whole pose, among the paper's candidate planes, then among rings of small
//      turns around each limb's end point (coneRings); where the repair so made leaves
//      collisions, the periods left are taken again with the whole-pose searches alone, over the
//      layers already made; where neither member clears a pair within the bound, one partial step
//      (PlannerOptions::partialSteps) lets both members together clear it;
//   3. per joint it changed, the offset rotation Δ = corrected · current⁻¹ (in the parent's
//      frame) is applied to the clip as  q'(t) = slerp(1, Δ, w(t)) · q(t), with w = 1 from the
//      frame at or before the period to the frame at or after it, easing to 0 over `ease`
//      seconds on both sides (smoothstep; longer for a large turn on a smooth clip, so that the
//      peak angular acceleration stays near the original's): keys inside that window are
//      changed, keys are added on the frames inside it where a track has none, and every key
//      outside it stays bit for bit;
//   4. detect the window again: the layer is kept only if it collides there less than before
//      (else the next frame or search of step 2 is tried); repeat on what still collides
//      (layers compose), up to maxCorrections;
//   5. beyond the paper, as the planner's simplification: largest first, each layer is dropped, or
//      each of its joints dropped or scaled down, and its plateau narrowed a frame at a time, where
//      the clip stays as free.
// A clip that loops (every rotation the same at its first and last key: a walk cycle) is repaired
// as a cycle, so that it still loops: a period across the seam is one period, and a window that
// reaches past one end continues at the other (RepairWindow::loop).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"
#include "untangle/core/collision.h"
#include "untangle/core/planner.h"

namespace untangle {

/// Where repair() is, for a progress display (RepairOptions::progress).
struct RepairProgress {
  enum class Step { Repairing, Simplifying, Diagnosing };
  Step step = Step::Repairing;
  int layers = 0;                  ///< layers kept so far
  long long collisions = 0;        ///< (sample, limb pair) collisions the clip has now
  long long collisionsBefore = 0;  ///< those of the clip as given
};

struct RepairOptions {
  double fps = 30.0;     ///< the frame grid of added keys; detection at fps × substeps
  int substeps = 4;
  int maxCorrections = 48;   ///< layers per clip before giving up
  double minEase = 0.067;    ///< seconds of easing on each side of a period, at least (2 frames at 30 fps)
  /// and long enough to keep the clip's peak angular acceleration within about 1.5× (repair.cpp,
  /// easeFor), but never more than this
  double maxEase = 1.0;
  /// Rings of the second search of step 2 (PlannerOptions::coneRings), when no layer from the
  /// paper's candidates frees the period.
  int coneRings = 4;
  bool simplify = true;  ///< step 5
  /// Called, on the repairing thread, before each period is taken (step 2), when step 5 starts,
  /// and before the diagnosis of what is left; it must not call back into the repair. Empty: none.
  std::function<void(const RepairProgress&)> progress;
  /// The search of step 2. Its maxFreeTurn bounds how far a joint without limits turns from the
  /// original clip at the corrected frame: 20° by default, so that repairs stay small; and the
  /// candidates tried per frame are fewer than the planner's (a small turn is found early or not
  /// at all, and long members — 800-limb rigs — make every candidate costly); and they are tried
  /// nearest first, comfort aside: a repair wants the least turn off the clip.
  PlannerOptions planner = [] {
    PlannerOptions o;
    o.maxFreeTurn = radians(20.0);
    o.maxCandidates = 2000;
    o.partialSteps = 1;
    o.comfort = false;
    return o;
  }();
};

/// One layer: the period it repairs and the window it changes.
struct RepairWindow {
  LimbPair pair;                   ///< the period's pair
  double periodFrom = 0.0, periodTo = 0.0;
  double plateauFrom = 0.0, plateauTo = 0.0;  ///< full strength: the frames at or around the period
  double ease = 0.0;               ///< seconds of easing on each side of the plateau
  /// The eased window on frames: clamped to the clip's key range, but for a looping clip (every
  /// rotation the same at its first and last key), where it may reach past an end and continues
  /// at the other (`loop`), so that the loop stays seamless.
  double from = 0.0, to = 0.0;
  double loop = 0.0;               ///< the clip's length when it loops, else 0
  double frameTime = 0.0;          ///< where the free pose was found
  std::vector<int> joints;         ///< nodes whose rotation the layer changes
  double maxAngleDeg = 0.0;        ///< the largest |Δ| of the layer
};

struct RepairResult {
  Clip clip;                                  ///< the repaired clip
  std::vector<double> times;                  ///< the samples checked
  std::vector<std::vector<LimbPair>> before;  ///< colliding pairs per sample, as given
  std::vector<std::vector<LimbPair>> after;   ///< and after the repair
  std::vector<RepairWindow> windows;          ///< the layers, in the order they were made
  std::vector<Correction> failed;             ///< periods no free pose was found for
  /// A period that still collides after the repair, and what it would take (a diagnosis beyond
  /// the paper, not a repair): the search of step 2 for the whole pose, once more at the frame
  /// nearest the period's middle, within the repair's bound and then 25, 30, 45, 60 and 90° from
  /// the clip's pose; `freedWithinDeg` is the first that frees that frame (0: none up to
  /// `searchedDeg`; `searchedDeg` 0: not searched again, as only the 8 longest periods are). Freed
  /// within the repair's own bound, the pose was found but no layer over the period was kept
  /// (`reason`, the last one given). Longest first.
  struct Unfreed {
    LimbPair pair;
    double periodFrom = 0.0, periodTo = 0.0;
    double frameTime = 0.0;
    double freedWithinDeg = 0.0;
    double searchedDeg = 0.0;
    std::string reason;
  };
  std::vector<Unfreed> unfreed;
  std::string fault;                          ///< non-empty: a pose overflows (detect.h); nothing repaired
  bool collisionFree() const;
};

/// Repairs `clip` on `character` with `backend`. Deterministic.
RepairResult repair(const Character& character, const Clip& clip, CollisionBackend& backend, const RepairOptions& options);

}  // namespace untangle
