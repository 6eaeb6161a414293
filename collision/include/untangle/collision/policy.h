// A pair policy learned from the character: which limb pairs are not worth checking, derived the
// way MoveIt's setup assistant derives its allowed collision matrix (adjacent links, links in
// contact at the default pose, links in contact in nearly every sampled pose), plus the poses of
// the file's own clips. `untangle policy` writes it (io/policy_file.h has the JSON schema);
// `--policy` applies it as CollisionOptions::ignore entries.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "untangle/collision/setup.h"
#include "untangle/core/clip.h"

namespace untangle {

/// Why a pair is disabled by a policy. Adjacent and RestPose are what CollisionSetup skips by
/// default (docs/COLLISION_POLICY.md rule 5a, 5b); Always and AlwaysInClips are learned; User marks
/// a pair added to the file by hand.
enum class PolicyReason { Adjacent, RestPose, Always, AlwaysInClips, User };
/// "adjacent", "rest-pose", "always", "always-in-clips", "user" (the JSON spelling).
std::string_view policyReasonName(PolicyReason reason);
/// The reason spelled `name`; false when it is none of them.
bool parsePolicyReason(std::string_view name, PolicyReason& reason);

/// One disabled limb pair with its evidence.
struct PolicyPair {
  LimbPair pair;  ///< skeleton node indices, a < b
  PolicyReason reason = PolicyReason::User;
  /// Fraction of the `samples` poses in which the pair collided: random poses (Always), clip key
  /// poses (AlwaysInClips), the rest pose (RestPose: 1 of 1); −1 when there is no evidence
  /// (Adjacent pairs are never tested, User pairs are the user's word).
  double fraction = -1.0;
  int samples = 0;
};

struct PolicyOptions {
  /// Random poses drawn (randomPose): each free joint turned from rest by up to `amplitude` radians
  /// about a random axis, limited joints uniform within their limits, the root at rest.
  int samples = 1000;
  uint64_t seed = 1;
  double amplitude = 0.6;
  /// A pair is disabled as Always / AlwaysInClips when it collides in at least this fraction of
  /// the random / key poses.
  double threshold = 0.95;
  /// Also learn from the key poses of the file's clips (every key time of every clip).
  bool clips = true;
  /// The AlwaysInClips rule needs at least this many key poses over all clips: a scenario with a
  /// handful of free keys (its interpolation colliding) says nothing about "always".
  int minKeyPoses = 10;
  /// At most this fraction of the pairs checked by default is disabled by the learned rules
  /// (Always, AlwaysInClips); when more qualify, the most frequent are kept (ties: limb order).
  double maxLearnedShare = 1.0 / 3.0;
};

/// How often one pair checked by default collided.
struct PairFrequency {
  LimbPair pair;
  int randomHits = 0;  ///< of PolicyOptions::samples random poses
  int keyHits = 0;     ///< of LearnedPolicy::keyPoses clip key poses
};

struct LearnedPolicy {
  PolicyOptions options;
  int checkedByDefault = 0;  ///< pairs the default CollisionSetup checks
  int keyPoses = 0;          ///< clip key poses tested (0 without clips)
  int randomFaults = 0;      ///< random poses skipped because they overflowed (worldFault)
  /// Pairs that qualified for a learned rule but were kept checked by maxLearnedShare.
  int keptByCap = 0;
  /// Every disabled pair, adjacent and rest-pose ones included, sorted by (a, b).
  std::vector<PolicyPair> disabled;
  /// Every pair checked by default with its counts, sorted by (a, b).
  std::vector<PairFrequency> frequencies;
};

/// Learns the policy of `setup`'s character (a setup with default options, so that its Checked,
/// Adjacent and RestPose reasons are rule 5's) with the mesh backend: options.samples random
/// poses, then every key time of every clip in `clips`. Deterministic: the same character, clips
/// and options give the same result, on any number of threads. The poses are spread over the
/// threads of the caller's oneTBB arena (outside one: all cores). Clip key poses that overflow (worldFault) are skipped and
/// not counted.
LearnedPolicy learnPolicy(std::shared_ptr<const CollisionSetup> setup, std::span<const Clip> clips,
                          const PolicyOptions& options = {});

}  // namespace untangle
