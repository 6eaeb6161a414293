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

}  // namespace untangle
