// The shared scenarios (../shared/scenarios) as the benchmarks load them: each file's character
// and its one clip, at the scenario's own frame rate (scenarios/expected.json). Empty when
// ../shared is absent.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "untangle/io/gltf.h"

namespace untangle {

struct SharedScenario {
  std::string name;
  std::shared_ptr<Character> character;
  Clip clip;
  double fps;
};

inline std::vector<SharedScenario> sharedScenarios() {
  const std::filesystem::path dir = std::string(UNTANGLE_SHARED_DIR) + "/scenarios";
  const std::pair<const char*, double> scenarios[] = {{"cesium_arm_behind_back", 24}, {"cesium_lotus", 8}, {"figure_arms_fold_swap", 30},
                                                      {"robot_haymaker", 30}, {"figure_ankle_cross", 24}};
  std::vector<SharedScenario> out;
  for (const auto& [name, fps] : scenarios) {
    auto asset = io::load(dir / (std::string(name) + ".glb"));
    if (!asset) continue;  // ../shared absent
    out.push_back({name, std::make_shared<Character>(std::move(asset->character)), asset->animations[0], fps});
  }
  return out;
}

}  // namespace untangle
