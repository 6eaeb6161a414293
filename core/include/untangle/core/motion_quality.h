// How far a solved motion strays from the plain interpolation it replaces, over the samples
// checked (the report's `quality`).
#pragma once

#include <span>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"

namespace untangle {

struct MotionDeviation {
  double maxAngleDeg = 0.0;      ///< largest change of a limb's local rotation at a sample
  double meanAngleDeg = 0.0;     ///< mean over limbs and samples
  double maxDisplacement = 0.0;  ///< largest move of a limb's joint origin (metres, world)
};

/// `solved` against `plain` at every time in `times`, over the limbs of `character`.
MotionDeviation deviation(const Character& character, const Clip& plain, const Clip& solved, std::span<const double> times);

/// How a clip's rotations move, as ../shared/tools/motion_quality.py measures it (the same
/// definitions, so the figures agree): rotation channels sampled at n + 1 evenly spaced times over
/// their key range, n = round(range · fps · substeps).
struct MotionFigures {
  int keys = 0;            ///< distinct key times over all rotation channels (to 1e-6 s)
  double effort = 0.0;     ///< ∫ |angular acceleration|² dt summed over joints (rad²/s³); 0 for linear motion
  double peakAccel = 0.0;  ///< the largest angular acceleration of one joint at one sample (rad/s²)
  double deviationMaxDeg = 0.0;   ///< against another clip (motionFigures' `reference`), else 0
  double deviationMeanDeg = 0.0;  ///< mean over samples and the joints with a rotation channel in either
};
/// The figures of `clip`; with `reference` (the plain interpolation, or the clip before a repair)
/// also the deviation from it, joints without a channel holding their rest rotation.
MotionFigures motionFigures(const Skeleton& skeleton, const Clip& clip, double fps, int substeps, const Clip* reference = nullptr);
/// The same figures at `times` (ascending) only: effort and peak acceleration of the motion
/// sampled there (each interval with its own length), deviation over those samples.
/// motionFigures samples the clip's span evenly.
MotionFigures motionFiguresAt(const Skeleton& skeleton, const Clip& clip, std::span<const double> times, const Clip* reference = nullptr);

}  // namespace untangle
