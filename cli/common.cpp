#include "common.h"

#include <iostream>

#include "untangle/collision/backends.h"

namespace untangle::cli {

std::optional<std::pair<io::Asset, int>> loadInput(const std::string& file, const std::string& animation) {
  auto asset = io::load(file);
  if (!asset) {
    std::cerr << "untangle: " << asset.error().message << "\n";
    return std::nullopt;
  }
  auto index = asset->findAnimation(animation);
  if (!index) {
    std::cerr << "untangle: " << index.error().message << "\n";
    return std::nullopt;
  }
  for (const std::string& w : asset->warnings) std::cerr << "warning: " << w << "\n";
  return std::pair{std::move(*asset), *index};
}

void addCollisionOptions(CLI::App& cmd, CollisionArgs& args) {
  cmd.add_option("--backend", args.backend, "collision backend")->check(CLI::IsMember({"mesh", "capsule", "reference"}));
  cmd.add_option("--ignore", args.ignore, "limb pair never checked, as A:B (limb names); repeatable");
  auto* skin = cmd.add_option("--skin", args.skin, "skin offset D in metres: contacts shallower than about 2D are not collisions")
                   ->check(CLI::NonNegativeNumber);
  cmd.add_option("--skin-rel", args.skinRel, "skin offset as a fraction of the character's largest rest extent")
      ->check(CLI::NonNegativeNumber)
      ->excludes(skin);
}

std::vector<std::string> limbNames(const Character& character) {
  const LimbTree tree = character.limbTree();
  std::vector<std::string> names(static_cast<size_t>(character.skeleton.nodeCount()));
  for (int limb : tree.limbs()) names[static_cast<size_t>(limb)] = character.limbName(limb);
  return names;
}

std::shared_ptr<const CollisionSetup> makeSetup(const std::string& file, const Character& character, const CollisionArgs& args) {
  CollisionOptions options;
  options.skin = args.skin;
  options.skinRel = args.skinRel;
  const std::vector<std::string> names = limbNames(character);
  auto find = [&](const std::string& name) {
    for (size_t i = 0; i < names.size(); ++i)
      if (!names[i].empty() && names[i] == name) return static_cast<int>(i);
    return -1;
  };
  for (const std::string& pair : args.ignore) {
    const size_t colon = pair.find(':');
    const int a = colon == std::string::npos ? -1 : find(pair.substr(0, colon));
    const int b = colon == std::string::npos ? -1 : find(pair.substr(colon + 1));
    if (a < 0 || b < 0 || a == b) {
      std::cerr << "untangle: " << file << ": --ignore " << pair << ": expected two different limb names as A:B"
                << " (see `untangle info " << file << "`)\n";
      return nullptr;
    }
    options.ignore.push_back({std::min(a, b), std::max(a, b)});
  }
  return CollisionSetup::create(character, options);
}

std::vector<double> checkTimes(const Clip* clip, double fps, int substeps) {
  if (!clip || clip->tracks.empty()) return {0.0};
  return sampleTimes(clip->startTime(), clip->endTime(), fps, substeps);
}

}  // namespace untangle::cli
