#include "untangle/collision/setup.h"

#include <algorithm>
#include <map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "exact_pair.h"
#include "untangle/collision/posed_meshes.h"

namespace untangle {

const char* pairReasonName(PairReason reason) {
  switch (reason) {
    case PairReason::Checked: return "checked";
    case PairReason::Adjacent: return "adjacent";
    case PairReason::RestPose: return "intersecting at rest";
    case PairReason::Ignored: return "ignored by the user";
  }
  return "";
}

PairReason CollisionSetup::reason(int a, int b) const {
  const int i = limbIndex_[static_cast<size_t>(a)], j = limbIndex_[static_cast<size_t>(b)];
  if (i < 0 || j < 0 || i == j) return PairReason::Adjacent;
  return reasons_[static_cast<size_t>(i) * limbs_.size() + static_cast<size_t>(j)];
}

bool CollisionSetup::shareVertex(int instance, uint32_t ta, uint32_t tb) const {
  const auto& idx = character_->meshes[static_cast<size_t>(instance)].mesh.indices;
  const auto& w = weld_[static_cast<size_t>(instance)];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (w[idx[3 * ta + static_cast<uint32_t>(i)]] == w[idx[3 * tb + static_cast<uint32_t>(j)]]) return true;
  return false;
}

std::shared_ptr<void> CollisionSetup::backendShared(std::string_view backend, const std::function<std::shared_ptr<void>()>& make) const {
  std::lock_guard lock(sharedMutex_);
  std::weak_ptr<void>& slot = shared_[std::string(backend)];
  std::shared_ptr<void> data = slot.lock();
  if (!data) slot = data = make();
  return data;
}

std::shared_ptr<const CollisionSetup> CollisionSetup::create(const Character& character, const CollisionOptions& options) {
  auto setup = std::make_shared<CollisionSetup>();
  CollisionSetup& s = *setup;
  s.character_ = &character;
  s.tree_ = character.limbTree();
  s.limbs_.assign(s.tree_.limbs().begin(), s.tree_.limbs().end());
  const size_t nodes = static_cast<size_t>(character.skeleton.nodeCount());
  s.limbIndex_.assign(nodes, -1);
  for (size_t i = 0; i < s.limbs_.size(); ++i) s.limbIndex_[static_cast<size_t>(s.limbs_[i])] = static_cast<int>(i);

  // Parts: the triangles of each (instance, limb), instances in order, limbs ascending.
  s.partsOfLimb_.assign(nodes, {});
  for (size_t i = 0; i < character.meshes.size(); ++i) {
    const MeshInstance& m = character.meshes[i];
    s.weld_.push_back(weldByPosition(m.mesh.positions));
    std::map<int, std::vector<uint32_t>> byLimb;
    for (size_t t = 0; t < m.triangleLimb.size(); ++t) byLimb[m.triangleLimb[t]].push_back(static_cast<uint32_t>(t));
    for (auto& [limb, triangles] : byLimb) {
      s.partsOfLimb_[static_cast<size_t>(limb)].push_back(static_cast<int>(s.parts_.size()));
      s.parts_.push_back({limb, static_cast<int>(i), std::move(triangles)});
    }
  }

  // Rule 8: D, possibly relative to the rest-pose bounds (all nodes at rest TRS).
  const Skeleton& skeleton = character.skeleton;
  std::vector<Mat4> rest(nodes);
  computeWorld(skeleton, Pose::rest(skeleton), rest);
  PosedMeshes posed(s);
  if (options.skinRel >= 0.0) {
    posed.setPose(rest, nullptr);
    Vec3 lo(1e300), hi(-1e300);
    for (const LimbPart& part : s.parts_) {
      const auto pos = posed.positions(part.instance);
      const auto& idx = character.meshes[static_cast<size_t>(part.instance)].mesh.indices;
      for (uint32_t t : part.triangles)
        for (int k = 0; k < 3; ++k) lo = glm::min(lo, pos[idx[3 * t + static_cast<uint32_t>(k)]]), hi = glm::max(hi, pos[idx[3 * t + static_cast<uint32_t>(k)]]);
    }
    const Vec3 extent = hi - lo;
    s.skin_ = options.skinRel * std::max({extent.x, extent.y, extent.z, 0.0});
  } else {
    s.skin_ = std::max(0.0, options.skin);
  }

  // Rule 5: adjacency, user ignores, then the exact rest-pose test — in the bind pose for two
  // purely skinned limbs, else with every node at rest TRS.
  const size_t n = s.limbs_.size();
  s.reasons_.assign(n * n, PairReason::Adjacent);
  auto purelySkinned = [&](int limb) {
    for (int p : s.partsOf(limb))
      if (!character.meshes[static_cast<size_t>(s.parts_[static_cast<size_t>(p)].instance)].skinned()) return false;
    return true;
  };
  PosedMeshes bind(s);
  bind.setBindPose();
  posed.setPose(rest, nullptr);
  // Each limb's bounds in either geometry first: most pairs are apart, and need no triangle. This
  // also computes every position the pair tests below read, so that they only read `posed` and
  // `bind` and can run on several threads (a rig of 840 limbs has 350,000 pairs).
  std::vector<Box> restBounds(n), bindBounds(n);
  std::vector<char> skinnedOnly(n);
  for (size_t i = 0; i < n; ++i) {
    skinnedOnly[i] = purelySkinned(s.limbs_[i]);
    restBounds[i] = limbBounds(s, posed, s.limbs_[i]);
    if (skinnedOnly[i]) bindBounds[i] = limbBounds(s, bind, s.limbs_[i]);
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& range) {
    for (size_t i = range.begin(); i < range.end(); ++i)
      for (size_t j = i + 1; j < n; ++j) {
        const int a = s.limbs_[i], b = s.limbs_[j];
        PairReason r = PairReason::Checked;
        if (s.tree_.adjacent(a, b)) {
          r = PairReason::Adjacent;
        } else if (std::find(options.ignore.begin(), options.ignore.end(), LimbPair{std::min(a, b), std::max(a, b)}) != options.ignore.end()) {
          r = PairReason::Ignored;
        } else {
          const bool inBind = skinnedOnly[i] && skinnedOnly[j];
          const std::vector<Box>& bounds = inBind ? bindBounds : restBounds;
          if (intersectingTrianglePairs(s, inBind ? bind : posed, a, b, bounds[i], bounds[j], nullptr, 1) > 0) r = PairReason::RestPose;
        }
        s.reasons_[i * n + j] = s.reasons_[j * n + i] = r;
      }
  });
  s.partners_.assign(nodes, {});
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      if (s.reasons_[i * n + j] != PairReason::Checked) continue;
      const int a = s.limbs_[i], b = s.limbs_[j];
      s.checked_.push_back({a, b});
      s.partners_[static_cast<size_t>(a)].push_back(b);
      s.partners_[static_cast<size_t>(b)].push_back(a);
    }
  for (auto& p : s.partners_) std::sort(p.begin(), p.end());
  return setup;
}

}  // namespace untangle
