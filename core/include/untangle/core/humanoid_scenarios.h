// Keyframe scenarios on the built-in humanoid where every key pose is free of self-collision but
// the plain interpolation is not. `untangle demo` writes them (models/humanoid-scenarios.glb holds
// them as animations) and solves them.
#pragma once

#include <string>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"

namespace untangle {

/// One bone's pose in a key: the bone (from its joint to the next joint, or to its tip) points
/// along `direction` in world space (the figure faces +Z, its right is −X, Y is up), then turns
/// by `twist` degrees about itself. Bones are posed root first, so a direction is reached
/// whatever the parents do; hinges and 2-DOF joints get the nearest direction their axes allow.
struct BoneAim {
  std::string joint;
  Vec3 direction;
  double twist = 0.0;
};

struct ScenarioKey {
  double time = 0.0;
  std::vector<BoneAim> bones;  ///< bones not listed keep their rest rotation
  Vec3 rootOffset{0.0};        ///< added to the waist's rest position, metres
};

struct HumanoidScenario {
  std::string name;
  std::string description;
  double fps = 10.0;
  std::vector<ScenarioKey> keys;
  bool solvable = true;  ///< false: the planner is expected to end by asking for a key
};

const std::vector<HumanoidScenario>& humanoidScenarios();

/// The scenario as a clip on `humanoid`: one LINEAR rotation track per joint any key poses, with a
/// value at every key (and a waist translation track when a key moves it), stored as float as a
/// file holds them.
Clip scenarioClip(const Character& humanoid, const HumanoidScenario& scenario);

}  // namespace untangle
