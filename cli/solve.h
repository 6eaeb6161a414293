// `untangle solve` as a function, shared with `untangle demo`.
#pragma once

#include <string>

#include "batch.h"
#include "common.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {

struct SolveArgs {
  bool quiet = false;  ///< no summary on stdout
  std::string sheet;   ///< also draw the plain (above) and solved (below) frames into this PNG
  std::string input, output, animation, report, interpolation = "keep", limits;
  /// `solve IN... -o DIR`: the inputs as given (one input without --all is `input`, as before).
  std::vector<std::string> inputs;
  BatchArgs batch;
  double fps = 30.0;
  int substeps = 4;
  int maxSubkeys = 0;  // PlannerOptions::maxSubkeys: 0 automatic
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

/// Several inputs or --all: every clip planned in parallel (cli/batch.h); args.output is a folder
/// that receives one file per input (DIR/<input's file name>, every solved clip of that file in
/// it), args.report one JSON for the run ({"runs": [a solve report per clip]}); prints the summary
/// table and returns the worst exit code.
int solveBatch(const SolveArgs& args);

}  // namespace untangle::cli
