// The pair policy file that `untangle policy` writes and `--policy` reads: which whole limb pairs
// are not checked, and why (collision/policy.h learns it). Users may edit it; any other checker
// can apply the same list as `--ignore A:B` pairs.
//
// Schema (version 1), keys in this order when written:
//   {
//     "untangle_policy": 1,            required when read; the schema version
//     "file": "CesiumMan.glb",         the file it was learned from (name only)
//     "samples": 1000,                 random poses drawn
//     "seed": 1,                       their seed
//     "amplitude": 0.6,                radians a free joint turns from rest, at most, in a random pose
//     "threshold": 0.95,               fraction of poses at which a pair counts as "always" colliding
//     "clips": true,                   whether the file's clips were used
//     "key_poses": 48,                 clip key poses tested (every key time of every clip)
//     "checked_by_default": 166,       pairs the default policy (docs/COLLISION_POLICY.md rule 5) checks
//     "disabled": [                    required when read; sorted by (a, b), a < b as strings
//       {"a": "LIMB", "b": "LIMB", "reason": "always-in-clips", "fraction": 1.0, "samples": 48},
//       ...
//     ]
//   }
// a, b: limb names as untangle prints them (Character::limbName: the node name, `#index` for an
// unnamed node, `name#index` when two limbs share a name). reason: "adjacent" (rule 5a; fraction
// null, samples 0: never tested), "rest-pose" (rule 5b; fraction 1, samples 1), "always" (collided in
// `fraction` of `samples` random poses), "always-in-clips" (in `fraction` of `samples` clip key
// poses) or "user" (added by hand; fraction and samples may be left out). Only "untangle_policy"
// and "disabled" (with a, b and reason in each entry) are required when reading; keys that are not
// in the schema are ignored; a value of the wrong type is an error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "untangle/io/result.h"

namespace untangle::io {

struct PolicyFileEntry {
  std::string a, b;    ///< limb names
  std::string reason;  ///< one of kPolicyReasons
  double fraction = -1.0;  ///< −1: none (null or absent)
  long long samples = 0;
};

struct PolicyFile {
  std::string file;
  long long samples = 0;
  uint64_t seed = 0;
  double amplitude = 0.0;
  double threshold = 0.0;
  bool clips = false;
  long long keyPoses = 0;
  long long checkedByDefault = 0;
  std::vector<PolicyFileEntry> disabled;
};

/// The reasons a policy file may give.
inline constexpr std::string_view kPolicyReasons[] = {"adjacent", "rest-pose", "always", "always-in-clips", "user"};

/// The JSON text (schema above), one disabled pair per line, ending in a newline. Entries are
/// written as given (callers sort them). Deterministic: the same value gives the same bytes. Names
/// that are not UTF-8 are written with U+FFFD in place of the bad bytes.
std::string policyJson(const PolicyFile& policy);

/// Parses policy JSON; errors read "NAME: disabled[3]: reason 'x' is not one of ..." (NAME names
/// the file in messages).
Result<PolicyFile> parsePolicyJson(std::string_view text, const std::string& name);
/// Reads and parses the file at `path`.
Result<PolicyFile> readPolicyFile(const std::filesystem::path& path);

}  // namespace untangle::io
