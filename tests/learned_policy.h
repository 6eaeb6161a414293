// The collision options a test uses to apply a character's learned pair policy (`untangle policy`,
// collision/policy.h): the pairs it learned (always colliding, in random poses or in the clips'
// key poses) ignored on top of rule 5's defaults.
#pragma once

#include <span>

#include "untangle/collision/policy.h"
#include "untangle/collision/setup.h"

namespace untangle::test {

inline CollisionOptions learnedPolicyOptions(const Character& character, std::span<const Clip> clips) {
  CollisionOptions options;
  for (const PolicyPair& p : learnPolicy(CollisionSetup::create(character, {}), clips).disabled)
    if (p.reason == PolicyReason::Always || p.reason == PolicyReason::AlwaysInClips) options.ignore.push_back(p.pair);
  return options;
}

}  // namespace untangle::test
