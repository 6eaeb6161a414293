// The JSON reports of `untangle check` and `untangle solve` (schemas in the README), built in the
// library so that every front end writes the same documents. Text that is not UTF-8 (a file name
// in another encoding) is written with U+FFFD in place of the bad bytes, never refused.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"
#include "untangle/core/collision.h"
#include "untangle/core/motion_quality.h"
#include "untangle/core/planner.h"
#include "untangle/core/repair.h"

namespace untangle::io {

/// How detection ran, as both reports state it.
struct DetectionInfo {
  std::string backend;
  double fps = 30.0;
  int substeps = 1;
  double skin = 0.0;  ///< metres
  std::vector<std::string> ignored;  ///< pairs the user ignored, "A:B"
  std::string policy;                ///< the --policy file whose pairs were not checked (empty: none)
};

/// `untangle check FILE --output R.json`: the options, then what detectSamples found at `times`
/// (`collisions` object: counts, periods, colliding samples with their pairs and members).
std::string checkReport(const std::string& file, const Character& character, const Clip* clip, const DetectionInfo& detection,
                        std::span<const double> times, std::span<const std::vector<LimbPair>> perSample);

struct SolveReportInfo {
  std::string input, output, interpolation, limits;
  DetectionInfo detection;
  int maxSubkeys = 0;
  double maxFreeTurnDeg = 0.0;
  double planMs = 0.0, totalMs = 0.0;
};

/// `untangle solve IN -o OUT --report R.json`: options, collisions before and after, each
/// correction (a failed one with its reason; one without a frame in reach has no time or frame),
/// the sub-keyframes, and the motion's figures (motionFigures: keys, effort, peak angular
/// acceleration) of the plain interpolation and of the solution, with the solution's deviation
/// from it (max, mean degrees) and the largest move of a joint (metres).
std::string solveReport(const Character& character, const Clip& plain, const PlanResult& result, const SolveReportInfo& info);

struct RepairReportInfo {
  std::string input, output;
  DetectionInfo detection;
  double ms = 0.0;
};

/// `untangle repair`'s report of one clip: collisions before and after, each window (period,
/// eased span, joints, largest turn), the periods no free pose was found for, and the motion's
/// figures (motionFigures) of the original and the repaired clip, with the repaired clip's deviation
/// from the original.
std::string repairReport(const Character& character, const Clip& original, const RepairResult& result, const RepairReportInfo& info);

}  // namespace untangle::io
