// The pair policy at the command line: `untangle policy` learns it (collision/policy.h) and writes
// it (io/policy_file.h); `--policy FILE` (check, solve, sheet, info, and every command that uses
// addCollisionOptions) reads it back and resolves its limb names on the character.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "untangle/collision/policy.h"
#include "untangle/io/policy_file.h"
#include "untangle/io/result.h"

namespace untangle::cli {

/// Reads the policy file `path` and resolves its pairs on `character`: every entry must name two
/// different limbs (Character::limbName) and give a known reason. Errors read
/// "PATH: disabled[3]: no limb 'X' in FILE (see `untangle info FILE`)"; `file` names the character's
/// file in them.
io::Result<std::vector<PolicyPair>> loadPolicy(const std::string& path, const std::string& file, const Character& character);

/// `--policy learn`: the policy learned from the character and its clips in memory, as
/// `untangle policy FILE` would write it with its defaults (one name for a folder of characters
/// that each need their own). Any other value is a policy file (a file named "learn": ./learn).
constexpr const char* kLearnPolicy = "learn";

/// loadPolicy(path, ...), or with path == kLearnPolicy the learned policy's pairs.
io::Result<std::vector<PolicyPair>> policyFor(const std::string& path, const std::string& file, const Character& character,
                                             std::span<const Clip> clips);

/// The collision setup for `character` with `options` (the user's ignores, skin offset) and every
/// pair of `policy` not checked. Adjacent and rest-pose entries are what rule 5 skips by default,
/// so they are added to CollisionOptions::ignore only when the setup would otherwise check them
/// (a skin offset can free a rest-pose pair; a policy from another file can name other pairs):
/// CollisionSetup looks each ignore entry up linearly, and a character with many limbs has
/// hundreds of thousands of rest-pose pairs.
std::shared_ptr<const CollisionSetup> setupWithPolicy(const Character& character, CollisionOptions options,
                                                      std::span<const PolicyPair> policy);

/// The file form of `policy`, learned from `file` (its name only is kept): pairs named by limb
/// name, each written as a < b (byte order), sorted by (a, b).
io::PolicyFile policyFile(const LearnedPolicy& policy, const std::string& file, const Character& character);

}  // namespace untangle::cli
