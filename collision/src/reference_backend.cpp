// The reference backend: exact and simple, the oracle the other backends are tested against.
#include "exact_pair.h"
#include "untangle/collision/backends.h"

namespace untangle {
namespace {

class ReferenceBackend final : public CollisionBackend {
 public:
  explicit ReferenceBackend(std::shared_ptr<const CollisionSetup> setup) : setup_(std::move(setup)), posed_(*setup_) {}

  std::string_view name() const override { return "reference"; }
  void setPose(std::span<const Mat4> world, const Pose& pose) override {
    posed_.setPose(world, &pose);
    ++stats_.poses;
  }
  void collidingPairs(std::vector<LimbPair>& out) override {
    out.clear();
    for (const LimbPair& p : setup_->checkedPairs()) {
      ++stats_.pairQueries;
      if (limbsIntersectExactly(*setup_, posed_, p.a, p.b, &stats_)) out.push_back(p);
    }
  }
  bool collides(int limb) override {
    for (int other : setup_->partners(limb)) {
      ++stats_.pairQueries;
      if (limbsIntersectExactly(*setup_, posed_, limb, other, &stats_)) return true;
    }
    return false;
  }
  const CollisionStats& stats() const override { return stats_; }
  void resetStats() override { stats_ = {}; }

 private:
  std::shared_ptr<const CollisionSetup> setup_;
  PosedMeshes posed_;
  CollisionStats stats_;
};

}  // namespace

std::unique_ptr<CollisionBackend> makeReferenceBackend(std::shared_ptr<const CollisionSetup> setup) {
  return std::make_unique<ReferenceBackend>(std::move(setup));
}

std::unique_ptr<CollisionBackend> makeBackend(std::string_view name, std::shared_ptr<const CollisionSetup> setup) {
  if (name == "reference") return makeReferenceBackend(std::move(setup));
  if (name == "mesh") return makeMeshBackend(std::move(setup));
  if (name == "capsule") return makeCapsuleBackend(std::move(setup));
  return nullptr;
}

}  // namespace untangle
