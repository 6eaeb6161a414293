#include "fcl_backend.h"

#include <fcl/fcl.h>

#include <cstdint>

#include "untangle/collision/pair_backend.h"
#include "untangle/collision/posed_meshes.h"

namespace untangle::bench {
namespace {

template <class BV>
class FclBackend final : public PairBackend {
 public:
  using Model = fcl::BVHModel<BV>;

  explicit FclBackend(std::shared_ptr<const CollisionSetup> setup) : PairBackend(std::move(setup)), posed_(*setup_, true) {
    parts_.resize(setup_->parts().size());
  }
  std::string_view name() const override { return std::is_same_v<BV, fcl::OBBRSSd> ? "fcl-obbrss" : "fcl-aabb"; }

  void setPose(std::span<const Mat4> world, const Pose& pose) override {
    posed_.setPose(world, &pose);
    ++stats_.poses;
    for (size_t p = 0; p < parts_.size(); ++p) {
      const LimbPart& src = setup_->parts()[p];
      Part& part = parts_[p];
      const bool skinned = setup_->character().meshes[static_cast<size_t>(src.instance)].skinned();
      if (!part.model || (skinned && posed_.moved(src.instance))) fit(part, src, skinned);
      if (!skinned) part.object->setTransform(toFcl(posed_.rigidMatrix(src.instance)));
      part.object->computeAABB();
    }
  }

 private:
  struct Part {
    std::shared_ptr<Model> model;
    std::unique_ptr<fcl::CollisionObjectd> object;
    std::vector<uint32_t> vertices;  // the instance vertices this part's triangles use
    std::vector<fcl::Vector3d> points;
  };

  static fcl::Transform3d toFcl(const Mat4& m) {
    fcl::Transform3d t = fcl::Transform3d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) t.linear()(r, c) = m[c][r];
      t.translation()(r) = m[3][r];
    }
    return t;
  }

  // Rigid parts: the node-frame geometry, built once (FCL needs a rigid transform: the humanoid's
  // nodes have no scale). Skinned parts: world positions, refitted when they move.
  void fit(Part& part, const LimbPart& src, bool skinned) {
    const std::span<const Vec3> pos = skinned ? posed_.positions(src.instance) : posed_.rigidLocal(src.instance);
    const auto& idx = setup_->character().meshes[static_cast<size_t>(src.instance)].mesh.indices;
    std::vector<uint32_t> compact;  // instance vertex → part vertex
    if (part.vertices.empty()) {
      compact.assign(pos.size(), UINT32_MAX);
      for (uint32_t t : src.triangles)
        for (uint32_t k = 0; k < 3; ++k)
          if (uint32_t& c = compact[idx[3 * t + k]]; c == UINT32_MAX) c = static_cast<uint32_t>(part.vertices.size()), part.vertices.push_back(idx[3 * t + k]);
    }
    part.points.resize(part.vertices.size());
    for (size_t v = 0; v < part.vertices.size(); ++v) {
      const Vec3& p = pos[part.vertices[v]];
      part.points[v] = fcl::Vector3d(p.x, p.y, p.z);
    }
    if (part.model && skinned) {
      part.model->beginUpdateModel();
      part.model->updateSubModel(part.points);
      part.model->endUpdateModel(true, true);
      ++stats_.bvhUpdates;
      return;
    }
    std::vector<fcl::Triangle> triangles;
    for (uint32_t t : src.triangles) triangles.emplace_back(compact[idx[3 * t]], compact[idx[3 * t + 1]], compact[idx[3 * t + 2]]);
    part.model = std::make_shared<Model>();
    part.model->beginModel();
    part.model->addSubModel(part.points, triangles);
    part.model->endModel();
    part.object = std::make_unique<fcl::CollisionObjectd>(part.model, fcl::Transform3d::Identity());
    ++stats_.bvhUpdates;
  }

  bool pairCollides(int a, int b) override {
    ++stats_.pairQueries;
    for (int pa : setup_->partsOf(a))
      for (int pb : setup_->partsOf(b)) {
        const LimbPart& x = setup_->parts()[static_cast<size_t>(pa)];
        const LimbPart& y = setup_->parts()[static_cast<size_t>(pb)];
        const bool sameMesh = x.instance == y.instance;
        // Same mesh: every contact, to drop the triangle pairs that share a welded vertex.
        fcl::CollisionRequestd request(sameMesh ? 1u << 20 : 1u, false);
        fcl::CollisionResultd result;
        fcl::collide(parts_[static_cast<size_t>(pa)].object.get(), parts_[static_cast<size_t>(pb)].object.get(), request, result);
        for (size_t i = 0; i < result.numContacts(); ++i) {
          const auto& c = result.getContact(i);
          if (!sameMesh || !setup_->shareVertex(x.instance, x.triangles[static_cast<size_t>(c.b1)], y.triangles[static_cast<size_t>(c.b2)]))
            return true;
        }
      }
    return false;
  }

  PosedMeshes posed_;
  std::vector<Part> parts_;
};

}  // namespace

std::unique_ptr<CollisionBackend> makeFclBackend(std::shared_ptr<const CollisionSetup> setup, FclVolume volume) {
  if (volume == FclVolume::Obbrss) return std::make_unique<FclBackend<fcl::OBBRSSd>>(std::move(setup));
  return std::make_unique<FclBackend<fcl::AABBd>>(std::move(setup));
}

}  // namespace untangle::bench
