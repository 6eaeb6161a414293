// `untangle solve` as a function, shared with `untangle demo`.
#pragma once

#include <string>

#include "common.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {

struct SolveArgs {
  bool quiet = false;  ///< no summary on stdout
  std::string sheet;   ///< also draw the plain (above) and solved (below) frames into this PNG
  std::string input, output, animation, report, interpolation = "keep", limits;
  double fps = 30.0;
  int substeps = 4;
  int maxSubkeys = 32;
  bool inPlace = false;
  InputArgs inputOptions;
  CollisionArgs collision;
};

struct SolveSummary {
  long long before = 0, after = 0;
  size_t subkeys = 0;
  double planMs = 0.0;
};

/// Plans animation `animation` of `asset` (limits already applied), writes args.output and the
/// report; returns the exit code (0 free, 1 collisions remain, 2 bad input).
int solveAsset(const io::Asset& asset, int animation, const SolveArgs& args, SolveSummary* summary = nullptr);

}  // namespace untangle::cli
