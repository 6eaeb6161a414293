// What several commands share: loading the input, choosing the animation, collision options.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "untangle/collision/setup.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {

/// Loads `file` and picks `animation`; prints the error (or the warnings) to stderr.
std::optional<std::pair<io::Asset, int>> loadInput(const std::string& file, const std::string& animation);

struct CollisionArgs {
  std::string backend = "mesh";
  std::vector<std::string> ignore;  ///< "A:B" limb names
  double skin = 0.0;
  double skinRel = -1.0;
};
void addCollisionOptions(CLI::App& cmd, CollisionArgs& args);

/// The collision setup for `character` with the user's options; null after printing an error.
std::shared_ptr<const CollisionSetup> makeSetup(const std::string& file, const Character& character, const CollisionArgs& args);

/// Limb names per node (COLLISION_POLICY.md rule 4), "" for nodes that are not limbs.
std::vector<std::string> limbNames(const Character& character);

/// The times checked for `clip` (rule 1): its key range at fps·substeps, or t = 0 without keys.
std::vector<double> checkTimes(const Clip* clip, double fps, int substeps);

}  // namespace untangle::cli
