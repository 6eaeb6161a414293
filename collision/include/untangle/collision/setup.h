// What every collision backend shares: the limbs' triangles grouped per mesh instance, welded
// topology, the skin offset, and the pair policy (docs/COLLISION_POLICY.md rules 4–8).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/collision.h"

namespace untangle {

struct CollisionOptions {
  double skin = 0.0;     ///< D in metres (rule 8); ignored when skinRel ≥ 0
  double skinRel = -1.0; ///< when ≥ 0: D = skinRel × the largest extent of the rest-pose bounds
  std::vector<LimbPair> ignore;  ///< user-ignored limb pairs (rule 5c)
};

/// One limb's triangles from one mesh instance.
struct LimbPart {
  int limb = -1;
  int instance = -1;
  std::vector<uint32_t> triangles;  ///< triangle indices into the instance's mesh
};

/// Why a limb pair is or is not checked (rule 5).
enum class PairReason { Checked, Adjacent, RestPose, Ignored };
const char* pairReasonName(PairReason reason);

class CollisionSetup {
 public:
  /// Prepares `character` (which must outlive the setup and not change) for collision queries:
  /// groups triangles into parts, welds vertices, resolves the skin offset and builds the pair
  /// policy, running the exact rest-pose test of rule 5b.
  static std::shared_ptr<const CollisionSetup> create(const Character& character, const CollisionOptions& options);

  const Character& character() const { return *character_; }
  const LimbTree& tree() const { return tree_; }
  std::span<const LimbPart> parts() const { return parts_; }
  /// Part indices of a limb (node index).
  std::span<const int> partsOf(int limb) const { return partsOfLimb_[static_cast<size_t>(limb)]; }
  /// For each vertex of an instance, the first vertex at the same stored position (rule 6).
  std::span<const uint32_t> weld(int instance) const { return weld_[static_cast<size_t>(instance)]; }
  /// The skin offset D in metres actually used (rule 8).
  double skin() const { return skin_; }

  /// The limbs with triangles, sorted.
  std::span<const int> limbs() const { return limbs_; }
  PairReason reason(int a, int b) const;
  bool checked(int a, int b) const { return reason(a, b) == PairReason::Checked; }
  /// Checked pairs, sorted.
  std::span<const LimbPair> checkedPairs() const { return checked_; }
  /// Checked partners of a limb, sorted.
  std::span<const int> partners(int limb) const { return partners_[static_cast<size_t>(limb)]; }

  /// True when triangles ta and tb of one instance share a welded vertex (rule 6: ignored).
  bool shareVertex(int instance, uint32_t ta, uint32_t tb) const;

  /// What a backend derives from this setup alone, shared by every backend of the setup on any
  /// thread (the mesh backend's trees of rigid parts): made by `make` at the first call for
  /// `backend`, and again once every holder of the last one has let it go (the setup keeps none
  /// alive); thread-safe.
  std::shared_ptr<void> backendShared(std::string_view backend, const std::function<std::shared_ptr<void>()>& make) const;

 private:
  const Character* character_ = nullptr;
  LimbTree tree_;
  std::vector<LimbPart> parts_;
  std::vector<std::vector<int>> partsOfLimb_;
  std::vector<std::vector<uint32_t>> weld_;
  std::vector<int> limbs_;
  std::vector<int> limbIndex_;         // node → position in limbs_, −1
  std::vector<PairReason> reasons_;    // limbs_.size()² table
  std::vector<LimbPair> checked_;
  std::vector<std::vector<int>> partners_;
  double skin_ = 0.0;
  mutable std::mutex sharedMutex_;
  mutable std::map<std::string, std::weak_ptr<void>, std::less<>> shared_;
};

}  // namespace untangle
