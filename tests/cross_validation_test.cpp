// The mesh backend finds exactly the reference backend's colliding pairs on 2,000 random poses
// per model (fixed seeds); the capsule backend's disagreement is printed, not asserted, and so is
// how often the triangle test's orientation predicates needed their exact stage.
#include <cstdio>

#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/triangle_test.h"
#include "untangle/core/humanoid.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

constexpr int kPoses = 2000;

void crossValidate(const Character& c, const char* label, uint64_t seed, double skin = 0.0, double amplitude = 1.0) {
  CollisionOptions options;
  options.skin = skin;
  const auto setup = CollisionSetup::create(c, options);
  auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup), capsule = makeCapsuleBackend(setup);
  Random random(seed);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<LimbPair> m, r, k;
  long long colliding = 0, falsePositive = 0, falseNegative = 0, pairs = 0;
  const long long exactBefore = exactOrientationCount();
  for (int i = 0; i < kPoses; ++i) {
    const Pose pose = randomPose(c, random, amplitude);
    computeWorld(c.skeleton, pose, world);
    for (auto* b : {mesh.get(), reference.get(), capsule.get()}) b->setPose(world, pose);
    mesh->collidingPairs(m);
    reference->collidingPairs(r);
    capsule->collidingPairs(k);
    ASSERT_EQ(m, r) << label << ": pose " << i;
    colliding += !r.empty();
    for (const LimbPair& p : setup->checkedPairs()) {
      const bool inR = std::binary_search(r.begin(), r.end(), p), inK = std::binary_search(k.begin(), k.end(), p);
      falsePositive += inK && !inR;
      falseNegative += !inK && inR;
      ++pairs;
    }
    // collides(limb) agrees with the pair list.
    if (i % 50 == 0)
      for (int limb : setup->limbs()) {
        const bool any = std::any_of(r.begin(), r.end(), [&](const LimbPair& p) { return p.a == limb || p.b == limb; });
        ASSERT_EQ(mesh->collides(limb), any) << label << ": pose " << i << " limb " << limb;
      }
  }
  std::printf("%s: %d poses, %lld colliding; mesh = reference on all; capsule vs reference over %lld pair tests: "
              "%.2f%% false positives, %.2f%% false negatives\n",
              label, kPoses, colliding, pairs, 100.0 * static_cast<double>(falsePositive) / static_cast<double>(pairs),
              100.0 * static_cast<double>(falseNegative) / static_cast<double>(pairs));
  std::printf("%s: %lld exact triangle tests (mesh and reference), %lld orientations decided by the exact stage\n", label,
              mesh->stats().exactTests + reference->stats().exactTests, exactOrientationCount() - exactBefore);
  EXPECT_GT(colliding, kPoses / 20) << "the poses should exercise collisions";
  EXPECT_LT(colliding, kPoses) << "and free poses";
}

TEST(CrossValidation, RigidHumanoid) { crossValidate(makeHumanoid(16), "humanoid rigid 4k", 11); }
TEST(CrossValidation, SkinnedHumanoid) { crossValidate(makeSkinnedHumanoid(16), "humanoid skinned 4k", 12); }
TEST(CrossValidation, RigidHumanoidWithSkinOffset) { crossValidate(makeHumanoid(16), "humanoid rigid 4k, skin 5 mm", 13, 0.005); }

void crossValidateFile(const char* file, uint64_t seed, double skin = 0.0, double amplitude = 1.0) {
  auto asset = io::load(test::sharedDir() / "models" / file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  crossValidate(asset->character, file, seed, skin, amplitude);
}
TEST(CrossValidation, CesiumMan) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("CesiumMan/CesiumMan.glb", 21);
}
TEST(CrossValidation, CesiumManWithSkinOffset) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("CesiumMan/CesiumMan.glb", 22, 0.01);
}
TEST(CrossValidation, RobotExpressive) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("RobotExpressive/RobotExpressive.glb", 23, 0.0, 0.3);  // its fingers touch at larger turns
}
TEST(CrossValidation, Fox) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("Fox/Fox.glb", 24);
}

}  // namespace
}  // namespace untangle
