// The reference backend: exact (docs/COLLISION_POLICY.md rule 7) and simple, the oracle the other
// backends are tested against.
#include <cstdint>

#include "exact_pair.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/pair_backend.h"

namespace untangle {
namespace {

class ReferenceBackend final : public PairBackend {
 public:
  explicit ReferenceBackend(std::shared_ptr<const CollisionSetup> setup) : PairBackend(std::move(setup)), posed_(*setup_) {}

  std::string_view name() const override { return "reference"; }
  void setPose(std::span<const Mat4> world, const Pose& pose) override {
    posed_.setPose(world, &pose);
    ++stats_.poses;
  }

 private:
  bool pairCollides(int a, int b) override {
    ++stats_.pairQueries;
    return limbsIntersectExactly(*setup_, posed_, a, b, &stats_);
  }
  double pairOverlap(int a, int b) override {
    ++stats_.pairQueries;
    return static_cast<double>(intersectingTrianglePairs(*setup_, posed_, a, b, &stats_, SIZE_MAX));
  }

  PosedMeshes posed_;
};

}  // namespace

std::unique_ptr<CollisionBackend> makeReferenceBackend(std::shared_ptr<const CollisionSetup> setup) {
  return std::make_unique<ReferenceBackend>(std::move(setup));
}

std::span<const BackendInfo> backendRegistry() {
  static const BackendInfo backends[] = {
      {"mesh", "a box tree per limb, the two trees walked together down to the exact triangle test (default)", makeMeshBackend},
      {"capsule", "one capsule per limb: fast and approximate", makeCapsuleBackend},
      {"reference", "every triangle pair whose bounds overlap, exact test: slow, the oracle", makeReferenceBackend},
  };
  return backends;
}

std::unique_ptr<CollisionBackend> makeBackend(std::string_view name, std::shared_ptr<const CollisionSetup> setup) {
  for (const BackendInfo& b : backendRegistry())
    if (b.name == name) return b.make(std::move(setup));
  return nullptr;
}

}  // namespace untangle
